//! glTF export: every built-in scene is written with `write_gltf`, validated by the `gltf`
//! crate, loaded back with `Scene::load` and compared with the original, field by field and
//! by rendering both.
//!
//! The built-in textures are drawn in floating-point sRGB, so they are written as 16-bit
//! PNGs and come back within 16-bit quantisation (< 1.8e-5 per channel, linear), not bit for
//! bit; everything else (vertices, uvs, indices, materials, camera positions and fields of
//! view) comes back exactly.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use footprint_core::bvh::Bvh;
use footprint_core::camera::Camera;
use footprint_core::filter::FilterKind;
use footprint_core::render::{Framebuffer, RenderSettings, render_blocking};
use footprint_core::scene::{
    AlphaMode, BUILTIN_NAMES, Material, Mesh, NamedCamera, Scene, SceneError, TextureBinding,
    UvTransform, write_gltf,
};
use footprint_core::texture::wrap::WrapMode;
use footprint_core::texture::{ColorSpace, Texture};
use glam::{Vec2, Vec3, Vec4};

/// The bound on a texel's round-trip error through a 16-bit sRGB PNG: half a code
/// (0.5 / 65535 in encoded units) times the steepest slope of the sRGB decode (2.4 / 1.055 ·
/// 1 ≈ 2.27 at 1.0) is 1.74e-5.
const TEXEL_TOLERANCE: f32 = 1.8e-5;

/// A fresh, empty folder for one test.
fn temp_dir(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "footprint-gltf-export-{tag}-{}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The names in `dir`, sorted.
fn listing(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

fn load(path: &Path) -> Scene {
    Scene::load(path.to_str().unwrap()).unwrap_or_else(|e| panic!("{e}"))
}

/// The largest difference of any channel of any texel, textures compared in order.
fn max_texel_difference(a: &Scene, b: &Scene) -> f32 {
    assert_eq!(a.textures.len(), b.textures.len());
    let mut worst = 0.0f32;
    for (ta, tb) in a.textures.iter().zip(&b.textures) {
        assert_eq!(
            (ta.width_px(), ta.height_px()),
            (tb.width_px(), tb.height_px())
        );
        for (x, y) in ta.texels().iter().zip(tb.texels()) {
            worst = worst.max((x - y).abs().max_element());
        }
    }
    worst
}

fn render(scene: &Arc<Scene>, camera: Camera, filter: FilterKind) -> Framebuffer {
    let bvh = Arc::new(Bvh::build(scene));
    let mut settings = RenderSettings::new(160, 90, camera);
    // The final pass overwrites every pixel; the coarse ones would only cost time.
    settings.coarse_blocks_px.clear();
    render_blocking(Arc::clone(scene), bvh, settings, filter.build()).0
}

/// Validates the written file with the `gltf` crate: the JSON alone, then with its buffer
/// and images resolved and decoded by the crate's own importer.
fn validate_with_gltf_crate(path: &Path) -> gltf::Document {
    let gltf = gltf::Gltf::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let (_, buffers, images) =
        gltf::import(path).unwrap_or_else(|e| panic!("import {}: {e}", path.display()));
    assert_eq!(buffers.len(), gltf.buffers().len());
    assert_eq!(images.len(), gltf.images().len());
    gltf.document
}

fn assert_meshes_equal(original: &Scene, loaded: &Scene) {
    assert_eq!(loaded.triangle_count(), original.triangle_count());
    assert_eq!(loaded.meshes.len(), original.meshes.len());
    for (a, b) in original.meshes.iter().zip(&loaded.meshes) {
        assert_eq!(a.name, b.name);
        assert_eq!(a.material, b.material, "{}", a.name);
        assert_eq!(a.positions, b.positions, "{}", a.name);
        // The loader normalises normals again, which moves them by an ulp or two; only
        // Lambert shading reads them.
        assert_eq!(a.normals.len(), b.normals.len(), "{}", a.name);
        for (x, y) in a.normals.iter().zip(&b.normals) {
            assert!(x.abs_diff_eq(*y, 1e-6), "{}: normal {x} vs {y}", a.name);
        }
        assert_eq!(a.tex_coords, b.tex_coords, "{}", a.name);
        assert_eq!(a.triangles, b.triangles, "{}", a.name);
    }
}

/// The loader appends glTF's default material for primitives without one; the rest must be
/// the scene's materials, in order and equal in every field.
fn assert_materials_equal(original: &Scene, loaded: &Scene) {
    let n = original.materials.len();
    assert_eq!(loaded.materials.len(), n + 1);
    assert_eq!(&loaded.materials[..n], &original.materials[..]);
    assert_eq!(loaded.materials[n], Material::default());
}

/// Cameras come back with the same name, position, field of view and aspect, exactly, and
/// the same view basis to f32 rounding. (The loader moves the target along the view to the
/// scene's centre depth and keeps the orthogonalised up, so those fields differ by design.)
fn assert_cameras_equal(original: &Scene, loaded: &Scene) {
    assert_eq!(loaded.cameras.len(), original.cameras.len());
    for (a, b) in original.cameras.iter().zip(&loaded.cameras) {
        assert_eq!(a.name, b.name);
        let (ca, cb) = (&a.camera, &b.camera);
        assert_eq!(ca.position, cb.position, "{}", a.name);
        assert_eq!(ca.vertical_fov_rad, cb.vertical_fov_rad, "{}", a.name);
        assert_eq!(ca.aspect, cb.aspect, "{}", a.name);
        let (ra, ua, ba) = ca.basis();
        let (rb, ub, bb) = cb.basis();
        for (x, y) in [(ra, rb), (ua, ub), (ba, bb)] {
            assert!(x.abs_diff_eq(y, 1e-6), "{}: {x} vs {y}", a.name);
        }
        // The same primary rays through the image's corners and centre, to f32 rounding.
        let (ga, gb) = (ca.rays(160, 90), cb.rays(160, 90));
        for (x, y) in [
            (0.0, 0.0),
            (160.0, 0.0),
            (160.0, 90.0),
            (0.0, 90.0),
            (80.0, 45.0),
        ] {
            let (da, db) = (ga.ray(x, y).direction, gb.ray(x, y).direction);
            assert!(
                da.abs_diff_eq(db, 1e-5),
                "{} at ({x}, {y}): {da} vs {db}",
                a.name
            );
        }
    }
}

/// Renders `original` and `loaded` through every camera of `original` with the quadtree and
/// bilinear filters: the hits must be identical and the colours within `tolerance`.
/// Returns the largest colour difference seen.
fn assert_renders_match(original: &Scene, loaded: &Scene, tolerance: f32) -> f32 {
    let original = Arc::new(original.clone());
    // glTF has no background colour; the writer records it in the scene's extras and the
    // loader reads it back.
    assert_eq!(loaded.background, original.background);
    let loaded = Arc::new(loaded.clone());
    let mut worst = 0.0f32;
    for index in 0..original.cameras.len() {
        // Both renders use the original camera, so that any difference comes from the
        // exported geometry, materials and textures; the camera round trip is checked by
        // `assert_cameras_equal` (its rays agree to f32 rounding, not bit for bit).
        let camera = original.camera(index, 160.0 / 90.0).unwrap();
        for filter in [FilterKind::Quadtree, FilterKind::Bilinear] {
            let a = render(&original, camera.clone(), filter);
            let b = render(&loaded, camera.clone(), filter);
            let what = format!("{} camera {index} {}", original.name, filter.name());
            assert!(a.hits() == b.hits(), "{what}: hits differ");
            assert!(a.hits().iter().any(|h| h.is_hit()), "{what}: nothing hit");
            for (i, (x, y)) in a.colors().iter().zip(b.colors()).enumerate() {
                let d = (*x - *y).abs().max_element();
                assert!(d <= tolerance, "{what}: pixel {i}: {x} vs {y}");
                worst = worst.max(d);
            }
        }
    }
    worst
}

#[test]
fn every_builtin_scene_round_trips_through_gltf() {
    let dir = temp_dir("builtins");
    for name in BUILTIN_NAMES {
        let original = Scene::load(&format!("builtin:{name}")).unwrap();
        let path = dir.join(format!("{name}.gltf"));
        let written = write_gltf(&original, &path).unwrap();

        // The .gltf first, then one PNG per texture, and nothing else left in the folder.
        assert_eq!(written[0], path);
        assert_eq!(written.len(), original.textures.len() + 1);
        for (i, png) in written[1..].iter().enumerate() {
            assert_eq!(png, &dir.join(format!("{name}_texture{i}.png")));
            // Drawn in float sRGB, most built-ins need the 16-bit PNG; a texture whose texels
            // are exact in 8 bits (builtin:grazing's black and white) gets the 8-bit one. The
            // texel checks below hold either way.
            let color = image::open(png).unwrap().color();
            let expected = if *name == "grazing" {
                image::ColorType::Rgba8
            } else {
                image::ColorType::Rgba16
            };
            assert_eq!(color, expected, "{}", png.display());
        }

        let document = validate_with_gltf_crate(&path);
        assert_eq!(document.cameras().len(), original.cameras.len());
        assert_eq!(document.materials().len(), original.materials.len());
        let uses_transform = original.materials.iter().any(|m| {
            m.base_color_texture
                .as_ref()
                .is_some_and(|b| !b.transform.is_identity())
        });
        assert_eq!(
            document
                .extensions_used()
                .any(|e| e == "KHR_texture_transform"),
            uses_transform,
            "{name}"
        );

        let loaded = load(&path);
        assert_meshes_equal(&original, &loaded);
        assert_materials_equal(&original, &loaded);
        assert_cameras_equal(&original, &loaded);
        let texel_error = max_texel_difference(&original, &loaded);
        assert!(texel_error <= TEXEL_TOLERANCE, "{name}: {texel_error}");

        // Both filters are convex combinations of texels with weights that depend only on
        // the (identical) geometry and rays, so a pixel moves by at most the largest texel
        // error, plus f32 rounding of the sums (far below 1e-6 for values in [0, 1]).
        let color_error = assert_renders_match(&original, &loaded, texel_error + 1e-6);
        eprintln!(
            "builtin:{name}: max texel error {texel_error:e}, max pixel error {color_error:e}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn exporting_a_reloaded_scene_writes_the_same_texels() {
    // The 16-bit codes are the nearest for the loader's decode, so a second round trip is
    // exact: export → load → export → load changes nothing after the first load.
    let dir = temp_dir("twice");
    let original = Scene::load("builtin:room").unwrap();
    let first = load(&write_gltf(&original, &dir.join("first.gltf")).unwrap()[0]);
    let second = load(&write_gltf(&first, &dir.join("second.gltf")).unwrap()[0]);
    assert_eq!(max_texel_difference(&first, &second), 0.0);
    assert_meshes_equal(&first, &second);
    assert_materials_equal(&original, &second);
    let _ = std::fs::remove_dir_all(&dir);
}

/// A one-quad scene with what the built-ins do not use: a second uv set, a texture
/// transform with an offset, mixed wrap modes, BLEND, single-sided, a tinted factor, a mesh
/// without normals, and an 8-bit texture with partial alpha.
fn feature_scene() -> Scene {
    // Straight-alpha sRGB values that are exact 8-bit codes.
    let codes: [[u8; 4]; 4] = [
        [255, 0, 0, 255],
        [12, 200, 77, 128],
        [0, 0, 0, 0],
        [250, 251, 252, 1],
    ];
    let rgba: Vec<f32> = codes.iter().flatten().map(|&c| c as f32 / 255.0).collect();
    let texture = Texture::from_straight_rgba("codes", 2, 2, &rgba, ColorSpace::Srgb).unwrap();
    let material = |name: &str, alpha_mode, double_sided, tex_coord| Material {
        name: name.to_owned(),
        base_color_factor: Vec4::new(0.9, 0.8, 0.7, 1.0),
        base_color_texture: Some(TextureBinding {
            texture: 0,
            tex_coord,
            wrap_u: WrapMode::MirroredRepeat,
            wrap_v: WrapMode::ClampToEdge,
            transform: UvTransform {
                offset: Vec2::new(0.25, -0.5),
                rotation_rad: 0.3,
                scale: Vec2::new(2.0, 0.5),
            },
        }),
        alpha_mode,
        double_sided,
    };
    let quad = |name: &str, centre: Vec3, material| Mesh {
        name: name.to_owned(),
        material,
        positions: [(-1.0, 1.0), (1.0, 1.0), (1.0, -1.0), (-1.0, -1.0)]
            .map(|(x, y)| centre + Vec3::new(x, y, 0.0))
            .to_vec(),
        normals: vec![],
        tex_coords: [
            vec![Vec2::ZERO, Vec2::X, Vec2::ONE, Vec2::Y],
            vec![Vec2::ZERO, Vec2::X * 3.0, Vec2::ONE * 3.0, Vec2::Y * 3.0],
        ],
        triangles: vec![[0, 3, 2], [0, 2, 1]],
    };
    Scene {
        name: "features".to_owned(),
        meshes: vec![
            quad("blend", Vec3::new(-0.8, 0.0, 0.0), 0),
            // Behind and beside the blended quad, which hides what it covers.
            quad("mask", Vec3::new(1.0, 0.3, -1.0), 1),
            // No triangles: skipped by the export.
            Mesh {
                name: "empty".to_owned(),
                ..Default::default()
            },
        ],
        materials: vec![
            material("blend single-sided uv1", AlphaMode::Blend, false, 1),
            material("mask uv0", AlphaMode::Mask { cutoff: 0.3 }, true, 0),
        ],
        textures: vec![Arc::new(texture)],
        cameras: vec![NamedCamera {
            name: "straight on".to_owned(),
            camera: Camera::look_at(Vec3::new(0.2, 0.1, 4.0), Vec3::ZERO, 0.8, 1.5),
        }],
        background: Vec4::new(0.1, 0.2, 0.3, 1.0),
        ..Default::default()
    }
}

#[test]
fn eight_bit_textures_and_other_features_round_trip_bit_for_bit() {
    let dir = temp_dir("features");
    let mut original = feature_scene();
    let path = dir.join("with space.gltf");
    let written = write_gltf(&original, &path).unwrap();
    assert_eq!(written[1], dir.join("with space_texture0.png"));
    assert_eq!(
        image::open(&written[1]).unwrap().color(),
        image::ColorType::Rgba8
    );
    validate_with_gltf_crate(&path);
    let loaded = load(&path);

    // The mesh without triangles is not exported.
    original.meshes.pop();
    assert_meshes_equal(&original, &loaded);
    assert_materials_equal(&original, &loaded);
    assert_cameras_equal(&original, &loaded);
    assert_eq!(max_texel_difference(&original, &loaded), 0.0);
    for (a, b) in original.textures[0]
        .texels()
        .iter()
        .zip(loaded.textures[0].texels())
    {
        assert_eq!(
            a.to_array().map(f32::to_bits),
            b.to_array().map(f32::to_bits)
        );
    }
    // Exact texels, geometry and rays: bit-identical colours.
    assert_eq!(assert_renders_match(&original, &loaded, 0.0), 0.0);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn errors_name_the_file_and_leave_no_partial_set() {
    let dir = temp_dir("errors");
    let scene = Scene::load("builtin:checker").unwrap();

    let missing = dir.join("no such folder").join("x.gltf");
    let err = write_gltf(&scene, &missing).unwrap_err();
    assert!(matches!(err, SceneError::Write { .. }), "{err}");
    assert!(err.to_string().contains("no such folder"), "{err}");

    let err = write_gltf(&scene, &dir.join("x.glb")).unwrap_err();
    assert!(matches!(err, SceneError::Export { .. }), "{err}");
    assert!(err.to_string().contains("x.glb"), "{err}");

    // A folder where the .gltf should go: the images are written and renamed first, then
    // renaming the .gltf fails, and every file of the call must be gone again.
    std::fs::create_dir(dir.join("busy.gltf")).unwrap();
    let err = write_gltf(&scene, &dir.join("busy.gltf")).unwrap_err();
    assert!(matches!(err, SceneError::Write { .. }), "{err}");
    assert!(err.to_string().contains("busy.gltf"), "{err}");
    assert_eq!(listing(&dir), ["busy.gltf"]);

    // Bad scene data is refused before anything is written.
    let mut bad = scene.clone();
    bad.materials[0]
        .base_color_texture
        .as_mut()
        .unwrap()
        .texture = 99;
    let err = write_gltf(&bad, &dir.join("bad.gltf")).unwrap_err();
    assert!(matches!(err, SceneError::Export { .. }), "{err}");
    assert!(err.to_string().contains("texture 99"), "{err}");
    assert_eq!(listing(&dir), ["busy.gltf"]);
    let _ = std::fs::remove_dir_all(&dir);
}
