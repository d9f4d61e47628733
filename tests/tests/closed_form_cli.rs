//! The `closed-form` filter run as a real binary: `render` against the finest quadtree and
//! with `--compare-to`, `lookup` on a checkerboard PNG with known answers, and a `bench` row
//! on a scene without checkerboards (the fallback).

use std::path::Path;

use footprint_tests::{checker_png, run, scratch_dir};

fn ok(out: &std::process::Output) {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

fn stats(path: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap()
}

/// The closed form (nearest reconstruction) against the quadtree at its finest (k = N, 64
/// slabs, nearest), whose only error is the area its slabs add beyond the quad: the two
/// agree within 50 dB (58.7 dB measured at 160×90), both ways round with --compare-to.
#[test]
fn render_agrees_with_the_finest_quadtree_and_compares_both_ways() {
    let dir = scratch_dir("closed-form-render");
    let common = [
        "render",
        "builtin:checker",
        "--size",
        "160x90",
        "--reconstruction",
        "nearest",
        "--k",
        "12",
        "--fragments",
        "slabs:64",
        "--force",
    ];
    let png = dir.join("cf.png");
    let json = dir.join("cf.json");
    let mut args = common.to_vec();
    args.extend([
        "--filter",
        "closed-form",
        "--compare-to",
        "quadtree",
        "-o",
        png.to_str().unwrap(),
        "--stats",
        json.to_str().unwrap(),
    ]);
    ok(&run(&args));
    let s = stats(&json);
    assert_eq!(s["filter"], "closed-form");
    assert_eq!(s["compare"]["filter"], "quadtree");
    let psnr = s["compare"]["psnr_db"].as_f64().unwrap();
    assert!(
        psnr > 50.0,
        "closed form vs quadtree k = N, slabs:64: {psnr} dB"
    );
    // The ground is a checkerboard and never falls back (core/tests/closed_form.rs checks
    // every ground footprint); at this size the text panels are minified so far that some of
    // their footprints span more than MAX_EXACT_CELLS texels (253 of 14 400 pixels).
    let fell_back = s["closed_form_fallback_pixels"].as_u64().unwrap();
    assert!(fell_back > 0 && fell_back < 720, "{s}");
    assert!(s["mean_fragments"].as_f64().unwrap() < 5.0);
    assert!(s["mean_cells_read"].as_f64().unwrap() >= 4.0);
    let img = image::open(&png).unwrap().to_rgba8();
    assert_eq!((img.width(), img.height()), (160, 90));

    let json = dir.join("q.json");
    let q_png = dir.join("q.png");
    let mut args = common.to_vec();
    args.extend([
        "--filter",
        "quadtree",
        "--compare-to",
        "closed-form",
        "-o",
        q_png.to_str().unwrap(),
        "--stats",
        json.to_str().unwrap(),
    ]);
    ok(&run(&args));
    let s = stats(&json);
    assert_eq!(s["compare"]["filter"], "closed-form");
    assert_eq!(s["compare"]["psnr_db"].as_f64().unwrap(), psnr);
    assert!(s.get("closed_form_fallback_pixels").is_none());
}

/// Lookups on a 1-texel checkerboard PNG (texel (0, 0) black): the whole texture is the mean,
/// one texel's square is that texel with nearest and exactly 0.625 of it with bilinear
/// (the box over the tent: ½ + ½·(½·½)), and a footprint over thousands of checks costs a few
/// hundred pieces.
#[test]
fn lookup_on_a_checker_png_gives_known_answers() {
    let dir = scratch_dir("closed-form-lookup");
    let png = checker_png(&dir, 8);
    let q = dir.join("q.csv");
    std::fs::write(
        &q,
        "0.5,0.5,1,0,0,1\n0.4375,0.3125,0.125,0,0,0.125\n0.3,0.7,37.1,5.3,-2.2,19.9\n",
    )
    .unwrap();
    for (reconstruction, texel) in [("nearest", 1.0), ("bilinear", 0.625)] {
        let out_path = dir.join(format!("out-{reconstruction}.csv"));
        let out = run(&[
            "lookup",
            "--texture",
            png.to_str().unwrap(),
            "--queries",
            q.to_str().unwrap(),
            "--filter",
            "closed-form",
            "--reconstruction",
            reconstruction,
            "-o",
            out_path.to_str().unwrap(),
        ]);
        ok(&out);
        let text = std::fs::read_to_string(&out_path).unwrap();
        let rows: Vec<Vec<f64>> = text
            .lines()
            .skip(1)
            .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
            .collect();
        assert_eq!(rows.len(), 3);
        assert!(
            (rows[0][0] - 0.5).abs() < 1e-6,
            "{reconstruction}: {:?}",
            rows[0]
        );
        assert!(
            (rows[1][0] - texel).abs() < 1e-6 && rows[1][3] == 1.0,
            "{reconstruction}: {:?}",
            rows[1]
        );
        // 37 × 20 textures of 64 checks: ~47 000 checks inside, a few hundred pieces read.
        assert!((rows[2][0] - 0.5).abs() < 0.01, "{:?}", rows[2]);
        assert!(
            rows[2][4] < 2000.0,
            "{reconstruction}: {} pieces",
            rows[2][4]
        );
    }
}

/// A bench row on builtin:room, which has no checkerboard: the closed form clips small
/// footprints and falls back elsewhere, and says how often.
#[test]
fn bench_measures_closed_form_on_a_scene_without_checkerboards() {
    let out = run(&[
        "bench",
        "--scenes",
        "builtin:room",
        "--filters",
        "closed-form,closed-form-gauss",
        "--size",
        "48x27",
        "--reference-samples",
        "2",
        "--gauss-reference-samples",
        "2",
        "--repeats",
        "1",
        "--frames",
        "0",
    ]);
    ok(&out);
    let table = String::from_utf8_lossy(&out.stdout);
    assert!(table.contains("| closed-form |"), "{table}");
    assert!(table.contains("| closed-form-gauss |"), "{table}");
    assert!(
        table.contains("closed-form: ") && table.contains("fell back"),
        "{table}"
    );
}
