//! `footprint bench` run as a real binary on a tiny configuration: the table, the CSV and
//! its errors.

use footprint_tests::{run, scratch_dir};

#[test]
fn bench_writes_one_row_per_filter_with_sane_numbers() {
    let dir = scratch_dir("bench");
    let csv = dir.join("bench.csv");
    let plot = dir.join("bench.png");
    let out = run(&[
        "bench",
        "--scenes",
        "builtin:checker",
        "--filters",
        "bilinear,quadtree,quadtree-gauss",
        "--size",
        "64x36",
        "--reference-samples",
        "2",
        "--repeats",
        "1",
        "--frames",
        "2",
        "--flicker-size",
        "32x18",
        "--csv",
        csv.to_str().unwrap(),
        "--plot",
        plot.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let table = String::from_utf8_lossy(&out.stdout);
    assert!(table.contains("| quadtree |"), "{table}");
    // One plot panel per scene.
    let png = image::open(&plot).expect("the plot is a PNG");
    assert_eq!(png.width(), 420);
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some(
            "scene,filter,ns_per_pixel,ratio_to_bilinear,cells_per_pixel,psnr_box_db,flip_box,psnr_gauss_db,flip_gauss,flicker_box,flicker_gauss"
        )
    );
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 3);
    for r in &rows {
        let num = |i: usize| r[i].parse::<f64>().unwrap();
        assert!(num(2) > 0.0 && num(3) > 0.0, "{r:?}");
        for psnr in [5, 7] {
            assert!(num(psnr).is_finite() && num(psnr) > 5.0, "PSNR {r:?}");
        }
        for unit in [6, 8, 9, 10] {
            assert!((0.0..=1.0).contains(&num(unit)), "FLIP or flicker {r:?}");
        }
    }
    let bilinear = rows.iter().find(|r| r[1] == "bilinear").unwrap();
    assert_eq!(bilinear[3], "1.0000");
    // The quadtree reads more than bilinear's four texels per pixel on a minified plane.
    let quadtree = rows.iter().find(|r| r[1] == "quadtree").unwrap();
    assert!(quadtree[4].parse::<f64>().unwrap() > 4.0, "{quadtree:?}");
}

#[test]
fn bench_rejects_unknown_filters_and_sizes() {
    for (args, needle) in [
        (vec!["bench", "--filters", "bogus"], "bogus"),
        (
            vec!["bench", "--filters", "ewa-gauss"],
            "quadtree, sat and closed-form only",
        ),
        (vec!["bench", "--size", "10"], "--size"),
        (
            vec!["bench", "--scenes", "builtin:nope", "--size", "8x8"],
            "nope",
        ),
    ] {
        let out = run(&args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(needle), "{args:?}: {err}");
    }
}
