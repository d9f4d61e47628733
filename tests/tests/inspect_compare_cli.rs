//! `footprint inspect` and `footprint compare` run as real binaries.

use footprint_tests::{run, scratch_dir};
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
fn inspect_explains_a_ground_pixel_and_its_color_adds_up() {
    let v = json(&run(&[
        "inspect",
        "builtin:checker",
        "--pixel",
        "80,70",
        "--size",
        "160x90",
        "--fragments",
        "slabs:3",
    ]));
    assert_eq!(v["hit"]["mesh_name"], "ground", "{v}");
    assert!(
        v["texture"]["name"]
            .as_str()
            .unwrap()
            .contains("checkerboard")
    );
    assert_eq!(v["texture"]["finest_level"], 7);
    assert_eq!(v["footprint"]["kind"], "exact");
    assert_eq!(v["footprint"]["uv"].as_array().unwrap().len(), 4);
    let frags = v["fragments"].as_array().unwrap();
    assert_eq!(frags.len(), 3);
    // The filter's colour is Σ weighted / Σ area over the fragments listed.
    let mut weighted = [0.0; 4];
    let mut area = 0.0;
    for f in frags {
        area += f["area"].as_f64().unwrap();
        for (c, w) in weighted
            .iter_mut()
            .zip(f["weighted_rgba"].as_array().unwrap())
        {
            *c += w.as_f64().unwrap();
        }
        assert!(!f["trace"]["pieces"].as_array().unwrap().is_empty());
    }
    let color = v["rgba"]["quadtree"].as_array().unwrap();
    for c in 0..4 {
        let want = weighted[c] / area;
        assert!((color[c].as_f64().unwrap() - want).abs() < 1e-5, "{v}");
    }
    assert!(v["fragments_area"].as_f64().unwrap() >= v["quad_area"].as_f64().unwrap());
    assert_eq!(v["stats"]["fragments"], 3);
    assert_eq!(v["stats"]["k"].as_f64().unwrap(), v["k"].as_f64().unwrap());
    // Cells read per level: one entry per level, summing to the total, none below k.
    let by_level: Vec<u64> = v["stats"]["cells_by_level"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c.as_u64().unwrap())
        .collect();
    assert_eq!(by_level.len(), 14, "{v}");
    assert_eq!(
        by_level.iter().sum::<u64>(),
        v["stats"]["cells_read"].as_u64().unwrap()
    );
    let k = v["k"].as_u64().unwrap() as usize;
    assert!(
        by_level[k] > 0 && by_level[k + 1..].iter().all(|&c| c == 0),
        "{by_level:?}"
    );
    for key in ["bilinear", "reference"] {
        assert_eq!(v["rgba"][key].as_array().unwrap().len(), 4, "{key}");
    }

    // The sky: no hit.
    let sky = json(&run(&["inspect", "--pixel", "80,2", "--size", "160x90"]));
    assert!(sky["hit"].is_null());
    // Outside the image: exit 2, naming the argument.
    let out = run(&["inspect", "--pixel", "160,0", "--size", "160x90"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--pixel"));
}

#[test]
fn compare_reports_psnr_and_writes_the_difference() {
    let dir = scratch_dir("compare");
    let a = image::RgbaImage::from_pixel(8, 4, image::Rgba([100, 100, 100, 255]));
    let b = image::RgbaImage::from_pixel(8, 4, image::Rgba([110, 90, 110, 255]));
    let c = image::RgbaImage::from_pixel(4, 4, image::Rgba([0, 0, 0, 255]));
    let (pa, pb, pc) = (dir.join("a.png"), dir.join("b.png"), dir.join("c.png"));
    a.save(&pa).unwrap();
    b.save(&pb).unwrap();
    c.save(&pc).unwrap();
    let (sa, sb, sc) = (
        pa.to_str().unwrap(),
        pb.to_str().unwrap(),
        pc.to_str().unwrap(),
    );
    let same = json(&run(&["compare", sa, sa]));
    assert_eq!(same["identical"], true);
    assert!(same["psnr_db"].is_null());
    assert_eq!(same["flip"].as_f64(), Some(0.0));
    let diff = dir.join("diff.png");
    let v = json(&run(&[
        "compare",
        sa,
        sb,
        "--diff",
        diff.to_str().unwrap(),
        "--gain",
        "2",
    ]));
    // Every channel off by 10: MSE 100, PSNR = 10·log₁₀(65025 / 100) = 28.13 dB.
    assert!((v["mse"].as_f64().unwrap() - 100.0).abs() < 1e-9);
    assert!(
        (v["psnr_db"].as_f64().unwrap() - 28.131).abs() < 1e-3,
        "{v}"
    );
    assert!(v["flip"].as_f64().unwrap() > 0.0, "{v}");
    let d = image::open(&diff).unwrap().to_rgba8();
    assert_eq!(d.get_pixel(3, 2).0, [20, 20, 20, 255]);
    let out = run(&["compare", sa, sc]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("a.png") && err.contains("c.png") && err.contains("8x4"),
        "{err}"
    );
    let out = run(&["compare", sa, "missing.png"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("missing.png"));
}
