//! glTF 2.0 export: a [`Scene`] as a `.gltf` JSON file with its geometry in one embedded
//! base64 buffer and every texture as a PNG beside it.
//!
//! The file is written so that [`Scene::load`] gives back the same scene: the same meshes
//! (world-space vertices, bit for bit), materials, texture bindings, cameras and texels (bit
//! for bit when a texture is exactly 8-bit sRGB, else within 16-bit quantisation; see
//! [`write_gltf`]). What glTF cannot hold is left out: the background colour and the
//! Lambert light (the background is recorded in the scene's `extras`, which the loader reads back).

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use base64::Engine as _;
use glam::{Vec2, Vec3, Vec4};
use serde_json::{Value, json};

use super::{AlphaMode, Mesh, Scene, SceneError, UvTransform};
use crate::texture::wrap::WrapMode;
use crate::texture::{ColorSpace, Texture, encode_srgb8, linear_to_srgb, srgb_to_linear_fast};

/// glTF `componentType` FLOAT.
const FLOAT: u32 = 5126;
/// glTF `componentType` UNSIGNED_INT.
const UNSIGNED_INT: u32 = 5125;
/// glTF bufferView target ARRAY_BUFFER (vertex attributes).
const ARRAY_BUFFER: u32 = 34962;
/// glTF bufferView target ELEMENT_ARRAY_BUFFER (indices).
const ELEMENT_ARRAY_BUFFER: u32 = 34963;
/// glTF sampler filter LINEAR.
const LINEAR: u32 = 9729;
/// glTF sampler filter LINEAR_MIPMAP_LINEAR.
const LINEAR_MIPMAP_LINEAR: u32 = 9987;
/// The near plane written for every camera, in scene units (metres in the built-ins). glTF
/// requires one; Footprint's pinhole camera has none, so it only matters to other renderers.
const CAMERA_ZNEAR: f32 = 0.01;

/// Writes `scene` as a glTF 2.0 file at `path` and returns every file written, the `.gltf`
/// first.
///
/// - **Layout.** `path` must end in `.gltf`. The geometry goes into one buffer embedded in
///   the JSON as a base64 `data:` URI (so the file needs no `.bin` beside it); texture `i` is
///   written beside it as `STEM_texture{i}.png`, where `STEM` is `path`'s file stem.
/// - **Meshes.** One glTF mesh (one triangle primitive: POSITION with min/max, NORMAL when
///   the mesh has normals, every non-empty TEXCOORD_n, u32 indices) and one node with the
///   identity transform per [`Mesh`], since a `Mesh` is already in world space. Meshes without
///   triangles are skipped: glTF accessors cannot be empty and they render nothing.
/// - **Materials.** Those the exported meshes use, in order (so a scene whose materials are
///   all used reloads with the same indices): base colour factor and texture (with its uv
///   set), the sampler's wrap modes (filters LINEAR / LINEAR_MIPMAP_LINEAR, the closest
///   standard hint of an area filter: the scene does not model filters),
///   `KHR_texture_transform` when not the identity, alpha mode and cutoff, double-sidedness. Metallic 0, roughness 1 and
///   `KHR_materials_unlit` (used, not required) ask other renderers for the unlit look that
///   Footprint judges filters on.
/// - **Cameras.** One perspective camera node per [`super::NamedCamera`], its matrix the
///   camera's `world_from_camera` (glTF cameras look down their local −Z), with yfov, aspect
///   and a near plane of 1 cm; the first camera stays the scene's default view on reload.
/// - **Textures.** Straight-alpha sRGB PNGs. A texture whose texels are exactly the decode
///   of 8-bit sRGB values (anything loaded from an 8-bit file) is written as 8-bit RGBA and
///   reloads bit for bit. Any other (the built-ins are drawn in floating-point sRGB) is
///   written as 16-bit RGBA, each channel the code whose decode by the loader is nearest:
///   the reloaded texels are then within 1.8e-5 of the originals (half a 16-bit step times
///   the sRGB decode's steepest slope, 2.4 / 1.055 at 1.0), and exporting the reloaded scene again
///   writes the same codes. Values outside [0, 1] (float images) are clamped.
///
/// Nothing is written until the whole set is encoded; the files are then written under
/// temporary names in the target folder and renamed into place, the `.gltf` last, so that a
/// failed export never leaves a new `.gltf` beside missing or half-written images; on error
/// the files of this call are removed. Errors name the file.
pub fn write_gltf(scene: &Scene, path: &Path) -> Result<Vec<PathBuf>, SceneError> {
    let export_error = |reason: String| SceneError::Export {
        path: path.to_owned(),
        reason,
    };
    let is_gltf = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("gltf"));
    let stem = match (is_gltf, path.file_stem().and_then(|s| s.to_str())) {
        (true, Some(stem)) if !stem.is_empty() => stem,
        _ => {
            return Err(export_error(
                "the file name must be STEM.gltf with a UTF-8 stem".to_owned(),
            ));
        }
    };
    let folder = path.parent().unwrap_or(Path::new(""));

    // Encode everything first: most errors are found before any file is touched.
    let mut images = Vec::with_capacity(scene.textures.len());
    let mut files: Vec<(PathBuf, Vec<u8>)> = Vec::with_capacity(scene.textures.len() + 1);
    for (i, texture) in scene.textures.iter().enumerate() {
        let file_name = format!("{stem}_texture{i}.png");
        let image_path = folder.join(&file_name);
        let png = encode_png(texture).map_err(|cause| SceneError::EncodeImage {
            path: image_path.clone(),
            cause,
        })?;
        images.push(json!({
            "name": texture.name(),
            "uri": percent_encode(&file_name),
            "mimeType": "image/png",
        }));
        files.push((image_path, png));
    }
    let document = build_document(scene, images).map_err(export_error)?;
    let mut json = serde_json::to_vec_pretty(&document).map_err(|e| export_error(e.to_string()))?;
    json.push(b'\n');
    files.push((path.to_owned(), json));

    write_all_or_nothing(&files)?;
    // The .gltf first, as promised; it was written last.
    let mut written: Vec<PathBuf> = files.into_iter().map(|(p, _)| p).collect();
    written.rotate_right(1);
    Ok(written)
}

/// The glTF JSON of `scene`, with `images` already made (one per texture, in order).
fn build_document(scene: &Scene, images: Vec<Value>) -> Result<Value, String> {
    let mut bin = BinaryBuffer::default();
    let mut extensions_used: Vec<&str> = vec!["KHR_materials_unlit"];

    // Samplers and glTF textures are shared between materials that agree on them, so a
    // texture used with two wrap modes is one image behind two glTF textures.
    let mut samplers: Vec<Value> = Vec::new();
    let mut sampler_of: HashMap<(WrapMode, WrapMode), usize> = HashMap::new();
    let mut textures: Vec<Value> = Vec::new();
    let mut texture_of: HashMap<(usize, usize), usize> = HashMap::new();
    // Only materials some exported mesh uses are written, in order: the loader appends
    // glTF's default material to every scene, and writing it back unused would add one more
    // on every export of a loaded scene.
    let mut used = vec![false; scene.materials.len()];
    for mesh in scene.meshes.iter().filter(|m| !m.triangles.is_empty()) {
        match used.get_mut(mesh.material) {
            Some(u) => *u = true,
            None => {
                return Err(format!(
                    "mesh {:?} uses material {} but the scene has {}",
                    mesh.name,
                    mesh.material,
                    scene.materials.len()
                ));
            }
        }
    }
    let mut gltf_material_of = vec![usize::MAX; scene.materials.len()];
    let mut materials = Vec::with_capacity(scene.materials.len());
    for (index, material) in scene.materials.iter().enumerate() {
        if !used[index] {
            continue;
        }
        gltf_material_of[index] = materials.len();
        let what = format!("material {:?}", material.name);
        let mut pbr = json!({
            "baseColorFactor": finite_vec4(&what, material.base_color_factor)?,
            "metallicFactor": 0.0,
            "roughnessFactor": 1.0,
        });
        if let Some(binding) = &material.base_color_texture {
            if binding.texture >= scene.textures.len() {
                return Err(format!(
                    "{what} uses texture {} but the scene has {}",
                    binding.texture,
                    scene.textures.len()
                ));
            }
            let next_sampler = samplers.len();
            let sampler = *sampler_of
                .entry((binding.wrap_u, binding.wrap_v))
                .or_insert(next_sampler);
            if sampler == next_sampler {
                samplers.push(json!({
                    "magFilter": LINEAR,
                    "minFilter": LINEAR_MIPMAP_LINEAR,
                    "wrapS": binding.wrap_u.gltf_code(),
                    "wrapT": binding.wrap_v.gltf_code(),
                }));
            }
            let next_texture = textures.len();
            let texture = *texture_of
                .entry((binding.texture, sampler))
                .or_insert(next_texture);
            if texture == next_texture {
                textures.push(json!({ "source": binding.texture, "sampler": sampler }));
            }
            let mut info = json!({ "index": texture, "texCoord": binding.tex_coord });
            if !binding.transform.is_identity() {
                info["extensions"] = json!({
                    "KHR_texture_transform": texture_transform(&what, &binding.transform)?,
                });
                if !extensions_used.contains(&"KHR_texture_transform") {
                    extensions_used.push("KHR_texture_transform");
                }
            }
            pbr["baseColorTexture"] = info;
        }
        let mut m = json!({
            "name": material.name,
            "pbrMetallicRoughness": pbr,
            "doubleSided": material.double_sided,
            "extensions": { "KHR_materials_unlit": {} },
        });
        match material.alpha_mode {
            AlphaMode::Opaque => m["alphaMode"] = json!("OPAQUE"),
            AlphaMode::Mask { cutoff } => {
                m["alphaMode"] = json!("MASK");
                m["alphaCutoff"] = finite(&what, cutoff)?;
            }
            AlphaMode::Blend => m["alphaMode"] = json!("BLEND"),
        }
        materials.push(m);
    }

    let mut meshes = Vec::new();
    let mut nodes = Vec::new();
    for mesh in &scene.meshes {
        if mesh.triangles.is_empty() {
            continue;
        }
        let attributes = bin.mesh_attributes(mesh)?;
        let indices = bin.indices(&mesh.triangles);
        nodes.push(json!({ "name": mesh.name, "mesh": meshes.len() }));
        meshes.push(json!({
            "name": mesh.name,
            "primitives": [{
                "attributes": attributes,
                "indices": indices,
                "material": gltf_material_of[mesh.material],
                "mode": 4,
            }],
        }));
    }

    let mut cameras = Vec::with_capacity(scene.cameras.len());
    for named in &scene.cameras {
        let what = format!("camera {:?}", named.name);
        let c = &named.camera;
        if !(c.vertical_fov_rad > 0.0 && c.vertical_fov_rad < std::f32::consts::PI) {
            return Err(format!(
                "{what}: vertical field of view {}",
                c.vertical_fov_rad
            ));
        }
        if !(c.aspect.is_finite() && c.aspect > 0.0) {
            return Err(format!("{what}: aspect {}", c.aspect));
        }
        // A matrix rather than translation + rotation: the loader reads the position and the
        // −Z axis straight from its columns, where a quaternion would round them.
        let matrix = c.world_from_camera().to_cols_array();
        if !matrix.iter().all(|x| x.is_finite()) {
            return Err(format!("{what}: non-finite position or direction"));
        }
        nodes.push(json!({
            "name": named.name,
            "camera": cameras.len(),
            "matrix": matrix,
        }));
        cameras.push(json!({
            "name": named.name,
            "type": "perspective",
            "perspective": {
                "yfov": c.vertical_fov_rad,
                "aspectRatio": c.aspect,
                "znear": CAMERA_ZNEAR,
            },
        }));
    }

    // The loader visits root nodes from the last to the first (a stack), so they are listed
    // in reverse to come back as meshes and cameras in the scene's order (camera 0 is the
    // default view). The `nodes`, `meshes` and `cameras` arrays themselves keep that order.
    let roots: Vec<usize> = (0..nodes.len()).rev().collect();
    let background = scene.background;

    let mut document = json!({
        "asset": {
            "version": "2.0",
            "generator": concat!("Footprint ", env!("CARGO_PKG_VERSION")),
        },
        "extensionsUsed": extensions_used,
        "scene": 0,
        "scenes": [{
            "name": scene.name,
            "nodes": roots,
            // Not glTF: the background, which Footprint's loader reads back.
            "extras": {
                super::gltf_load::BACKGROUND_EXTRA:
                    [background.x, background.y, background.z, background.w],
            },
        }],
        "nodes": nodes,
    });
    // Empty arrays are not allowed in glTF: a key is written only when it has entries.
    for (key, values) in [
        ("meshes", meshes),
        ("materials", materials),
        ("cameras", cameras),
        ("samplers", samplers),
        ("textures", textures),
        ("images", images),
        ("accessors", std::mem::take(&mut bin.accessors)),
        ("bufferViews", std::mem::take(&mut bin.views)),
    ] {
        if !values.is_empty() {
            document[key] = Value::Array(values);
        }
    }
    if !bin.data.is_empty() {
        document["buffers"] = json!([{
            "byteLength": bin.data.len(),
            "uri": format!(
                "data:application/octet-stream;base64,{}",
                base64::engine::general_purpose::STANDARD.encode(&bin.data)
            ),
        }]);
    }
    Ok(document)
}

/// The `KHR_texture_transform` object of a non-identity transform.
fn texture_transform(what: &str, t: &UvTransform) -> Result<Value, String> {
    Ok(json!({
        "offset": [finite(what, t.offset.x)?, finite(what, t.offset.y)?],
        "rotation": finite(what, t.rotation_rad)?,
        "scale": [finite(what, t.scale.x)?, finite(what, t.scale.y)?],
    }))
}

/// `x` as a JSON number, or an error naming `what`: serde_json would write NaN as `null`.
///
/// The number holds the f32 widened to f64, so it is printed with enough digits that
/// parsing it back (as f64, then narrowed) gives the same f32 exactly.
fn finite(what: &str, x: f32) -> Result<Value, String> {
    if x.is_finite() {
        Ok(json!(x))
    } else {
        Err(format!("{what}: non-finite value {x}"))
    }
}

fn finite_vec4(what: &str, v: Vec4) -> Result<Value, String> {
    Ok(json!([
        finite(what, v.x)?,
        finite(what, v.y)?,
        finite(what, v.z)?,
        finite(what, v.w)?,
    ]))
}

/// The one binary buffer with its buffer views and accessors, built mesh by mesh.
#[derive(Default)]
struct BinaryBuffer {
    data: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

impl BinaryBuffer {
    /// Appends `bytes` as a new buffer view and returns its index. Every view starts on a
    /// 4-byte boundary, as glTF requires for 4-byte components.
    fn view(&mut self, bytes: impl IntoIterator<Item = u8>, target: u32) -> usize {
        while !self.data.len().is_multiple_of(4) {
            self.data.push(0);
        }
        let offset = self.data.len();
        self.data.extend(bytes);
        self.views.push(json!({
            "buffer": 0,
            "byteOffset": offset,
            "byteLength": self.data.len() - offset,
            "target": target,
        }));
        self.views.len() - 1
    }

    fn accessor(&mut self, view: usize, count: usize, component: u32, kind: &str) -> usize {
        self.accessors.push(json!({
            "bufferView": view,
            "componentType": component,
            "count": count,
            "type": kind,
        }));
        self.accessors.len() - 1
    }

    fn floats(&mut self, values: impl IntoIterator<Item = f32>) -> usize {
        self.view(values.into_iter().flat_map(f32::to_le_bytes), ARRAY_BUFFER)
    }

    /// The attributes object of `mesh`'s primitive, its accessors appended.
    fn mesh_attributes(&mut self, mesh: &Mesh) -> Result<Value, String> {
        let n = mesh.positions.len();
        let bad = |reason: String| format!("mesh {:?}: {reason}", mesh.name);
        if let Some(t) = mesh
            .triangles
            .iter()
            .find(|t| t.iter().any(|&i| i as usize >= n))
        {
            return Err(bad(format!("triangle {t:?} out of range ({n} vertices)")));
        }
        // glTF requires POSITION's bounds, so they are also where non-finite positions are
        // caught (the loader's BVH would choke on them too).
        let (lo, hi) = mesh.positions.iter().fold(
            (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
            |(lo, hi), &p| (lo.min(p), hi.max(p)),
        );
        if !(lo.is_finite() && hi.is_finite()) {
            return Err(bad("non-finite vertex position".to_owned()));
        }
        let view = self.floats(mesh.positions.iter().flat_map(|p| p.to_array()));
        let position = self.accessor(view, n, FLOAT, "VEC3");
        self.accessors[position]["min"] = json!(lo.to_array());
        self.accessors[position]["max"] = json!(hi.to_array());
        let mut attributes = json!({ "POSITION": position });
        if !mesh.normals.is_empty() {
            if mesh.normals.len() != n {
                return Err(bad(format!(
                    "{} normals for {n} vertices",
                    mesh.normals.len()
                )));
            }
            let view = self.floats(mesh.normals.iter().flat_map(|v| v.to_array()));
            attributes["NORMAL"] = json!(self.accessor(view, n, FLOAT, "VEC3"));
        }
        for (set, uvs) in mesh.tex_coords.iter().enumerate() {
            if uvs.is_empty() {
                continue;
            }
            if uvs.len() != n {
                return Err(bad(format!(
                    "TEXCOORD_{set} has {} entries for {n} vertices",
                    uvs.len()
                )));
            }
            let view = self.floats(uvs.iter().flat_map(|uv: &Vec2| uv.to_array()));
            attributes[format!("TEXCOORD_{set}")] = json!(self.accessor(view, n, FLOAT, "VEC2"));
        }
        Ok(attributes)
    }

    /// The index accessor of `triangles`.
    fn indices(&mut self, triangles: &[[u32; 3]]) -> usize {
        let view = self.view(
            triangles.iter().flatten().flat_map(|i| i.to_le_bytes()),
            ELEMENT_ARRAY_BUFFER,
        );
        let accessor = self.accessor(view, triangles.len() * 3, UNSIGNED_INT, "SCALAR");
        // Loaders that allocate from the bounds need them; they cost one pass.
        let max = triangles.iter().flatten().max().copied().unwrap_or(0);
        self.accessors[accessor]["min"] = json!([0]);
        self.accessors[accessor]["max"] = json!([max]);
        accessor
    }
}

/// The PNG bytes of `texture`: 8-bit sRGB when that reloads bit for bit, else 16-bit (see
/// [`write_gltf`]).
fn encode_png(texture: &Texture) -> Result<Vec<u8>, image::ImageError> {
    let (w, h) = (texture.width_px(), texture.height_px());
    let texels = texture.texels();

    // Try 8 bits and keep them only if the loader's own decode gives every texel back.
    let rgba8: Vec<u8> = texels.iter().flat_map(encode_srgb8).collect();
    let img8 = image::RgbaImage::from_raw(w, h, rgba8).expect("w × h × 4 bytes");
    let png8 = png_bytes(&image::DynamicImage::ImageRgba8(img8))?;
    let exact = Texture::decode("8-bit candidate", &png8, ColorSpace::Srgb)
        .is_ok_and(|back| back.texels() == texels);
    if exact {
        return Ok(png8);
    }

    let rgba16: Vec<u16> = texels
        .iter()
        .flat_map(|t| {
            let a = t.w.clamp(0.0, 1.0);
            // Straight alpha from premultiplied; a transparent texel's colour is lost, and its
            // premultiplied colour is zero whatever is written.
            let straight = if a > 0.0 {
                t.truncate() / a
            } else {
                Vec3::ZERO
            };
            [
                nearest_srgb16(straight.x),
                nearest_srgb16(straight.y),
                nearest_srgb16(straight.z),
                // Alpha is linear: the code nearest to it.
                (a * 65535.0).round() as u16,
            ]
        })
        .collect();
    let img16: image::ImageBuffer<image::Rgba<u16>, Vec<u16>> =
        image::ImageBuffer::from_raw(w, h, rgba16).expect("w × h × 4 values");
    png_bytes(&image::DynamicImage::ImageRgba16(img16))
}

/// The 16-bit sRGB code whose decode by the loader (code / 65535, then
/// [`srgb_to_linear_fast`]) is nearest to `linear`.
///
/// Rounding the encoded value alone can miss by one code, because the loader's curve is a
/// table, not the exact inverse of [`linear_to_srgb`]; the neighbours are checked so that the
/// error is the least 16 bits allow and a second export writes the same codes.
fn nearest_srgb16(linear: f32) -> u16 {
    let linear = linear.clamp(0.0, 1.0);
    let guess = (linear_to_srgb(linear) * 65535.0).round() as i32;
    let decode = |q: i32| srgb_to_linear_fast(q as f32 / 65535.0);
    (guess - 1..=guess + 1)
        .filter(|q| (0..=65535).contains(q))
        .min_by(|&a, &b| {
            let (ea, eb) = ((decode(a) - linear).abs(), (decode(b) - linear).abs());
            ea.total_cmp(&eb)
        })
        .unwrap_or(guess.clamp(0, 65535)) as u16
}

fn png_bytes(img: &image::DynamicImage) -> Result<Vec<u8>, image::ImageError> {
    let mut bytes = Vec::new();
    img.write_to(
        &mut std::io::Cursor::new(&mut bytes),
        image::ImageFormat::Png,
    )?;
    Ok(bytes)
}

/// A file name as a relative URI: everything but RFC 3986's unreserved characters is
/// percent-encoded (the loader decodes it again).
fn percent_encode(name: &str) -> String {
    let mut out = String::with_capacity(name.len());
    for b in name.bytes() {
        if b.is_ascii_alphanumeric() || b"-._~".contains(&b) {
            out.push(b as char);
        } else {
            out.push_str(&format!("%{b:02X}"));
        }
    }
    out
}

/// The temporary name `final_path` is written under before the rename: hidden, in the same
/// folder (a rename across file systems would not be atomic), unique to this process.
fn temp_path(final_path: &Path) -> PathBuf {
    let name = final_path
        .file_name()
        .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
    final_path.with_file_name(format!(".{name}.tmp{}", std::process::id()))
}

/// Writes every `(path, bytes)` under a temporary name, then renames them into place in
/// order; on any error removes what this call wrote and returns the error naming the file.
fn write_all_or_nothing(files: &[(PathBuf, Vec<u8>)]) -> Result<(), SceneError> {
    let temps: Vec<PathBuf> = files.iter().map(|(p, _)| temp_path(p)).collect();
    let remove = |paths: &[PathBuf]| {
        for p in paths {
            // Best effort: the error being reported is the one that matters.
            let _ = std::fs::remove_file(p);
        }
    };
    for (i, ((path, bytes), temp)) in files.iter().zip(&temps).enumerate() {
        if let Err(cause) = write_file(temp, bytes) {
            remove(&temps[..=i]);
            return Err(SceneError::Write {
                path: path.clone(),
                cause,
            });
        }
    }
    for (i, ((path, _), temp)) in files.iter().zip(&temps).enumerate() {
        if let Err(cause) = std::fs::rename(temp, path) {
            remove(&temps[i..]);
            let placed: Vec<PathBuf> = files[..i].iter().map(|(p, _)| p.clone()).collect();
            remove(&placed);
            return Err(SceneError::Write {
                path: path.clone(),
                cause,
            });
        }
    }
    Ok(())
}

fn write_file(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    use std::io::Write as _;
    let mut file = std::fs::File::create(path)?;
    file.write_all(bytes)?;
    // On disk before the rename, so a crash cannot leave a renamed but empty file.
    file.sync_all()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_nearest_16_bit_code_decodes_within_half_a_step_times_the_slope() {
        let mut worst = 0.0f32;
        for i in 0..=20_000 {
            let linear = i as f32 / 20_000.0;
            let q = nearest_srgb16(linear);
            worst = worst.max((srgb_to_linear_fast(q as f32 / 65535.0) - linear).abs());
        }
        assert!(worst < 1.8e-5, "{worst}");
        assert_eq!(nearest_srgb16(0.0), 0);
        assert_eq!(nearest_srgb16(1.0), 65535);
    }

    #[test]
    fn uris_are_percent_encoded() {
        assert_eq!(percent_encode("a b%_c.png"), "a%20b%25_c.png");
        assert_eq!(percent_encode("ü.png"), "%C3%BC.png");
    }
}
