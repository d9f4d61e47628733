//! `--max-anisotropy` on every subcommand that takes a filter, run as a real binary: at 1 the
//! `aniso` sampler model is trilinear pixel for pixel, the value is recorded, and a rate no
//! sampler offers is refused by name.

use footprint_tests::{checker_png, run, scratch_dir};

/// Renders `builtin:grazing` at 64×36 with `filter` and the extra flags, returning the
/// decoded pixels and the stats.
fn render(dir: &std::path::Path, name: &str, args: &[&str]) -> (Vec<u8>, serde_json::Value) {
    let (png, stats) = (
        dir.join(format!("{name}.png")),
        dir.join(format!("{name}.json")),
    );
    let mut all = vec![
        "render",
        "builtin:grazing",
        "--size",
        "64x36",
        "--force",
        "-o",
        png.to_str().unwrap(),
        "--stats",
        stats.to_str().unwrap(),
    ];
    all.extend_from_slice(args);
    let out = run(&all);
    assert!(
        out.status.success(),
        "{name}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let pixels = image::open(&png).unwrap().to_rgba8().into_raw();
    let s = serde_json::from_slice(&std::fs::read(&stats).unwrap()).unwrap();
    (pixels, s)
}

#[test]
fn aniso_at_max_anisotropy_one_renders_trilinear_s_pixels_and_the_value_is_recorded() {
    let dir = scratch_dir("max-aniso-render");
    let (trilinear, _) = render(&dir, "trilinear", &["--filter", "trilinear"]);
    let (one, s1) = render(
        &dir,
        "aniso1",
        &["--filter", "aniso", "--max-anisotropy", "1"],
    );
    let (sixteen, s16) = render(&dir, "aniso16", &["--filter", "aniso"]);
    assert_eq!(s1["max_anisotropy"], 1, "{s1}");
    assert_eq!(s16["max_anisotropy"], 16, "the default: {s16}");
    assert!(one == trilinear, "aniso at max 1 is not trilinear's image");
    // The grazing plane is anisotropic, so the flag changes the image: the comparison above
    // is not between two renders that ignore it.
    assert!(
        sixteen != trilinear,
        "aniso at max 16 rendered trilinear's image"
    );
}

#[test]
fn lookup_at_max_anisotropy_one_gives_trilinear_s_values() {
    let dir = scratch_dir("max-aniso-lookup");
    let texture = checker_png(&dir, 64);
    let queries = dir.join("q.csv");
    // Footprints 1:8 and 1:3 along u, and one rotated: several probes at the default.
    std::fs::write(
        &queries,
        "s,t,dsdx,dtdx,dsdy,dtdy\n0.3,0.4,0.25,0,0,0.03125\n0.6,0.2,0.1,0.02,0,0.03\n0.5,0.5,0.1,0.1,-0.01,0.01\n",
    )
    .unwrap();
    let lookup = |name: &str, args: &[&str]| -> String {
        let csv = dir.join(format!("{name}.csv"));
        let mut all = vec![
            "lookup",
            "--texture",
            texture.to_str().unwrap(),
            "--queries",
            queries.to_str().unwrap(),
            "-o",
            csv.to_str().unwrap(),
        ];
        all.extend_from_slice(args);
        let out = run(&all);
        assert!(
            out.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        std::fs::read_to_string(&csv).unwrap()
    };
    let colours = |csv: &str| -> Vec<String> {
        // r,g,b,a without cells_read: aniso at one probe reads what trilinear reads too,
        // but the colours are the claim.
        csv.lines()
            .map(|l| l.rsplit_once(',').unwrap().0.to_owned())
            .collect()
    };
    let trilinear = lookup("trilinear", &["--filter", "trilinear"]);
    let one = lookup("one", &["--filter", "aniso", "--max-anisotropy", "1"]);
    let eight = lookup("eight", &["--filter", "aniso", "--max-anisotropy", "8"]);
    assert_eq!(colours(&one), colours(&trilinear));
    assert_ne!(colours(&eight), colours(&trilinear));
}

#[test]
fn a_rate_no_sampler_offers_is_refused_by_every_subcommand_that_takes_a_filter() {
    let dir = scratch_dir("max-aniso-refused");
    let texture = checker_png(&dir, 8);
    let queries = dir.join("q.csv");
    std::fs::write(&queries, "0.5,0.5,0.1,0,0,0.01\n").unwrap();
    let out_png = dir.join("never.png");
    let out_csv = dir.join("never.csv");
    let cases: [Vec<&str>; 5] = [
        vec!["render", "--size", "8x8", "-o", out_png.to_str().unwrap()],
        vec![
            "lookup",
            "--texture",
            texture.to_str().unwrap(),
            "--queries",
            queries.to_str().unwrap(),
            "--filter",
            "aniso",
            "-o",
            out_csv.to_str().unwrap(),
        ],
        vec!["inspect", "--pixel", "1,1", "--size", "8x8"],
        vec![
            "bench",
            "--size",
            "8x8",
            "--filters",
            "aniso",
            "--frames",
            "0",
        ],
        vec!["view", "--screenshot", out_png.to_str().unwrap()],
    ];
    for mut args in cases {
        for bad in ["3", "32", "0"] {
            args.extend_from_slice(&["--max-anisotropy", bad]);
            let out = run(&args);
            let err = String::from_utf8_lossy(&out.stderr);
            assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
            assert!(
                err.contains("--max-anisotropy") && err.contains("1, 2, 4, 8 or 16"),
                "{args:?}: {err}"
            );
            args.truncate(args.len() - 2);
        }
        assert!(!out_png.exists() && !out_csv.exists(), "{args:?} wrote");
    }
}
