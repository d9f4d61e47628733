//! Every glTF sample model in `../shared/assets/` loads and renders.

use std::path::PathBuf;
use std::sync::Arc;

use footprint_core::bvh::Bvh;
use footprint_core::filter::FilterKind;
use footprint_core::render::{RenderSettings, render_blocking};
use footprint_core::scene::Scene;

/// The shared sample models, by path relative to the workspace root (never copied).
fn assets() -> PathBuf {
    footprint_tests::shared_assets()
}

fn sample_files() -> Vec<PathBuf> {
    let mut out = Vec::new();
    for entry in std::fs::read_dir(assets()).expect("../shared/assets exists") {
        let dir = entry.unwrap().path();
        if !dir.is_dir() {
            continue;
        }
        for f in std::fs::read_dir(&dir).unwrap() {
            let f = f.unwrap().path();
            if matches!(f.extension().and_then(|e| e.to_str()), Some("gltf" | "glb")) {
                out.push(f);
            }
        }
    }
    out.sort();
    out
}

#[test]
fn every_sample_model_loads_and_renders_something() {
    if footprint_tests::sample_models("every_sample_model_loads_and_renders_something").is_none() {
        return;
    }
    let files = sample_files();
    // The folder holds 15 models; finding fewer means the test is not looking where it should.
    assert!(files.len() >= 15, "found only {files:?}");
    for file in files {
        let name = file.display().to_string();
        let scene = Scene::load(&name).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(scene.triangle_count() > 0, "{name} has no triangles");
        // Every texture binding refers to a decoded texture, every mesh to a material.
        for m in &scene.meshes {
            assert!(m.material < scene.materials.len(), "{name}");
            if let Some(b) = &scene.materials[m.material].base_color_texture {
                assert!(b.texture < scene.textures.len(), "{name}");
            }
        }
        let scene = Arc::new(scene);
        let bvh = Arc::new(Bvh::build(&scene));
        assert_eq!(bvh.triangle_count(), scene.triangle_count(), "{name}");
        let camera = scene.camera(0, 16.0 / 9.0).unwrap();
        let mut settings = RenderSettings::new(96, 54, camera);
        settings.coarse_blocks_px = vec![4];
        let (fb, report) =
            render_blocking(scene.clone(), bvh, settings, FilterKind::Bilinear.build());
        assert!(report.finished, "{name}");
        let hits = fb.hits().iter().filter(|h| h.is_hit()).count();
        // Duck's own camera shows it at about 4 % of the frame; 2 % still proves a hit.
        assert!(
            hits > 96 * 54 / 50,
            "{name}: only {hits} pixels hit the model"
        );
        // The model must show more than one colour (textures or factors actually shaded).
        let first = fb.colors().iter().find(|_| true).copied().unwrap();
        let distinct = fb
            .colors()
            .iter()
            .filter(|c| (**c - first).abs().max_element() > 0.02)
            .count();
        assert!(distinct > 50, "{name}: the image is nearly flat");
    }
}
