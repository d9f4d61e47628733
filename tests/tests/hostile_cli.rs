//! Hostile files through the real binary: every case of `footprint_tests::hostile` makes
//! `footprint render` exit 2 with a message that names the file and the problem, never a
//! panic; and truncations of every sample model at many offsets do the same (or load, when
//! the cut falls after everything the scene needs).

use std::path::Path;

use footprint_tests::hostile::cases;
use footprint_tests::{run, sample_models};

fn render(scene: &Path, out: &Path) -> std::process::Output {
    run(&[
        "render",
        &scene.display().to_string(),
        "--size",
        "16x16",
        "--output",
        &out.display().to_string(),
        "--force",
    ])
}

#[test]
fn every_hostile_file_exits_2_naming_the_file_and_the_problem() {
    let root = std::env::temp_dir().join(format!("footprint-hostile-cli-{}", std::process::id()));
    let mut failures = Vec::new();
    for case in cases() {
        let dir = root.join(case.name);
        std::fs::create_dir_all(&dir).unwrap();
        for (name, bytes) in &case.files {
            std::fs::write(dir.join(name), bytes).unwrap();
        }
        let main = dir.join(&case.files[0].0);
        let out = render(&main, &dir.join("out.png"));
        let stderr = String::from_utf8_lossy(&out.stderr).to_string();
        let lower = stderr.to_lowercase();
        let mut problems = Vec::new();
        if out.status.code() != Some(2) {
            problems.push(format!("exit {:?}", out.status.code()));
        }
        if lower.contains("panicked") || lower.contains("panic") {
            problems.push("a panic".to_owned());
        }
        if !stderr.contains(&case.files[0].0) {
            problems.push("the file is not named".to_owned());
        }
        for word in case.expect {
            if !lower.contains(word) {
                problems.push(format!("no {word:?}"));
            }
        }
        if dir.join("out.png").exists() {
            problems.push("an image was written".to_owned());
        }
        if !problems.is_empty() {
            failures.push(format!(
                "{}: {} — stderr: {}",
                case.name,
                problems.join(", "),
                stderr.trim()
            ));
        }
    }
    let _ = std::fs::remove_dir_all(&root);
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn truncated_sample_models_exit_2_or_render_never_panic() {
    let Some(assets) = sample_models("truncated_sample_models_exit_2_or_render_never_panic") else {
        return;
    };
    let root = std::env::temp_dir().join(format!("footprint-truncated-cli-{}", std::process::id()));
    std::fs::create_dir_all(&root).unwrap();
    let mut glbs: Vec<_> = std::fs::read_dir(&assets)
        .unwrap()
        .flatten()
        .flat_map(|d| std::fs::read_dir(d.path()).into_iter().flatten().flatten())
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "glb"))
        .collect();
    glbs.sort();
    assert!(
        !glbs.is_empty(),
        "no .glb sample models in {}",
        assets.display()
    );
    let mut runs = 0;
    let mut failures = Vec::new();
    for glb in &glbs {
        let bytes = std::fs::read(glb).unwrap();
        // Six cuts per model through the real binary (the exhaustive sweep over offsets runs
        // in core's tests, in process): header, JSON, binary chunk, near the end.
        for fraction in [0.001, 0.01, 0.1, 0.4, 0.7, 0.99] {
            let cut = ((bytes.len() as f64 * fraction) as usize).max(1);
            let name = format!(
                "{}-cut-{cut}.glb",
                glb.file_stem().unwrap().to_string_lossy()
            );
            let path = root.join(&name);
            std::fs::write(&path, &bytes[..cut]).unwrap();
            let out = render(&path, &root.join("out.png"));
            runs += 1;
            let stderr = String::from_utf8_lossy(&out.stderr).to_string();
            let ok = match out.status.code() {
                Some(0) => true,
                Some(2) => stderr.contains(&name),
                _ => false,
            };
            if !ok || stderr.to_lowercase().contains("panic") {
                failures.push(format!(
                    "{name}: exit {:?}: {}",
                    out.status.code(),
                    stderr.trim()
                ));
            }
        }
    }
    let _ = std::fs::remove_dir_all(&root);
    eprintln!("{runs} truncated files rendered");
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn nan_positions_render_with_a_warning_naming_the_dropped_triangles() {
    use footprint_tests::hostile::{glb, triangle, triangle_bin};
    let dir = std::env::temp_dir().join(format!("footprint-nan-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("nan-corner.glb");
    let bin = triangle_bin([[0.0, 0.0, 0.0], [f32::NAN, 0.0, 0.0], [0.0, 1.0, 0.0]]);
    std::fs::write(&path, glb(&triangle(), &bin)).unwrap();
    let out = render(&path, &dir.join("out.png"));
    let stderr = String::from_utf8_lossy(&out.stderr).to_string();
    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    assert!(
        stderr.contains("warning:")
            && stderr.contains("nan-corner.glb")
            && stderr.contains("dropped 1 triangles"),
        "{stderr}"
    );
}
