//! Writes the two large scenes `docs/robustness.md` measures (not committed: they are
//! gigabytes and minutes to make, and take seconds to write again):
//!
//! - `texture DIR SIDE`: `DIR/big-texture.gltf`, one quad textured with a SIDE × SIDE 8-bit
//!   sRGB PNG (a one-texel checker under a colour ramp, so every level of the pyramid differs).
//! - `mesh DIR TRIANGLES`: `DIR/big-mesh.gltf`, a rippled grid of about TRIANGLES triangles
//!   under a 1024² texture, written by [`write_gltf`].
//!
//! - `render FILE`: loads FILE, builds its BVH and renders 1280 × 720 with the quadtree
//!   filter, printing each step's seconds and the process's peak resident memory
//!   (Linux's `VmHWM`): the figures `docs/robustness.md` records.
//!
//! `cargo run --release -p footprint-core --example big_scene -- texture /tmp/big 16384`

use std::path::Path;
use std::sync::Arc;

use footprint_core::camera::Camera;
use footprint_core::glam::{Vec2, Vec3, Vec4};
use footprint_core::scene::{
    AlphaMode, Material, Mesh, NamedCamera, Scene, TextureBinding, UvTransform, write_gltf,
};
use footprint_core::texture::Texture;
use footprint_core::texture::wrap::WrapMode;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if let [what, file] = args.as_slice()
        && what == "render"
    {
        return render(Path::new(file));
    }
    let [what, dir, size] = args.as_slice() else {
        return Err(
            "usage: big_scene texture|mesh DIR SIDE|TRIANGLES, or big_scene render FILE".into(),
        );
    };
    let dir = Path::new(dir);
    std::fs::create_dir_all(dir)?;
    let size: u32 = size.parse()?;
    match what.as_str() {
        "texture" => write_big_texture(dir, size),
        "mesh" => write_big_mesh(dir, size),
        other => Err(format!("unknown scene {other:?}: texture or mesh").into()),
    }
}

/// Peak resident memory of this process so far, GiB.
fn peak_rss_gib() -> f64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<f64>().ok())
        .map_or(f64::NAN, |kib| kib / (1024.0 * 1024.0))
}

fn render(path: &Path) -> Result<(), Box<dyn std::error::Error>> {
    use footprint_core::bvh::Bvh;
    use footprint_core::filter::FilterKind;
    use footprint_core::render::{RenderSettings, render_blocking};
    let t = std::time::Instant::now();
    let scene = Scene::load(&path.display().to_string())?;
    let load_secs = t.elapsed().as_secs_f64();
    for w in &scene.warnings {
        println!("warning: {w}");
    }
    println!(
        "loaded {} triangles, {} textures ({}) in {load_secs:.2} s; peak RSS {:.2} GiB",
        scene.triangle_count(),
        scene.textures.len(),
        scene
            .textures
            .iter()
            .map(|t| format!("{}×{}", t.width_px(), t.height_px()))
            .collect::<Vec<_>>()
            .join(", "),
        peak_rss_gib()
    );
    let t = std::time::Instant::now();
    let scene = Arc::new(scene);
    let bvh = Arc::new(Bvh::build(&scene));
    println!(
        "BVH in {:.2} s; peak RSS {:.2} GiB",
        t.elapsed().as_secs_f64(),
        peak_rss_gib()
    );
    let (w, h) = (1280, 720);
    let camera = scene
        .camera(0, w as f32 / h as f32)
        .ok_or("the scene has no camera")?;
    let t = std::time::Instant::now();
    let (fb, report) = render_blocking(
        scene.clone(),
        bvh,
        RenderSettings::new(w, h, camera),
        FilterKind::Quadtree.build(),
    );
    if let Some(e) = report.error {
        return Err(e.into());
    }
    let hits = fb.hits().iter().filter(|p| p.is_hit()).count();
    println!(
        "rendered {w}×{h} quadtree (pyramids built on first use) in {:.2} s, {hits} pixels hit; peak RSS {:.2} GiB",
        t.elapsed().as_secs_f64(),
        peak_rss_gib()
    );
    let out = path.with_extension("render.png");
    fb.to_srgb8().save(&out)?;
    println!("wrote {}", out.display());
    Ok(())
}

fn write_big_texture(dir: &Path, side: u32) -> Result<(), Box<dyn std::error::Error>> {
    let png = dir.join("big-texture.png");
    let image = image::RgbImage::from_fn(side, side, |x, y| {
        let check = ((x ^ y) & 1) as u8;
        let r = (x as u64 * 255 / side as u64) as u8;
        let g = (y as u64 * 255 / side as u64) as u8;
        if check == 1 {
            image::Rgb([r, g, 200])
        } else {
            image::Rgb([255 - r, 255 - g, 40])
        }
    });
    image.save(&png)?;
    drop(image);
    // One quad facing +Z, uv (0,0) at the top left, and a camera that sees it whole.
    let positions: [f32; 12] = [-1., 1., 0., 1., 1., 0., 1., -1., 0., -1., -1., 0.];
    let uvs: [f32; 8] = [0., 0., 1., 0., 1., 1., 0., 1.];
    let indices: [u16; 6] = [0, 3, 2, 0, 2, 1];
    let mut bin = Vec::new();
    bin.extend(positions.iter().flat_map(|f| f.to_le_bytes()));
    bin.extend(uvs.iter().flat_map(|f| f.to_le_bytes()));
    bin.extend(indices.iter().flat_map(|i| i.to_le_bytes()));
    std::fs::write(dir.join("big-texture.bin"), &bin)?;
    let doc = serde_json::json!({
        "asset": {"version": "2.0", "generator": "footprint big_scene example"},
        "scene": 0,
        "scenes": [{"nodes": [0, 1]}],
        "nodes": [{"mesh": 0}, {"camera": 0, "translation": [0.0, 0.0, 2.6]}],
        "cameras": [{"type": "perspective", "perspective": {"yfov": 0.7, "znear": 0.01, "aspectRatio": 1.777}}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "TEXCOORD_0": 1}, "indices": 2, "material": 0}]}],
        "materials": [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}, "metallicFactor": 0.0}}],
        "textures": [{"source": 0}],
        "images": [{"uri": "big-texture.png"}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3",
             "min": [-1.0, -1.0, 0.0], "max": [1.0, 1.0, 0.0]},
            {"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC2"},
            {"bufferView": 2, "componentType": 5123, "count": 6, "type": "SCALAR"}
        ],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": 48},
            {"buffer": 0, "byteOffset": 48, "byteLength": 32},
            {"buffer": 0, "byteOffset": 80, "byteLength": 12}
        ],
        "buffers": [{"uri": "big-texture.bin", "byteLength": bin.len()}]
    });
    std::fs::write(
        dir.join("big-texture.gltf"),
        serde_json::to_vec_pretty(&doc)?,
    )?;
    println!("wrote {}", dir.join("big-texture.gltf").display());
    Ok(())
}

fn write_big_mesh(dir: &Path, triangles: u32) -> Result<(), Box<dyn std::error::Error>> {
    // A grid of n × n quads, two triangles each.
    let n = ((triangles as f64 / 2.0).sqrt().ceil() as u32).max(1);
    let mut positions = Vec::with_capacity(((n + 1) * (n + 1)) as usize);
    let mut uvs = Vec::with_capacity(positions.capacity());
    for j in 0..=n {
        for i in 0..=n {
            let (s, t) = (i as f32 / n as f32, j as f32 / n as f32);
            let height = 0.05 * ((s * 40.0).sin() * (t * 40.0).cos());
            positions.push(Vec3::new(2.0 * s - 1.0, height, 2.0 * t - 1.0));
            uvs.push(Vec2::new(8.0 * s, 8.0 * t));
        }
    }
    let mut tris = Vec::with_capacity((2 * n * n) as usize);
    for j in 0..n {
        for i in 0..n {
            let a = j * (n + 1) + i;
            let (b, c, d) = (a + 1, a + n + 1, a + n + 2);
            tris.push([a, c, b]);
            tris.push([b, c, d]);
        }
    }
    let side = 1024u32;
    let texels = (0..side * side)
        .map(|i| {
            let (x, y) = (i % side, i / side);
            if ((x / 16) ^ (y / 16)) & 1 == 1 {
                Vec4::new(0.8, 0.8, 0.8, 1.0)
            } else {
                Vec4::new(0.05, 0.1, 0.3, 1.0)
            }
        })
        .collect();
    let texture = Texture::from_linear_premultiplied("grid", side, side, texels)?;
    let count = tris.len();
    let scene = Scene {
        name: "big-mesh".to_owned(),
        meshes: vec![Mesh {
            name: "grid".to_owned(),
            material: 0,
            positions,
            normals: Vec::new(),
            tex_coords: [uvs, Vec::new()],
            triangles: tris,
        }],
        materials: vec![Material {
            name: "grid".to_owned(),
            base_color_factor: Vec4::ONE,
            base_color_texture: Some(TextureBinding {
                texture: 0,
                tex_coord: 0,
                wrap_u: WrapMode::Repeat,
                wrap_v: WrapMode::Repeat,
                transform: UvTransform::IDENTITY,
            }),
            alpha_mode: AlphaMode::Opaque,
            double_sided: true,
        }],
        textures: vec![Arc::new(texture)],
        cameras: vec![NamedCamera {
            name: "overview".to_owned(),
            camera: Camera::look_at(Vec3::new(0.0, 0.9, 1.6), Vec3::ZERO, 0.8, 16.0 / 9.0),
        }],
        ..Default::default()
    };
    let path = dir.join("big-mesh.gltf");
    write_gltf(&scene, &path)?;
    println!("wrote {} ({count} triangles)", path.display());
    Ok(())
}
