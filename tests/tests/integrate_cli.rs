//! `footprint integrate` run as a real binary: known answers, trace, wraps and errors.

use footprint_tests::{checker_png, run, scratch_dir};
use serde_json::Value;

fn json(out: &std::process::Output) -> Value {
    assert!(
        out.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("stdout is one JSON object")
}

#[test]
fn integrate_prints_the_known_answer() {
    let dir = scratch_dir("known");
    let png = checker_png(&dir, 4);
    let p = png.to_str().unwrap();
    // A square two texels on a side, at any offset, covers a checkerboard half black, half
    // white: its box integral is area / 2.
    let v = json(&run(&[
        "integrate",
        "--texture",
        p,
        "--rect",
        "0.125,0.125,0.625,0.625",
        "--k",
        "2",
    ]));
    assert_eq!(v["case"], "3");
    let area = v["area"].as_f64().unwrap();
    assert!((area - 0.25).abs() < 1e-15);
    let w = v["weighted_rgba"].as_array().unwrap();
    assert!((w[0].as_f64().unwrap() - 0.125).abs() < 1e-7, "{v}");
    assert!((w[3].as_f64().unwrap() - 0.25).abs() < 1e-12);
    assert!((v["mean_rgba"][1].as_f64().unwrap() - 0.5).abs() < 1e-6);
    assert_eq!(v["separation_level"], 1);
    // At k = 1 the same rectangle sees four grey cells: the same mean through coarser data.
    let v1 = json(&run(&[
        "integrate",
        "--texture",
        p,
        "--rect",
        "0.125,0.125,0.625,0.625",
        "--k",
        "1",
    ]));
    assert!((v1["mean_rgba"][0].as_f64().unwrap() - 0.5).abs() < 1e-6);
    // One texel exactly: case 2.1, one read, the texel's own value (white at column 1, row 0).
    let t = json(&run(&[
        "integrate",
        "--texture",
        p,
        "--rect",
        "0.25,0,0.5,0.25",
        "--k",
        "2",
    ]));
    assert_eq!(t["case"], "2.1");
    assert_eq!(t["cells_read"], 1);
    assert!((t["mean_rgba"][0].as_f64().unwrap() - 1.0).abs() < 1e-12);
}

#[test]
fn srgb_is_decoded_unless_linear() {
    let dir = scratch_dir("srgb");
    let img = image::RgbaImage::from_pixel(2, 2, image::Rgba([128, 128, 128, 255]));
    let path = dir.join("grey.png");
    img.save(&path).unwrap();
    let p = path.to_str().unwrap();
    let s = json(&run(&[
        "integrate",
        "--texture",
        p,
        "--rect",
        "0,0,1,1",
        "--k",
        "1",
    ]));
    let l = json(&run(&[
        "integrate",
        "--texture",
        p,
        "--rect",
        "0,0,1,1",
        "--k",
        "1",
        "--linear",
    ]));
    let srgb = s["mean_rgba"][0].as_f64().unwrap();
    let linear = l["mean_rgba"][0].as_f64().unwrap();
    assert!((srgb - 0.215_861).abs() < 1e-5, "{srgb}");
    assert!((linear - 128.0 / 255.0).abs() < 1e-6, "{linear}");
}

#[test]
fn trace_sums_to_the_result_and_lists_levels() {
    let dir = scratch_dir("trace");
    let png = checker_png(&dir, 4);
    let v = json(&run(&[
        "integrate",
        "--texture",
        png.to_str().unwrap(),
        "--rect",
        "0.1,0.05,0.9,0.8",
        "--k",
        "2",
        "--trace",
    ]));
    let trace = &v["trace"];
    let levels = trace["levels"].as_array().unwrap();
    assert!(!levels.is_empty());
    let mut cells = 0u64;
    for l in levels {
        for s in l["whole_strips"].as_array().unwrap() {
            cells += s["cells"].as_u64().unwrap();
        }
        cells += l["partial_cells"].as_array().unwrap().len() as u64;
    }
    assert_eq!(cells, v["cells_read"].as_u64().unwrap());
    for c in 0..4 {
        let a = trace["weighted_sum"][c].as_f64().unwrap();
        let b = v["weighted_rgba"][c].as_f64().unwrap();
        assert!((a - b).abs() <= 1e-12 * b.abs().max(1.0), "{a} vs {b}");
    }
}

#[test]
fn wrap_modes_split_into_pieces() {
    let dir = scratch_dir("wrap");
    let png = checker_png(&dir, 4);
    let p = png.to_str().unwrap();
    for wrap in ["repeat", "mirror", "clamp"] {
        let v = json(&run(&[
            "integrate",
            "--texture",
            p,
            "--rect",
            "-0.5,-0.25,1.5,0.25",
            "--k",
            "2",
            "--wrap",
            wrap,
        ]));
        assert!(v["pieces"].as_u64().unwrap() >= 2, "{wrap}: {v}");
        let area = v["area"].as_f64().unwrap();
        assert!((area - 1.0).abs() < 1e-12);
        let mean = v["mean_rgba"][0].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&mean));
    }
    // Two whole periods under repeat: exactly the texture's mean.
    let v = json(&run(&[
        "integrate",
        "--texture",
        p,
        "--rect",
        "-1,0,1,1",
        "--k",
        "2",
        "--wrap",
        "repeat",
    ]));
    assert!((v["mean_rgba"][0].as_f64().unwrap() - 0.5).abs() < 1e-9);
    // Clamp: [-1, 0) × [0, 0.25) is the edge texel (0, 0), black, stretched.
    let c = json(&run(&[
        "integrate",
        "--texture",
        p,
        "--rect",
        "-1,0,0,0.25",
        "--k",
        "2",
        "--wrap",
        "clamp",
    ]));
    assert!(c["mean_rgba"][0].as_f64().unwrap().abs() < 1e-12, "{c}");
}

fn fails_with(args: &[&str], needle: &str) {
    let out = run(args);
    assert_eq!(out.status.code(), Some(2), "args {args:?}");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains(needle),
        "stderr for {args:?} does not name {needle:?}: {err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    assert!(out.stdout.is_empty());
}

#[test]
fn errors_name_the_file_or_argument_and_exit_2() {
    let dir = scratch_dir("errors");
    let png = checker_png(&dir, 4);
    let p = png.to_str().unwrap();
    fails_with(
        &[
            "integrate",
            "--texture",
            "does-not-exist.png",
            "--rect",
            "0,0,1,1",
            "--k",
            "0",
        ],
        "does-not-exist.png",
    );
    let broken = dir.join("broken.png");
    std::fs::write(&broken, b"\x89PNG\r\n\x1a\nthis is not a png").unwrap();
    fails_with(
        &[
            "integrate",
            "--texture",
            broken.to_str().unwrap(),
            "--rect",
            "0,0,1,1",
            "--k",
            "0",
        ],
        "broken.png",
    );
    fails_with(
        &["integrate", "--texture", p, "--rect", "0,0,1", "--k", "0"],
        "--rect",
    );
    fails_with(
        &["integrate", "--texture", p, "--rect", "0,0,x,1", "--k", "0"],
        "--rect",
    );
    fails_with(
        &[
            "integrate",
            "--texture",
            p,
            "--rect",
            "nan,0,1,1",
            "--k",
            "0",
        ],
        "not finite",
    );
    fails_with(
        &[
            "integrate",
            "--texture",
            p,
            "--rect",
            "0.5,0,0.2,1",
            "--k",
            "0",
        ],
        "min > max",
    );
    fails_with(
        &["integrate", "--texture", p, "--rect", "0,0,1,1", "--k", "9"],
        "--k 9",
    );
    fails_with(
        &[
            "integrate",
            "--texture",
            p,
            "--rect",
            "0,0,1,1",
            "--k",
            "1",
            "--wrap",
            "bogus",
        ],
        "--wrap",
    );
}

#[test]
fn zero_area_is_zero_not_nan() {
    let dir = scratch_dir("zero");
    let png = checker_png(&dir, 4);
    let v = json(&run(&[
        "integrate",
        "--texture",
        png.to_str().unwrap(),
        "--rect",
        "0.3,0.1,0.3,0.9",
        "--k",
        "2",
    ]));
    assert_eq!(v["case"], "empty");
    assert_eq!(v["cells_read"], 0);
    assert_eq!(v["mean_rgba"][0].as_f64(), Some(0.0));
}
