//! `footprint bench` with stf among the filters, run as a real binary on a tiny
//! configuration: the equal-time figure (stf samples per pixel that cost one quadtree
//! evaluation, measured in the same run, and stf's PSNR there) in the text and the JSON.

use footprint_tests::{run, scratch_dir};

#[test]
fn bench_reports_stf_at_equal_time_in_the_text_and_the_json() {
    let dir = scratch_dir("bench-equal-time");
    let json = dir.join("bench.json");
    let out = run(&[
        "bench",
        "--scenes",
        "builtin:checker",
        "--filters",
        "quadtree,stf",
        "--size",
        "64x36",
        "--reference-samples",
        "2",
        "--gauss-reference-samples",
        "3",
        "--repeats",
        "2",
        "--frames",
        "0",
        "--json",
        json.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    let table = String::from_utf8_lossy(&out.stdout);
    assert!(
        table.contains("stf at equal time: one quadtree evaluation costs "),
        "{table}"
    );
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    assert_eq!(
        v["rows"].as_array().unwrap().len(),
        3,
        "bilinear, quadtree, stf: {v}"
    );
    let e = &v["stf_equal_time"][0];
    assert_eq!(e["scene"], "builtin:checker");
    let samples = e["stf_samples_per_pixel"].as_u64().expect("the count");
    assert!(samples >= 1, "{e}");
    assert_eq!(
        e["rendered_samples_per_pixel"].as_u64(),
        Some(samples.min(1024))
    );
    // The quadtree reads many cells per pixel, stf one: the count follows their times.
    let (q, s) = (
        e["quadtree_filter_ns_per_pixel"].as_f64().unwrap(),
        e["stf_filter_ns_per_pixel"].as_f64().unwrap(),
    );
    assert!(q > 0.0 && s > 0.0, "{e}");
    assert_eq!(samples, (q / s).round().max(1.0) as u64, "{e}");
    assert!(e["stf_psnr_box_db"].as_f64().unwrap() > 5.0, "{e}");
    assert!(e["quadtree_psnr_box_db"].as_f64().unwrap() > 5.0, "{e}");
    // Without stf among the filters there is no such figure.
    let json2 = dir.join("bench2.json");
    let out = run(&[
        "bench",
        "--scenes",
        "builtin:checker",
        "--filters",
        "quadtree",
        "--size",
        "32x18",
        "--reference-samples",
        "2",
        "--gauss-reference-samples",
        "2",
        "--repeats",
        "1",
        "--frames",
        "0",
        "--json",
        json2.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&json2).unwrap()).unwrap();
    assert_eq!(v["stf_equal_time"], serde_json::json!([]));
    assert!(!String::from_utf8_lossy(&out.stdout).contains("at equal time"));
}
