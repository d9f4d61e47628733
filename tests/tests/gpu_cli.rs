//! The `gpu` filter through the real binary: every built-in rendered on the adapter wgpu
//! finds (lavapipe here), its name in the stats and the PNG, its image within a stated PSNR
//! of the `aniso` model, and a clear error where there is no adapter.

use std::process::Command;

use footprint_tests::{footprint_bin, run, scratch_dir, workspace_root};

/// Whether this machine has an adapter for the `gpu` filter; if not, a `skipped:` line (a
/// failure where CI is set).
fn adapter(test_name: &str) -> bool {
    match footprint_core::filter::gpu::adapter_name() {
        Ok(_) => true,
        Err(e) => {
            footprint_core::testing::skip_unless_ci(
                test_name,
                "no wgpu adapter (install mesa-vulkan-drivers)",
                &e.to_string(),
            );
            false
        }
    }
}

/// The PSNR floor of `gpu` against `aniso` (max 16) at 160 × 90. Measured on lavapipe
/// (Mesa 22.3.6): checker 25.9, sweep 32.3, room 25.2, grazing 22.8 dB
/// (docs/benchmarks.md, "The peers").
const PSNR_FLOOR_DB: f64 = 20.0;

#[test]
fn gpu_renders_every_builtin_names_its_adapter_and_stays_near_the_aniso_model() {
    if !adapter("gpu_renders_every_builtin_names_its_adapter_and_stays_near_the_aniso_model") {
        return;
    }
    let dir = scratch_dir("gpu-builtins");
    for scene in ["checker", "sweep", "room", "grazing"] {
        let (png, stats) = (
            dir.join(format!("{scene}.png")),
            dir.join(format!("{scene}.json")),
        );
        let out = run(&[
            "render",
            &format!("builtin:{scene}"),
            "--size",
            "160x90",
            "--filter",
            "gpu",
            "--compare-to",
            "aniso",
            "-o",
            png.to_str().unwrap(),
            "--stats",
            stats.to_str().unwrap(),
            "--force",
        ]);
        assert!(
            out.status.success(),
            "{scene}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let s: serde_json::Value = serde_json::from_slice(&std::fs::read(&stats).unwrap()).unwrap();
        assert_eq!(s["filter"], "gpu");
        let name = s["gpu_adapter"].as_str().expect("gpu_adapter in the stats");
        assert!(!name.is_empty());
        assert!(
            ["rgba32float", "rgba16float"].contains(&s["gpu_format"].as_str().unwrap_or("")),
            "{s}"
        );
        let text = footprint_app::viewer::export::read_png_text(&png).unwrap();
        assert!(
            text.contains(&("footprint:gpu_adapter".to_owned(), name.to_owned())),
            "{scene}: {text:?}"
        );
        let psnr = s["compare"]["psnr_db"].as_f64().unwrap_or(f64::INFINITY);
        eprintln!("{scene}: gpu against aniso {psnr:.2} dB on {name}");
        assert!(psnr > PSNR_FLOOR_DB, "{scene}: {psnr} dB");
    }
}

#[test]
fn a_render_of_another_filter_names_no_adapter() {
    let dir = scratch_dir("gpu-none");
    let stats = dir.join("s.json");
    let out = run(&[
        "render",
        "--size",
        "32x18",
        "--filter",
        "bilinear",
        "-o",
        dir.join("x.png").to_str().unwrap(),
        "--stats",
        stats.to_str().unwrap(),
        "--force",
    ]);
    assert!(out.status.success());
    let s: serde_json::Value = serde_json::from_slice(&std::fs::read(&stats).unwrap()).unwrap();
    assert!(s.get("gpu_adapter").is_none(), "{s}");
}

/// With no adapter (here: `FOOTPRINT_GPU_DISABLE`), every command that takes `gpu` refuses
/// it with the reason and exit status 2, and nothing panics.
#[test]
fn without_an_adapter_gpu_is_a_clear_error_not_a_panic() {
    let dir = scratch_dir("gpu-unavailable");
    let png = dir.join("x.png");
    let queries = dir.join("q.csv");
    std::fs::write(&queries, "s,t,dsdx,dtdx,dsdy,dtdy\n0.5,0.5,0.01,0,0,0.01\n").unwrap();
    let texture = footprint_tests::checker_png(&dir, 8);
    let csv = dir.join("out.csv");
    let commands: Vec<Vec<&str>> = vec![
        vec![
            "render",
            "--size",
            "32x18",
            "--filter",
            "gpu",
            "-o",
            png.to_str().unwrap(),
        ],
        vec![
            "render",
            "--size",
            "32x18",
            "--compare-to",
            "gpu",
            "-o",
            png.to_str().unwrap(),
        ],
        vec!["bench", "--filters", "gpu", "--scenes", "builtin:checker"],
        vec![
            "lookup",
            "--texture",
            texture.to_str().unwrap(),
            "--queries",
            queries.to_str().unwrap(),
            "--filter",
            "gpu",
            "-o",
            csv.to_str().unwrap(),
        ],
        vec![
            "inspect", "--filter", "gpu", "--pixel", "3,3", "--size", "32x18",
        ],
    ];
    for args in commands {
        let out = Command::new(footprint_bin())
            .args(&args)
            .env(footprint_core::filter::gpu::DISABLE_VAR, "1")
            .current_dir(workspace_root())
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(
            stderr.contains("gpu: unavailable here"),
            "{args:?}: {stderr}"
        );
        assert!(
            stderr.contains(footprint_core::filter::gpu::DISABLE_VAR),
            "{args:?}: {stderr}"
        );
        assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
    }
    assert!(!png.exists());
}

/// `lookup` runs `gpu` on all its rows in one dispatch, and `inspect` on one pixel: both
/// answer with colours of the texture's range.
#[test]
fn lookup_and_inspect_run_gpu() {
    if !adapter("lookup_and_inspect_run_gpu") {
        return;
    }
    let dir = scratch_dir("gpu-lookup");
    let queries = dir.join("q.csv");
    std::fs::write(
        &queries,
        "s,t,dsdx,dtdx,dsdy,dtdy\n0.3,0.6,0.01,0,0,0.01\n0.3,0.6,0.2,0,0,0.01\n1.7,-0.2,0.03,0.02,-0.01,0.04\n",
    )
    .unwrap();
    let texture = footprint_tests::checker_png(&dir, 8);
    let csv = dir.join("out.csv");
    let out = run(&[
        "lookup",
        "--texture",
        texture.to_str().unwrap(),
        "--queries",
        queries.to_str().unwrap(),
        "--filter",
        "gpu",
        "-o",
        csv.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let rows: Vec<String> = std::fs::read_to_string(&csv)
        .unwrap()
        .lines()
        .map(String::from)
        .collect();
    assert_eq!(rows.len(), 4, "{rows:?}");
    for row in &rows[1..] {
        let rgba: Vec<f64> = row.split(',').take(4).map(|v| v.parse().unwrap()).collect();
        assert!(rgba.iter().all(|c| (0.0..=1.0).contains(c)), "{row}");
    }
    let out = run(&[
        "inspect", "--filter", "gpu", "--pixel", "80,80", "--size", "160x90",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let rgba = v["rgba"]["gpu"].as_array().unwrap_or_else(|| panic!("{v}"));
    assert!(
        rgba.iter()
            .all(|c| (0.0..=1.0).contains(&c.as_f64().unwrap())),
        "{v}"
    );
}
