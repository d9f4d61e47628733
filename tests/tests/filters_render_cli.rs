//! `footprint render` with the footprint filters and heat maps, run as a real binary.

use footprint_tests::{run, scratch_dir};

#[test]
fn quadtree_render_writes_stats_and_heat_maps() {
    let dir = scratch_dir("filters-render");
    let png = dir.join("q.png");
    let stats = dir.join("q.json");
    let out = run(&[
        "render",
        "builtin:checker",
        "--size",
        "64x36",
        "--filter",
        "quadtree",
        "--k",
        "bias:3",
        "--fragments",
        "cells",
        "-o",
        png.to_str().unwrap(),
        "--stats",
        stats.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let s: serde_json::Value = serde_json::from_slice(&std::fs::read(&stats).unwrap()).unwrap();
    assert_eq!(s["filter"], "quadtree");
    assert_eq!(s["k"], "bias:3");
    assert_eq!(s["fragments"], "cells");
    assert!(s["mean_cells_read"].as_f64().unwrap() > 4.0, "{s}");
    assert!(s["mean_fragments"].as_f64().unwrap() >= 1.0);
    // Per level: 14 means that add up to the total, all of them on or above k.
    let by_level: Vec<f64> = s["mean_cells_read_by_level"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert_eq!(by_level.len(), 14);
    let total: f64 = by_level.iter().sum();
    let mean = s["mean_cells_read"].as_f64().unwrap();
    assert!((total - mean).abs() < 1e-6 * mean, "{by_level:?} vs {mean}");
    let busiest = (0..14)
        .max_by(|&a, &b| by_level[a].total_cmp(&by_level[b]))
        .unwrap();
    assert!(by_level[busiest] > 0.0);

    let level_aov = format!("cells:{busiest}");
    for aov in ["k", "fragments", "cells", level_aov.as_str()] {
        let heat = dir.join(format!("{aov}.png"));
        let out = run(&[
            "render",
            "--size",
            "64x36",
            "--filter",
            "quadtree",
            "--fragments",
            "cells",
            "--aov",
            aov,
            "-o",
            heat.to_str().unwrap(),
        ]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let img = image::open(&heat).unwrap().to_rgba8();
        // The sky (top row) misses: black. The ground (bottom row) is coloured by the ramp,
        // and the statistic varies over the ground (cell slabs: one per row crossed), so more
        // than one colour shows.
        assert_eq!(img.get_pixel(32, 0).0, [0, 0, 0, 255], "{aov}");
        assert_ne!(img.get_pixel(32, 35).0, [0, 0, 0, 255], "{aov}");
        let mut colors: Vec<[u8; 4]> = img.pixels().map(|p| p.0).collect();
        colors.sort();
        colors.dedup();
        assert!(colors.len() > 2, "{aov}: {colors:?}");
    }
}

#[test]
fn bad_filter_options_exit_2_naming_them() {
    let dir = scratch_dir("filters-render-bad");
    let o = dir.join("x.png");
    for (flag, value) in [
        ("--k", "deep"),
        ("--fragments", "slabs:99"),
        ("--aov", "heat"),
        ("--aov", "cells:14"),
        ("--filter", "sinc"),
        ("--pixel-filter", "round"),
        ("--reconstruction", "cubic"),
    ] {
        let out = run(&[
            "render",
            "--size",
            "8x8",
            flag,
            value,
            "-o",
            o.to_str().unwrap(),
        ]);
        assert_eq!(out.status.code(), Some(2), "{flag} {value}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(value), "{flag} {value}: {err}");
        assert!(!o.exists());
    }
}

#[test]
fn gauss_pixel_filter_renders_and_is_recorded() {
    let dir = scratch_dir("filters-render-gauss");
    let (png, stats) = (dir.join("g.png"), dir.join("g.json"));
    let out = run(&[
        "render",
        "--size",
        "48x27",
        "--filter",
        "quadtree",
        "--pixel-filter",
        "gauss",
        "-o",
        png.to_str().unwrap(),
        "--stats",
        stats.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let s: serde_json::Value = serde_json::from_slice(&std::fs::read(&stats).unwrap()).unwrap();
    assert_eq!(s["pixel_filter"], "gauss");
    assert_eq!(s["reconstruction"], "bilinear");
    // Three nested squares per pixel, each cut into at least one fragment.
    assert!(s["mean_fragments"].as_f64().unwrap() >= 3.0, "{s}");
}

#[test]
fn compare_to_reports_psnr_against_another_filter() {
    let dir = scratch_dir("filters-render-compare");
    let (png, stats) = (dir.join("c.png"), dir.join("c.json"));
    let out = run(&[
        "render",
        "--size",
        "40x24",
        "--filter",
        "quadtree",
        "--compare-to",
        "reference",
        "--reference-samples",
        "4",
        "-o",
        png.to_str().unwrap(),
        "--stats",
        stats.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("against reference: PSNR"), "{err}");
    let s: serde_json::Value = serde_json::from_slice(&std::fs::read(&stats).unwrap()).unwrap();
    assert_eq!(s["compare"]["filter"], "reference");
    let psnr = s["compare"]["psnr_db"].as_f64().unwrap();
    assert!(psnr > 15.0 && psnr < 80.0, "{s}");
    assert!(s["compare"]["flip"].as_f64().unwrap() > 0.0);
}

/// A point filter reads no pyramid level, so its k heat map has no value anywhere: all
/// black, and stderr says so, instead of painting its k of 0 (the 1 × 1 root) over the
/// ground. Its cells heat map still has values (its four texels).
#[test]
fn a_k_heat_map_of_bilinear_is_black_and_says_it_has_no_value() {
    let dir = scratch_dir("filters-render-point-k");
    for (aov, black) in [("k", true), ("cells", false)] {
        let heat = dir.join(format!("bilinear-{aov}.png"));
        let out = run(&[
            "render",
            "--size",
            "64x36",
            "--filter",
            "bilinear",
            "--aov",
            aov,
            "-o",
            heat.to_str().unwrap(),
        ]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "{stderr}");
        let img = image::open(&heat).unwrap().to_rgba8();
        let all_black = img.pixels().all(|p| p.0 == [0, 0, 0, 255]);
        assert_eq!(all_black, black, "{aov}: {stderr}");
        assert_eq!(
            stderr.contains("no pixel has a value"),
            black,
            "{aov}: {stderr}"
        );
    }
}
