//! glTF 2.0 loading with our own URI resolution, treating every file as hostile.
//!
//! `gltf::import` would resolve URIs itself, including absolute paths and `..`, so the file is
//! parsed here and every buffer and image is resolved here: `data:` URIs are decoded from
//! base64, relative paths are percent-decoded and must stay inside the file's folder, and
//! anything else (absolute paths, other schemes) is refused with an error that names the URI.
//!
//! A file is checked before anything reads it ([`super::gltf_validate`]) and vertex data is
//! read with bounds-checked slices, so a malformed file gets an error naming the file and
//! the problem. As a second line, the whole load runs under `catch_unwind`: a panic that the
//! checks missed becomes [`SceneError::Panic`]. (This needs `panic = "unwind"`, which the
//! workspace's release profile keeps.) Triangles with non-finite or degenerate corners are
//! dropped and counted in [`Scene::warnings`], because a BVH over NaN or infinite bounds
//! misbehaves.

use std::collections::HashMap;
use std::path::{Component, Path, PathBuf};
use std::sync::Arc;

use base64::Engine as _;
use glam::{Mat4, Vec2, Vec3, Vec4};

use super::gltf_meshopt;
use super::gltf_validate::{self, MAX_SCENE_TRIANGLES, MAX_SCENE_VERTICES};
use super::{
    AlphaMode, Material, Mesh, NamedCamera, Scene, SceneError, TextureBinding, UvTransform,
};
use crate::camera::Camera;
use crate::texture::wrap::WrapMode;
use crate::texture::{
    ColorSpace, MAX_TEXTURE_MEMORY_BYTES, MAX_TEXTURE_SIDE_PX, Texture, TextureError, fitted_size,
    texture_memory_bytes,
};

/// Reads and loads a `.gltf` or `.glb` file.
pub(super) fn load_path(path: &Path) -> Result<Scene, SceneError> {
    let bytes = std::fs::read(path).map_err(|cause| SceneError::Io {
        path: path.to_owned(),
        cause,
    })?;
    load_bytes(path, &bytes)
}

/// The scene-extras key under which [`super::write_gltf`] stores the background colour
/// (linear premultiplied RGBA).
pub(super) const BACKGROUND_EXTRA: &str = "footprint_background_linear_premultiplied";

/// Loads a glTF document from memory; `path` is used for messages and to resolve URIs.
///
/// A panic inside (a crate's or ours) is caught and returned as [`SceneError::Panic`].
pub(super) fn load_bytes(path: &Path, bytes: &[u8]) -> Result<Scene, SceneError> {
    // Nothing the closure touches outlives a panic except `path` and `bytes`, which are
    // only read, so asserting unwind safety is sound.
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| load_checked(path, bytes)))
        .unwrap_or_else(|payload| {
            Err(SceneError::Panic {
                path: path.to_owned(),
                message: crate::texture::panic_message(payload.as_ref()),
            })
        })
}

/// [`load_bytes`] without the `catch_unwind`, so tests can show that the checks, not the
/// second line, stop a hostile file.
pub(super) fn load_checked(path: &Path, bytes: &[u8]) -> Result<Scene, SceneError> {
    let (gltf, warnings) = gltf_validate::parse(path, bytes)?;
    let folder = path.parent().unwrap_or(Path::new("")).to_owned();
    let ctx = Ctx { path, folder };
    let buffers = ctx.load_buffers(&gltf)?;
    let document = &gltf.document;
    let root = document.as_json();

    let mut scene = Scene {
        name: path.display().to_string(),
        background: Vec4::new(0.05, 0.05, 0.06, 1.0),
        warnings,
        ..Default::default()
    };
    // Only images used as base colour are decoded (as sRGB); normal and metallic-roughness
    // maps are never shown by an unlit tracer, and decoding them would double load time.
    let mut used_images: Vec<usize> = Vec::new();
    let mut seen_images = std::collections::HashSet::new();
    for mat in document.materials() {
        if let Some(info) = mat.pbr_metallic_roughness().base_color_texture() {
            let image = info.texture().source().index();
            if seen_images.insert(image) {
                used_images.push(image);
            }
        }
    }
    let mut encoded = ctx.read_images_within_budget(document, &buffers, &used_images)?;
    let mut texture_of_image: HashMap<usize, usize> = HashMap::new();
    for (i, mat) in document.materials().enumerate() {
        let pbr = mat.pbr_metallic_roughness();
        let binding = match pbr.base_color_texture() {
            Some(info) => {
                let image_index = info.texture().source().index();
                let texture = match texture_of_image.get(&image_index) {
                    Some(&t) => t,
                    None => {
                        let read = encoded.remove(&image_index).ok_or_else(|| {
                            ctx.invalid(format!("image {image_index} was not read"))
                        })?;
                        let decoded = match read {
                            ImageRead::Encoded { bytes, name } => {
                                ctx.decode_image(image_index, &bytes, &name, &mut scene.warnings)?
                            }
                            ImageRead::Unusable(unusable) => Err(unusable),
                        };
                        let tex = decoded.unwrap_or_else(|Unusable { name, reason }| {
                            scene.warnings.push(format!(
                                "{name}: image {image_index} cannot be used ({reason}); \
                                 its materials show a magenta and black placeholder"
                            ));
                            super::missing_texture_placeholder(format!(
                                "{name} (placeholder: {reason})"
                            ))
                        });
                        scene.textures.push(Arc::new(tex));
                        let t = scene.textures.len() - 1;
                        texture_of_image.insert(image_index, t);
                        t
                    }
                };
                let sampler = info.texture().sampler();
                let (transform, tex_coord) = match info.texture_transform() {
                    Some(tt) => (
                        UvTransform {
                            offset: Vec2::from(tt.offset()),
                            rotation_rad: tt.rotation(),
                            scale: Vec2::from(tt.scale()),
                        },
                        tt.tex_coord().unwrap_or(info.tex_coord()),
                    ),
                    None => (UvTransform::IDENTITY, info.tex_coord()),
                };
                Some(TextureBinding {
                    texture,
                    tex_coord,
                    wrap_u: wrap_mode(sampler.wrap_s()),
                    wrap_v: wrap_mode(sampler.wrap_t()),
                    transform,
                })
            }
            None => None,
        };
        let alpha_mode = match mat.alpha_mode() {
            gltf::material::AlphaMode::Opaque => AlphaMode::Opaque,
            gltf::material::AlphaMode::Mask => AlphaMode::Mask {
                cutoff: mat.alpha_cutoff().unwrap_or(0.5),
            },
            gltf::material::AlphaMode::Blend => AlphaMode::Blend,
        };
        scene.materials.push(Material {
            name: mat
                .name()
                .map_or_else(|| format!("material {i}"), str::to_owned),
            base_color_factor: Vec4::from(pbr.base_color_factor()),
            base_color_texture: binding,
            alpha_mode,
            double_sided: mat.double_sided(),
        });
    }
    // Primitives without a material use glTF's default material, stored last.
    let default_material = scene.materials.len();
    scene.materials.push(Material::default());

    let shown_scene = document
        .default_scene()
        .or_else(|| document.scenes().next());
    // Footprint's own exports (`write_gltf`) record the background in the scene's extras:
    // glTF has no field for it, and without it an exported built-in would not render as the
    // built-in. Anything else there is ignored.
    if let Some(bg) = shown_scene
        .as_ref()
        .and_then(|s| s.extras().as_ref())
        .and_then(|raw| serde_json::from_str::<serde_json::Value>(raw.get()).ok())
        .and_then(|v| v.get(BACKGROUND_EXTRA).cloned())
        .and_then(|v| serde_json::from_value::<[f32; 4]>(v).ok())
        .filter(|c| c.iter().all(|x| x.is_finite() && (0.0..=1.0).contains(x)))
    {
        scene.background = Vec4::from_array(bg);
    }
    let nodes: Vec<gltf::Node> = document.nodes().collect();
    let roots: Vec<usize> = match &shown_scene {
        Some(s) => s.nodes().map(|n| n.index()).collect(),
        // A file without scenes still has nodes; treat the parentless ones as roots.
        None => {
            let mut is_child = vec![false; nodes.len()];
            for n in &nodes {
                for c in n.children() {
                    if let Some(slot) = is_child.get_mut(c.index()) {
                        *slot = true;
                    }
                }
            }
            (0..nodes.len()).filter(|&i| !is_child[i]).collect()
        }
    };
    // The checks proved the nodes form trees, so a node reached twice can only be a scene
    // root listed twice or also reached through another root; either would duplicate
    // geometry. The walk keeps its own stack: a deep hierarchy cannot overflow the thread's.
    let mut reached = vec![false; nodes.len()];
    // Roots and children are pushed in order and popped last first: the order meshes have
    // always come out in, which exports rely on to round-trip.
    let mut stack: Vec<(usize, Mat4)> = roots.iter().map(|&n| (n, Mat4::IDENTITY)).collect();
    let mut totals = Totals::default();
    let mut skipped_cameras = 0usize;
    while let Some((index, parent)) = stack.pop() {
        let Some(node) = nodes.get(index) else {
            return Err(ctx.invalid(format!("node {index} does not exist")));
        };
        if std::mem::replace(&mut reached[index], true) {
            return Err(ctx.invalid(format!(
                "node {index}{} is reached twice from the scene's roots",
                node.name().map(|n| format!(" ('{n}')")).unwrap_or_default()
            )));
        }
        let world_from_node = parent * Mat4::from_cols_array_2d(&node.transform().matrix());
        if let Some(mesh) = node.mesh() {
            let instance = MeshInstance {
                mesh: &mesh,
                world_from_node,
            };
            ctx.add_mesh(
                &mut scene,
                root,
                &buffers,
                instance,
                default_material,
                &mut totals,
            )?;
        }
        if let Some(cam) = node.camera()
            && let gltf::camera::Projection::Perspective(p) = cam.projection()
        {
            let position = world_from_node.transform_point3(Vec3::ZERO);
            let forward = world_from_node
                .transform_vector3(Vec3::NEG_Z)
                .normalize_or(Vec3::NEG_Z);
            let up = world_from_node
                .transform_vector3(Vec3::Y)
                .normalize_or(Vec3::Y);
            let aspect = p.aspect_ratio().unwrap_or(16.0 / 9.0);
            let fov = p.yfov();
            // A camera at a non-finite place or with an impossible field of view would
            // make every ray NaN; it is left out rather than refusing the scene.
            let usable = position.is_finite()
                && fov.is_finite()
                && fov > 0.0
                && fov < std::f32::consts::PI
                && aspect.is_finite()
                && aspect > 0.0;
            if usable {
                scene.cameras.push(NamedCamera {
                    name: cam
                        .name()
                        .or(node.name())
                        .map_or_else(|| format!("camera {}", cam.index()), str::to_owned),
                    camera: Camera {
                        position,
                        target: position + forward,
                        up,
                        vertical_fov_rad: fov,
                        aspect,
                    },
                });
            } else {
                skipped_cameras += 1;
            }
        }
        for child in node.children() {
            stack.push((child.index(), world_from_node));
        }
    }
    if totals.non_finite > 0 {
        scene.warnings.push(format!(
            "{}: dropped {} triangles with non-finite (NaN or infinite) texture coordinates or \
             positions, or positions beyond ±{:e} (the BVH's range)",
            path.display(),
            totals.non_finite,
            super::MAX_WORLD_COORDINATE
        ));
    }
    if totals.degenerate > 0 {
        scene.warnings.push(format!(
            "{}: dropped {} degenerate triangles (a repeated corner, or an area of zero or too large for f32)",
            path.display(),
            totals.degenerate
        ));
    }
    if skipped_cameras > 0 {
        scene.warnings.push(format!(
            "{}: skipped {skipped_cameras} cameras with a non-finite position or an \
             impossible field of view or aspect ratio",
            path.display()
        ));
    }
    // A file with nothing to draw loads (it is valid glTF), but an empty picture must say why.
    if scene.triangle_count() == 0 {
        scene.warnings.push(format!(
            "{}: the scene has no triangles to show",
            path.display()
        ));
    }
    // Cameras from a file look one unit ahead; move their targets to the scene's centre depth
    // so orbiting turns around something visible.
    if let Some((lo, hi)) = scene.bounds() {
        let centre = (lo + hi) * 0.5;
        for c in &mut scene.cameras {
            let forward = c.camera.forward();
            let distance = (centre - c.camera.position).dot(forward).max(1e-3);
            c.camera.target = c.camera.position + forward * distance;
        }
    }
    Ok(scene)
}

/// An image as read before decoding: its bytes, or why it cannot be used.
enum ImageRead {
    Encoded { bytes: Vec<u8>, name: String },
    Unusable(Unusable),
}

/// An image that is missing or does not decode: the name its texture would have had and
/// the reason, for the placeholder's warning.
struct Unusable {
    name: String,
    reason: String,
}

/// The reason an image does not decode, without the image's name (the warning names it).
fn undecodable_reason(cause: &TextureError) -> String {
    match cause {
        TextureError::Decode { cause, .. } => format!("cannot decode it: {cause}"),
        TextureError::Panic { message, .. } => format!("its decoder panicked: {message}"),
        TextureError::Empty {
            width_px,
            height_px,
            ..
        } => format!("it is empty ({width_px}x{height_px})"),
        other => other.to_string(),
    }
}

fn wrap_mode(mode: gltf::texture::WrappingMode) -> WrapMode {
    match mode {
        gltf::texture::WrappingMode::ClampToEdge => WrapMode::ClampToEdge,
        gltf::texture::WrappingMode::MirroredRepeat => WrapMode::MirroredRepeat,
        gltf::texture::WrappingMode::Repeat => WrapMode::Repeat,
    }
}

/// One mesh as a node places it: the mesh and the node's world transform.
struct MeshInstance<'m, 'a> {
    mesh: &'m gltf::Mesh<'a>,
    world_from_node: Mat4,
}

/// Running totals over every mesh instance of a load.
#[derive(Default)]
struct Totals {
    vertices: u64,
    triangles: u64,
    non_finite: u64,
    degenerate: u64,
}

struct Ctx<'a> {
    path: &'a Path,
    folder: PathBuf,
}

impl Ctx<'_> {
    fn invalid(&self, what: String) -> SceneError {
        SceneError::Invalid {
            path: self.path.to_owned(),
            what,
        }
    }

    fn load_buffers(&self, gltf: &gltf::Gltf) -> Result<Vec<Vec<u8>>, SceneError> {
        let root = gltf.document.as_json();
        let mut out = Vec::new();
        let mut empty_fallbacks = Vec::new();
        for buffer in gltf.document.buffers() {
            // An EXT_meshopt_compression fallback buffer without data is filled by decoding
            // the views into it, below.
            let empty_fallback = gltf_meshopt::is_empty_fallback(root, buffer.index());
            empty_fallbacks.push(empty_fallback);
            if empty_fallback {
                out.push(Vec::new());
                continue;
            }
            let data = match buffer.source() {
                gltf::buffer::Source::Bin => {
                    gltf.blob.clone().ok_or_else(|| SceneError::BadBuffer {
                        path: self.path.to_owned(),
                        index: buffer.index(),
                        reason: "refers to the GLB binary chunk, but the file has none".to_owned(),
                    })?
                }
                gltf::buffer::Source::Uri(uri) => self.read_uri(uri)?,
            };
            if data.len() < buffer.length() {
                return Err(SceneError::BadBuffer {
                    path: self.path.to_owned(),
                    index: buffer.index(),
                    reason: format!(
                        "declares {} bytes but holds {}",
                        buffer.length(),
                        data.len()
                    ),
                });
            }
            out.push(data);
        }
        gltf_meshopt::decode_into_fallbacks(self.path, root, &mut out, &empty_fallbacks)?;
        Ok(out)
    }

    /// The encoded bytes of an image and the name its texture gets (the file and the URI,
    /// or the file and the image's index).
    fn image_bytes(
        &self,
        buffers: &[Vec<u8>],
        image: gltf::Image,
    ) -> Result<(Vec<u8>, String), SceneError> {
        let index = image.index();
        match image.source() {
            gltf::image::Source::View { view, .. } => {
                let end = view.offset().checked_add(view.length());
                let bytes = buffers
                    .get(view.buffer().index())
                    .zip(end)
                    .and_then(|(buf, end)| buf.get(view.offset()..end))
                    .ok_or_else(|| SceneError::BadBuffer {
                        path: self.path.to_owned(),
                        index: view.buffer().index(),
                        reason: format!("image {index}'s view runs past the buffer"),
                    })?;
                Ok((
                    bytes.to_vec(),
                    format!("{} image {index}", self.path.display()),
                ))
            }
            gltf::image::Source::Uri { uri, .. } => {
                let name = if uri.starts_with("data:") {
                    format!("{} image {index}", self.path.display())
                } else {
                    format!("{} ({uri})", self.path.display())
                };
                Ok((self.read_uri(uri)?, name))
            }
        }
    }

    /// Reads every image in `used` and checks from their headers alone that their
    /// textures, at the size they will have after fitting, stay within
    /// [`MAX_TEXTURE_MEMORY_BYTES`] together: a scene over the budget is refused before any
    /// pixel is decoded.
    ///
    /// An image whose file is missing or unreadable, or whose header does not decode, is
    /// [`ImageRead::Unusable`]: its materials get the placeholder texture, not a refusal.
    /// A URI that is refused (outside the folder, remote, bad base64) still refuses the
    /// file: that is a malformed or hostile file, not a missing texture.
    fn read_images_within_budget(
        &self,
        document: &gltf::Document,
        buffers: &[Vec<u8>],
        used: &[usize],
    ) -> Result<HashMap<usize, ImageRead>, SceneError> {
        let images: Vec<gltf::Image> = document.images().collect();
        let mut out = HashMap::new();
        let mut total_bytes = 0u64;
        for &index in used {
            let Some(image) = images.get(index) else {
                return Err(self.invalid(format!("image {index} does not exist")));
            };
            let (bytes, name) = match self.image_bytes(buffers, image.clone()) {
                Ok(read) => read,
                Err(SceneError::UriIo {
                    uri,
                    resolved,
                    cause,
                    ..
                }) => {
                    let reason = format!("cannot read {}: {cause}", resolved.display());
                    let name = format!("{} ({uri})", self.path.display());
                    out.insert(index, ImageRead::Unusable(Unusable { name, reason }));
                    continue;
                }
                Err(other) => return Err(other),
            };
            let (w, h, storage) = match Texture::peek_header(&name, &bytes) {
                Ok(header) => header,
                Err(cause) => {
                    let reason = undecodable_reason(&cause);
                    out.insert(index, ImageRead::Unusable(Unusable { name, reason }));
                    continue;
                }
            };
            // A header beyond the decoder's side limit is refused before any decoding, as
            // the texture budget is: such a file is hostile, not a missing texture, and the
            // decoder may only notice the limit after reading far into the data.
            if w > crate::texture::MAX_DECODE_SIDE_PX || h > crate::texture::MAX_DECODE_SIDE_PX {
                return Err(SceneError::Texture {
                    path: self.path.to_owned(),
                    image: index,
                    cause: crate::texture::TextureError::TooLarge {
                        name,
                        width_px: w,
                        height_px: h,
                        limit_px: crate::texture::MAX_DECODE_SIDE_PX,
                    },
                });
            }
            let (fw, fh) = fitted_size(w, h);
            total_bytes = total_bytes.saturating_add(texture_memory_bytes(fw, fh, storage));
            if total_bytes > MAX_TEXTURE_MEMORY_BYTES {
                return Err(SceneError::TextureBudget {
                    path: self.path.to_owned(),
                    image: index,
                    total_bytes,
                    budget_bytes: MAX_TEXTURE_MEMORY_BYTES,
                });
            }
            out.insert(index, ImageRead::Encoded { bytes, name });
        }
        Ok(out)
    }

    /// Decodes an image read by [`Ctx::read_images_within_budget`], reduced to fit
    /// [`MAX_TEXTURE_SIDE_PX`] if larger, with a warning. An image above the decoder's side
    /// limit is refused (the limit protects the loader); one whose pixels do not decode is
    /// the inner `Err`, for the placeholder.
    fn decode_image(
        &self,
        index: usize,
        bytes: &[u8],
        name: &str,
        warnings: &mut Vec<String>,
    ) -> Result<Result<Texture, Unusable>, SceneError> {
        let fitted = match Texture::decode_fitted(name, bytes, ColorSpace::Srgb) {
            Ok(fitted) => fitted,
            Err(cause @ TextureError::TooLarge { .. }) => {
                return Err(SceneError::Texture {
                    path: self.path.to_owned(),
                    image: index,
                    cause,
                });
            }
            Err(cause) => {
                return Ok(Err(Unusable {
                    name: name.to_owned(),
                    reason: undecodable_reason(&cause),
                }));
            }
        };
        if fitted.was_reduced() {
            warnings.push(format!(
                "{name}: image {index} is {}x{}, above the {MAX_TEXTURE_SIDE_PX}-per-side cap; \
                 reduced area-exactly to {}x{}",
                fitted.source_width_px,
                fitted.source_height_px,
                fitted.texture.width_px(),
                fitted.texture.height_px()
            ));
        }
        Ok(Ok(fitted.texture))
    }

    fn refuse(&self, uri: &str, reason: &'static str) -> SceneError {
        SceneError::RefusedUri {
            path: self.path.to_owned(),
            uri: uri.to_owned(),
            reason,
        }
    }

    /// Reads the bytes behind a URI: a base64 `data:` URI or a relative path inside the file's
    /// folder.
    fn read_uri(&self, uri: &str) -> Result<Vec<u8>, SceneError> {
        if let Some(rest) = uri.strip_prefix("data:") {
            let bad = |reason: String| SceneError::BadDataUri {
                path: self.path.to_owned(),
                uri_start: uri.chars().take(40).collect(),
                reason,
            };
            let (header, payload) = rest
                .split_once(',')
                .ok_or_else(|| bad("no ',' before the payload".to_owned()))?;
            if !header.ends_with(";base64") {
                return Err(bad("only base64 data URIs are supported".to_owned()));
            }
            return base64::engine::general_purpose::STANDARD
                .decode(payload.trim())
                .map_err(|e| bad(e.to_string()));
        }
        let relative = resolve_relative_uri(uri).map_err(|reason| self.refuse(uri, reason))?;
        let resolved = self.folder.join(&relative);
        std::fs::read(&resolved).map_err(|cause| SceneError::UriIo {
            path: self.path.to_owned(),
            uri: uri.to_owned(),
            resolved,
            cause,
        })
    }

    fn add_mesh(
        &self,
        scene: &mut Scene,
        root: &gltf::json::Root,
        buffers: &[Vec<u8>],
        instance: MeshInstance<'_, '_>,
        default_material: usize,
        totals: &mut Totals,
    ) -> Result<(), SceneError> {
        let MeshInstance {
            mesh,
            world_from_node,
        } = instance;
        let mesh_name = mesh
            .name()
            .map_or_else(|| format!("mesh {}", mesh.index()), str::to_owned);
        let bad = |reason: String| SceneError::BadMesh {
            path: self.path.to_owned(),
            mesh: mesh_name.clone(),
            reason,
        };
        // Normals transform with the inverse transpose so non-uniform scales keep them
        // perpendicular; a mirrored node (negative determinant) also flips winding, which
        // only matters for the geometric normal and is handled there.
        let normal_from_node = world_from_node.inverse().transpose();
        let mirrored = world_from_node.determinant() < 0.0;
        for (p, prim) in mesh.primitives().enumerate() {
            let mode = prim.mode();
            if !matches!(
                mode,
                gltf::mesh::Mode::Triangles
                    | gltf::mesh::Mode::TriangleStrip
                    | gltf::mesh::Mode::TriangleFan
            ) {
                // Points and lines have no area to texture.
                continue;
            }
            let label = |what: &str| format!("{what} of mesh '{mesh_name}' primitive {p}");
            let accessor_of = |semantic: gltf::Semantic| {
                prim.attributes()
                    .find(|(s, _)| *s == semantic)
                    .map(|(_, a)| a.index())
            };
            let position_accessor = accessor_of(gltf::Semantic::Positions)
                .ok_or_else(|| bad(format!("primitive {p} has no POSITION")))?;
            // The totals are checked from the declared counts before anything is read, so
            // a small file instancing a large mesh many times is refused without the memory.
            let n_declared = gltf_validate::accessor_count(root, position_accessor);
            let index_declared = match prim.indices() {
                Some(a) => gltf_validate::accessor_count(root, a.index()),
                None => n_declared,
            };
            let triangles_declared = match mode {
                gltf::mesh::Mode::Triangles => index_declared / 3,
                _ => index_declared.saturating_sub(2),
            };
            totals.vertices = totals.vertices.saturating_add(n_declared);
            totals.triangles = totals.triangles.saturating_add(triangles_declared);
            if totals.vertices > MAX_SCENE_VERTICES || totals.triangles > MAX_SCENE_TRIANGLES {
                return Err(self.invalid(format!(
                    "the scene would hold {} vertices and {} triangles at mesh '{mesh_name}' \
                     primitive {p}, over the limits of {MAX_SCENE_VERTICES} and \
                     {MAX_SCENE_TRIANGLES}",
                    totals.vertices, totals.triangles
                )));
            }
            let positions: Vec<Vec3> = gltf_validate::read_floats::<3>(
                self.path,
                root,
                buffers,
                position_accessor,
                &label("POSITION"),
            )?
            .into_iter()
            .map(|q| world_from_node.transform_point3(Vec3::from(q)))
            .collect();
            let n = positions.len();
            let normals: Vec<Vec3> = match accessor_of(gltf::Semantic::Normals) {
                Some(a) => {
                    gltf_validate::read_floats::<3>(self.path, root, buffers, a, &label("NORMAL"))?
                        .into_iter()
                        .map(|q| {
                            normal_from_node
                                .transform_vector3(Vec3::from(q))
                                .normalize_or_zero()
                        })
                        .collect()
                }
                None => Vec::new(),
            };
            let read_uv = |set: u32| -> Result<Vec<Vec2>, SceneError> {
                match accessor_of(gltf::Semantic::TexCoords(set)) {
                    Some(a) => Ok(gltf_validate::read_floats::<2>(
                        self.path,
                        root,
                        buffers,
                        a,
                        &label(&format!("TEXCOORD_{set}")),
                    )?
                    .into_iter()
                    .map(Vec2::from)
                    .collect()),
                    None => Ok(Vec::new()),
                }
            };
            let tex_coords = [read_uv(0)?, read_uv(1)?];
            for (what, len) in [
                ("NORMAL", normals.len()),
                ("TEXCOORD_0", tex_coords[0].len()),
                ("TEXCOORD_1", tex_coords[1].len()),
            ] {
                if len != 0 && len != n {
                    return Err(bad(format!(
                        "primitive {p}: {what} has {len} entries but POSITION has {n}"
                    )));
                }
            }
            let indices: Vec<u32> = match prim.indices() {
                Some(a) => gltf_validate::read_indices(
                    self.path,
                    root,
                    buffers,
                    a.index(),
                    &label("indices"),
                )?,
                None => (0..n as u32).collect(),
            };
            if let Some(&i) = indices.iter().find(|&&i| i as usize >= n) {
                return Err(bad(format!(
                    "primitive {p}: index {i} out of range ({n} vertices)"
                )));
            }
            let mut triangles: Vec<[u32; 3]> = match mode {
                gltf::mesh::Mode::Triangles => indices
                    .chunks_exact(3)
                    .map(|c| [c[0], c[1], c[2]])
                    .collect(),
                gltf::mesh::Mode::TriangleStrip => (2..indices.len())
                    .map(|i| {
                        // Odd triangles of a strip swap two corners to keep the winding.
                        if i % 2 == 0 {
                            [indices[i - 2], indices[i - 1], indices[i]]
                        } else {
                            [indices[i - 1], indices[i - 2], indices[i]]
                        }
                    })
                    .collect(),
                _ => (2..indices.len())
                    .map(|i| [indices[0], indices[i - 1], indices[i]])
                    .collect(),
            };
            // Non-finite corners (in the file, or from a transform that overflows) would
            // give the BVH NaN or infinite bounds; degenerate triangles have no surface to
            // hit. Both are dropped and counted for the scene's warnings.
            let finite_vertex: Vec<bool> = (0..n)
                .map(|v| {
                    super::is_within_range(positions[v])
                        && tex_coords
                            .iter()
                            .all(|uvs| uvs.get(v).is_none_or(|uv| uv.is_finite()))
                })
                .collect();
            triangles.retain(|&[a, b, c]| {
                let (a, b, c) = (a as usize, b as usize, c as usize);
                if !(finite_vertex[a] && finite_vertex[b] && finite_vertex[c]) {
                    totals.non_finite += 1;
                    return false;
                }
                let area = (positions[b] - positions[a]).cross(positions[c] - positions[a]);
                if a == b || b == c || a == c || area == Vec3::ZERO || !area.is_finite() {
                    totals.degenerate += 1;
                    return false;
                }
                true
            });
            if mirrored {
                for t in &mut triangles {
                    t.swap(1, 2);
                }
            }
            let material = prim.material().index().unwrap_or(default_material);
            scene.meshes.push(Mesh {
                name: if mesh.primitives().len() > 1 {
                    format!("{mesh_name} #{p}")
                } else {
                    mesh_name.clone()
                },
                material,
                positions,
                normals,
                tex_coords,
                triangles,
            });
        }
        Ok(())
    }
}

/// Checks a non-`data:` URI and turns it into a relative path inside the glTF's folder.
///
/// Returns the reason for refusal otherwise. The URI is percent-decoded first, because a
/// `%2e%2e` is the same escape as `..`.
pub(crate) fn resolve_relative_uri(uri: &str) -> Result<PathBuf, &'static str> {
    // A scheme is letters, digits, '+', '-' or '.' before a ':' (RFC 3986); one letter
    // followed by ':' is a Windows drive letter, which is just as absolute.
    if let Some((scheme, _)) = uri.split_once(':')
        && !scheme.is_empty()
        && scheme
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "+-.".contains(c))
    {
        return Err(if scheme.len() == 1 {
            "absolute paths are not allowed"
        } else {
            "remote and non-file URLs are not allowed; only relative paths and data: URIs"
        });
    }
    let decoded = percent_decode(uri).ok_or("malformed percent-encoding")?;
    if decoded.starts_with('/') || decoded.starts_with('\\') || Path::new(&decoded).has_root() {
        return Err("absolute paths are not allowed");
    }
    if decoded.is_empty() {
        return Err("empty URI");
    }
    // Walk the components so that "a/../b" is accepted but "a/../../b" is not.
    let mut out = PathBuf::new();
    let mut depth = 0usize;
    for part in decoded.split(['/', '\\']) {
        match part {
            "" | "." => {}
            ".." => {
                if depth == 0 {
                    return Err("the path leaves the glTF file's folder");
                }
                depth -= 1;
                out.pop();
            }
            p => {
                if Path::new(p)
                    .components()
                    .any(|c| !matches!(c, Component::Normal(_)))
                {
                    return Err("absolute paths are not allowed");
                }
                depth += 1;
                out.push(p);
            }
        }
    }
    if depth == 0 {
        return Err("the path names the glTF file's folder, not a file");
    }
    Ok(out)
}

fn percent_decode(s: &str) -> Option<String> {
    let bytes = s.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' {
            let hex = s.get(i + 1..i + 3)?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    String::from_utf8(out).ok()
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use serde_json::{Value, json};

    /// A small valid GLB that exercises every part of the loader: an indexed triangle with
    /// normals and uvs, a base-colour texture in a buffer view, a camera, a parent node
    /// with a child, and a sparse accessor.
    fn small_glb_json() -> (Value, Vec<u8>) {
        let f = |v: &[f32]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
        let mut bin = f(&[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0]); // 0..36
        bin.extend(f(&[0.0, 0.0, 1.0, 0.0, 0.0, 1.0])); // 36..60
        bin.extend(f(&[0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0])); // 60..96
        bin.extend([0u8, 0, 1, 0, 2, 0, 0, 0]); // 96..104
        let mut png = Vec::new();
        image::DynamicImage::ImageRgba8(image::RgbaImage::from_fn(2, 2, |x, y| {
            image::Rgba([x as u8 * 255, y as u8 * 255, 128, 255])
        }))
        .write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .unwrap();
        let png_offset = bin.len();
        bin.extend(&png);
        while !bin.len().is_multiple_of(4) {
            bin.push(0);
        }
        let json = json!({
            "asset": {"version": "2.0"},
            "scene": 0,
            "scenes": [{"nodes": [0]}],
            "nodes": [
                {"children": [1], "translation": [0.0, 0.0, -1.0]},
                {"mesh": 0, "scale": [2.0, 2.0, 2.0]},
                {"camera": 0}
            ],
            "cameras": [{"type": "perspective", "perspective": {"yfov": 0.8, "znear": 0.1}}],
            "meshes": [{"primitives": [{
                "attributes": {"POSITION": 0, "TEXCOORD_0": 1, "NORMAL": 2},
                "indices": 3, "material": 0
            }]}],
            "materials": [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}],
            "textures": [{"source": 0, "sampler": 0}],
            "samplers": [{"wrapS": 33071}],
            "images": [{"bufferView": 4, "mimeType": "image/png"}],
            "buffers": [{"byteLength": bin.len()}],
            "bufferViews": [
                {"buffer": 0, "byteOffset": 0, "byteLength": 36, "byteStride": 12},
                {"buffer": 0, "byteOffset": 36, "byteLength": 24},
                {"buffer": 0, "byteOffset": 60, "byteLength": 36},
                {"buffer": 0, "byteOffset": 96, "byteLength": 6},
                {"buffer": 0, "byteOffset": png_offset, "byteLength": png.len()}
            ],
            "accessors": [
                {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
                 "min": [0, 0, 0], "max": [1, 1, 0]},
                {"componentType": 5126, "count": 3, "type": "VEC2",
                 "sparse": {"count": 3, "indices": {"bufferView": 3, "componentType": 5123},
                            "values": {"bufferView": 1}}},
                {"bufferView": 2, "componentType": 5126, "count": 3, "type": "VEC3"},
                {"bufferView": 3, "componentType": 5123, "count": 3, "type": "SCALAR"}
            ]
        });
        (json, bin)
    }

    use crate::testing::glb;

    /// Loads without the `catch_unwind`: a panic fails the test, so it is the checks that
    /// must stop every mutation. An error must name the file.
    fn load_must_not_panic(bytes: &[u8]) {
        let path = Path::new("mutated.glb");
        if let Err(e) = load_checked(path, bytes) {
            assert!(e.to_string().contains("mutated.glb"), "{e}");
        }
    }

    /// Pointers to every number in a JSON value, for the structured mutations.
    fn number_pointers(v: &Value, at: String, out: &mut Vec<String>) {
        match v {
            Value::Number(_) => out.push(at),
            Value::Array(items) => {
                for (i, x) in items.iter().enumerate() {
                    number_pointers(x, format!("{at}/{i}"), out);
                }
            }
            Value::Object(map) => {
                for (k, x) in map {
                    number_pointers(x, format!("{at}/{k}"), out);
                }
            }
            _ => {}
        }
    }

    #[test]
    fn the_small_glb_loads() {
        let (json, bin) = small_glb_json();
        let scene = load_checked(Path::new("small.glb"), &glb(&json, &bin)).unwrap();
        assert_eq!(scene.triangle_count(), 1);
        assert_eq!(scene.textures.len(), 1);
        assert_eq!(
            scene.cameras.len(),
            0,
            "the camera node is not in the scene"
        );
        assert_eq!(scene.meshes[0].tex_coords[0][1], Vec2::X);
        assert_eq!(scene.meshes[0].positions[1], Vec3::new(2.0, 0.0, -1.0));
    }

    proptest! {
        // 3000 cases each by default (under a second); FOOTPRINT_MUTATION_CASES asks for more.
        #![proptest_config(ProptestConfig {
            cases: std::env::var("FOOTPRINT_MUTATION_CASES")
                .ok()
                .and_then(|s| s.parse().ok())
                .unwrap_or(3000),
            ..ProptestConfig::default()
        })]

        #[test]
        fn random_byte_mutations_of_a_small_glb_never_panic(
            edits in proptest::collection::vec((any::<proptest::sample::Index>(), any::<u8>()), 1..8),
            cut in proptest::option::of(any::<proptest::sample::Index>()),
        ) {
            let (json, bin) = small_glb_json();
            let mut bytes = glb(&json, &bin);
            for (at, value) in edits {
                let i = at.index(bytes.len());
                bytes[i] = value;
            }
            if let Some(cut) = cut {
                bytes.truncate(cut.index(bytes.len()));
            }
            load_must_not_panic(&bytes);
        }

        #[test]
        fn random_number_mutations_of_a_small_glb_never_panic(
            edits in proptest::collection::vec(
                (any::<proptest::sample::Index>(), proptest::sample::select(vec![
                    json!(0), json!(1), json!(2), json!(3), json!(4), json!(5), json!(7),
                    json!(8), json!(12), json!(13), json!(255), json!(256), json!(65535),
                    json!(1u64 << 31), json!(u32::MAX), json!(1u64 << 40), json!(u64::MAX),
                    json!(-1), json!(0.5), json!(1e30), json!(5120), json!(5121), json!(5122),
                    json!(5123), json!(5125), json!(5126),
                ])),
                1..4,
            ),
        ) {
            let (mut json, bin) = small_glb_json();
            let mut pointers = Vec::new();
            number_pointers(&json, String::new(), &mut pointers);
            for (at, value) in edits {
                let p = &pointers[at.index(pointers.len())];
                if let Some(slot) = json.pointer_mut(p) {
                    *slot = value;
                }
            }
            load_must_not_panic(&glb(&json, &bin));
        }
    }

    #[test]
    fn relative_uris_resolve_and_escapes_are_refused() {
        assert_eq!(
            resolve_relative_uri("a.bin").unwrap(),
            PathBuf::from("a.bin")
        );
        assert_eq!(
            resolve_relative_uri("tex/My%20Image.png").unwrap(),
            PathBuf::from("tex/My Image.png")
        );
        assert_eq!(
            resolve_relative_uri("x/../b.png").unwrap(),
            PathBuf::from("b.png")
        );
        for bad in [
            "../secret.bin",
            "a/../../b.bin",
            "%2e%2e/b.bin",
            "/etc/passwd",
            "\\\\server\\share\\x.bin",
            "C:/x.bin",
            "http://example.com/x.bin",
            "https://example.com/x.bin",
            "file:///etc/passwd",
            "",
            ".",
            "%zz",
        ] {
            assert!(resolve_relative_uri(bad).is_err(), "{bad:?} was accepted");
        }
    }
}
