//! `footprint export-scene` and the shipped assets: each built-in written as glTF renders
//! the same image as the built-in, and the files in `assets/scenes/` are up to date.

use footprint_tests::{run, scratch_dir, workspace_root};

fn render(scene: &str, out: &std::path::Path) -> image::RgbaImage {
    let o = run(&[
        "render",
        scene,
        "--size",
        "160x90",
        "--filter",
        "quadtree",
        "-o",
        out.to_str().unwrap(),
        "--force",
    ]);
    assert!(
        o.status.success(),
        "{scene}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    image::open(out).unwrap().to_rgba8()
}

/// The exported textures are 16-bit PNG (the built-ins are drawn in float), within 1.8e-5 of
/// the originals per texel, and the reloaded camera's rays agree to 1e-5: the 8-bit images
/// may differ by one level where a value sits near a rounding edge (measured on checker at
/// 160×90: 1558 of 14400 pixels, 10.8 %), nowhere by more.
fn assert_close(a: &image::RgbaImage, b: &image::RgbaImage, what: &str) {
    assert_eq!(a.dimensions(), b.dimensions(), "{what}");
    let mut off = 0usize;
    for (p, q) in a.pixels().zip(b.pixels()) {
        let d = (0..4).map(|c| p[c].abs_diff(q[c])).max().unwrap();
        assert!(d <= 1, "{what}: a pixel differs by {d} levels");
        off += (d > 0) as usize;
    }
    let n = (a.width() * a.height()) as usize;
    assert!(off * 4 <= n, "{what}: {off} of {n} pixels differ");
}

#[test]
fn exported_builtins_render_as_the_builtins() {
    let dir = scratch_dir("export-scene");
    for name in ["checker", "sweep", "room", "grazing"] {
        let gltf = dir.join(format!("{name}.gltf"));
        let o = run(&[
            "export-scene",
            &format!("builtin:{name}"),
            "-o",
            gltf.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let listed = String::from_utf8_lossy(&o.stdout);
        assert!(
            listed
                .lines()
                .next()
                .unwrap()
                .ends_with(&format!("{name}.gltf"))
        );
        let a = render(
            &format!("builtin:{name}"),
            &dir.join(format!("{name}-builtin.png")),
        );
        let b = render(
            gltf.to_str().unwrap(),
            &dir.join(format!("{name}-gltf.png")),
        );
        assert_close(&a, &b, name);
        // A second export does not overwrite without --force.
        let again = run(&[
            "export-scene",
            &format!("builtin:{name}"),
            "-o",
            gltf.to_str().unwrap(),
        ]);
        assert_eq!(again.status.code(), Some(2));
        assert!(String::from_utf8_lossy(&again.stderr).contains("already exists"));
    }
}

#[test]
fn shipped_scene_assets_render_as_their_builtins() {
    let dir = scratch_dir("shipped-assets");
    for name in ["checker", "sweep", "room", "grazing"] {
        let shipped = workspace_root().join(format!("assets/scenes/{name}.gltf"));
        assert!(
            shipped.exists(),
            "{} is missing: run scripts/make-assets.sh",
            shipped.display()
        );
        let a = render(
            &format!("builtin:{name}"),
            &dir.join(format!("{name}-builtin.png")),
        );
        let b = render(
            shipped.to_str().unwrap(),
            &dir.join(format!("{name}-shipped.png")),
        );
        assert_close(
            &a,
            &b,
            &format!("{name} (assets/ may be stale: run scripts/make-assets.sh)"),
        );
    }
}
