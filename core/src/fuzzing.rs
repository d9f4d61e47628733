//! The bodies of the fuzz targets, shared by `fuzz/` (cargo-fuzz) and the regression replay
//! in `core/tests/regression.rs`, so a crash file found by the fuzzer is replayed by
//! `cargo test` through exactly the code that crashed.
//!
//! Each function takes arbitrary bytes and must return without panicking: a bad input is
//! an `Err` from the library, never a panic. Where a cheap oracle exists the function also
//! checks the answer (the walk against the brute-force sum), so the fuzzer looks for wrong
//! numbers as well as crashes; a wrong number panics with both values.

use std::path::Path;
use std::sync::Arc;

use glam::{DVec4, Vec2, Vec3, Vec4};

use crate::bvh::Bvh;
use crate::camera::Camera;
use crate::filter::FilterKind;
use crate::filter::{FilterOptions, PixelFilter, Reconstruction};
use crate::footprint::fragments::FragmentMode;
use crate::footprint::lod::LodChoice;
use crate::integrate::{
    NoTrace, Rect, Trace, WrappedLevel, integrate, integrate_brute_force, integrate_thin,
};
use crate::render::{RenderSettings, render_blocking};
use crate::scene::{AlphaMode, Material, Mesh, Scene, SceneError, TextureBinding, UvTransform};
use crate::texture::pyramid::Pyramid;
use crate::texture::wrap::WrapMode;
use crate::texture::{ColorSpace, Texture};

/// Reads fuzz input as a stream of small typed values; past the end every read gives zero,
/// so every input, the empty one included, decodes to something.
struct Input<'a> {
    bytes: &'a [u8],
}

impl<'a> Input<'a> {
    fn new(bytes: &'a [u8]) -> Self {
        Self { bytes }
    }

    fn u8(&mut self) -> u8 {
        match self.bytes.split_first() {
            Some((&b, rest)) => {
                self.bytes = rest;
                b
            }
            None => 0,
        }
    }

    fn u32(&mut self) -> u32 {
        u32::from_le_bytes([self.u8(), self.u8(), self.u8(), self.u8()])
    }

    fn u64(&mut self) -> u64 {
        (u64::from(self.u32()) << 32) | u64::from(self.u32())
    }

    /// A value in `[lo, hi]`, or, for one tag byte in 16, any bit pattern (NaN and the
    /// infinities included), so hostile values are tried without drowning the sane ones.
    fn f32_in(&mut self, lo: f32, hi: f32) -> f32 {
        if self.u8().is_multiple_of(16) {
            return f32::from_bits(self.u32());
        }
        let t = self.u32() as f32 / u32::MAX as f32;
        lo + (hi - lo) * t
    }

    fn f64_in(&mut self, lo: f64, hi: f64) -> f64 {
        if self.u8().is_multiple_of(16) {
            return f64::from_bits(self.u64());
        }
        let t = self.u64() as f64 / u64::MAX as f64;
        lo + (hi - lo) * t
    }

    fn wrap(&mut self) -> WrapMode {
        match self.u8() % 3 {
            0 => WrapMode::Repeat,
            1 => WrapMode::MirroredRepeat,
            _ => WrapMode::ClampToEdge,
        }
    }

    fn vec3(&mut self, lo: f32, hi: f32) -> Vec3 {
        Vec3::new(
            self.f32_in(lo, hi),
            self.f32_in(lo, hi),
            self.f32_in(lo, hi),
        )
    }
}

/// A small random texture whose size and texels come from the input (1–32 texels a side).
fn texture_from(input: &mut Input<'_>) -> Texture {
    let w = 1 + u32::from(input.u8() % 32);
    let h = 1 + u32::from(input.u8() % 32);
    crate::testing::random_texture(w, h, input.u64())
}

/// Fuzz target `gltf`: glTF or GLB bytes through the loader. Side files are refused (the
/// file's folder does not exist), so only what the input holds is read. A scene that loads
/// is also put in a BVH and traced by a handful of rays, since a BVH over non-finite
/// bounds is where bad geometry would show.
///
/// # Panics
/// When the loader panics, or when its second line of defence (a caught panic) is what
/// stopped the input: the validation in front of the crate calls should have.
pub fn gltf(data: &[u8]) {
    let path = Path::new("/nonexistent-footprint-fuzz/input.glb");
    match Scene::from_gltf_bytes(path, data) {
        Ok(scene) => {
            let bvh = Bvh::build(&scene);
            let aspect = 1.0;
            let camera = scene
                .camera(0, aspect)
                .unwrap_or_else(|| match scene.bounds() {
                    Some((lo, hi)) => Camera::frame_bounds(lo, hi, 0.8, aspect),
                    None => Camera::look_at(Vec3::Z, Vec3::ZERO, 0.8, aspect),
                });
            for (x, y) in [(0.5, 0.5), (1.5, 2.5), (3.5, 3.5)] {
                let ray = camera.ray_through(x, y, 4, 4);
                let _ = bvh.closest_hit(&scene, &ray);
            }
        }
        Err(SceneError::Panic { message, .. }) => {
            panic!("the loader's validation let through an input a crate panicked on: {message}")
        }
        Err(_) => {}
    }
}

/// Fuzz target `texture`: image bytes through [`Texture::decode`] as the loader calls it
/// (sRGB), and, when the image decodes and is small, its pyramid and the pyramid's
/// [`Pyramid::validate`].
///
/// # Panics
/// When decoding panics or a decoded image gives an invalid pyramid.
pub fn texture(data: &[u8]) {
    if let Ok(texture) = Texture::decode("fuzz input", data, ColorSpace::Srgb)
        && u64::from(texture.width_px()) * u64::from(texture.height_px()) <= 1 << 20
    {
        let pyramid = Pyramid::build(&texture);
        if let Err(problem) = pyramid.validate() {
            panic!("pyramid of a decoded image is invalid: {problem}");
        }
    }
}

/// Fuzz target `integrate`: a random rectangle (sometimes non-finite, inverted or far
/// outside the unit square), a random k (sometimes deeper than the tree) and wrap modes on
/// a small random texture. Errors are fine; a value must match the brute-force sum over
/// the same cells, with and without the trace, and the thin path must agree when it answers.
///
/// # Panics
/// On a panic in the integrator or a value that differs from the oracle.
pub fn integrate_rect(data: &[u8]) {
    let mut input = Input::new(data);
    let texture = texture_from(&mut input);
    let pyramid = Pyramid::build(&texture);
    let k = u32::from(input.u8()) % (pyramid.finest_level() + 2);
    let (wrap_u, wrap_v) = (input.wrap(), input.wrap());
    let u0 = input.f64_in(-3.0, 4.0);
    let v0 = input.f64_in(-3.0, 4.0);
    let du = input.f64_in(0.0, 2.0);
    let dv = input.f64_in(0.0, 2.0);
    let rect = Rect::new(u0, v0, u0 + du, v0 + dv);
    let level = WrappedLevel::new(&pyramid, k, wrap_u, wrap_v);

    let plain = integrate(level, rect, &mut NoTrace);
    let mut trace = Trace::default();
    let traced = integrate(level, rect, &mut trace);
    match (&plain, &traced) {
        (Ok(a), Ok(b)) => assert_eq!(a.weighted, b.weighted, "the trace changed the value"),
        (Err(_), Err(_)) => {}
        _ => panic!("with and without a trace disagree on {rect:?}: {plain:?} vs {traced:?}"),
    }
    let Ok(value) = plain else { return };
    // The oracle visits every level-k cell the rectangle touches: only rectangles touching
    // few are checked (counted by rows × columns, since a thin rectangle of tiny area can
    // still touch billions).
    let side = f64::from(1u32 << k);
    let spans = |lo: f64, hi: f64| (hi * side).ceil() - (lo * side).floor();
    let cells = spans(rect.u_min, rect.u_max) * spans(rect.v_min, rect.v_max);
    // Beyond 2^50 cells from the origin the oracle's f64 cell edges are no longer exact
    // (at 6e14 × 32 it summed zero where the walk's clamp overhang is right), so the oracle
    // is only asked where it can be.
    let far = [rect.u_min, rect.u_max, rect.v_min, rect.v_max]
        .iter()
        .any(|x| (x * side).abs() >= 2f64.powi(50));
    if cells.is_finite() && cells <= 4096.0 && !far {
        let oracle = integrate_brute_force(level, rect)
            .expect("the walk accepted the rectangle, so the oracle must");
        assert_close(value.weighted, oracle, rect.area(), "walk vs brute force");
        if let Some(thin) = integrate_thin(level, rect) {
            assert_close(
                thin.weighted,
                oracle,
                rect.area(),
                "thin path vs brute force",
            );
        }
    }
}

fn assert_close(got: DVec4, want: DVec4, area: f64, what: &str) {
    // The pyramid stores its coarser levels' means in f32, so a walk that reads a coarse
    // cell where the oracle adds its level-k cells differs by f32 rounding (about 1e-7
    // relative): the workspace's oracle tests allow 1e-5 relative, and so does this.
    // Texels are in [0, 1], so the area bounds the sum and makes the absolute floor.
    let tolerance = 1e-5 * want.abs().max_element() + 1e-9 * area + 1e-12;
    let error = (got - want).abs().max_element();
    assert!(
        error <= tolerance,
        "{what}: {got} vs {want} (error {error:e}, tolerance {tolerance:e})"
    );
}

/// Fuzz target `filters`: one random triangle (world positions and uvs, sometimes
/// non-finite or degenerate) under a random camera, rendered at 4 × 4 with every filter
/// and random filter options: the whole path quad → fragments → k → integral.
///
/// # Panics
/// When a render worker panicked (the renderer catches it per tile and reports it; here
/// that report is turned back into a panic so the fuzzer sees it), or when finite inputs
/// gave a non-finite colour.
pub fn filters(data: &[u8]) {
    let mut input = Input::new(data);
    let texture = Arc::new(texture_from(&mut input));
    let positions = vec![
        input.vec3(-2.0, 2.0),
        input.vec3(-2.0, 2.0),
        input.vec3(-2.0, 2.0),
    ];
    let uv = |input: &mut Input<'_>| Vec2::new(input.f32_in(-4.0, 4.0), input.f32_in(-4.0, 4.0));
    let uvs = vec![uv(&mut input), uv(&mut input), uv(&mut input)];
    let finite_geometry =
        positions.iter().all(|p| p.is_finite()) && uvs.iter().all(|t| t.is_finite());
    let binding = TextureBinding {
        texture: 0,
        tex_coord: 0,
        wrap_u: input.wrap(),
        wrap_v: input.wrap(),
        transform: UvTransform::IDENTITY,
    };
    let scene = Scene {
        name: "fuzz".to_owned(),
        meshes: vec![Mesh {
            name: "triangle".to_owned(),
            material: 0,
            positions,
            normals: Vec::new(),
            tex_coords: [uvs, Vec::new()],
            triangles: vec![[0, 1, 2]],
        }],
        materials: vec![Material {
            name: "fuzz".to_owned(),
            base_color_factor: Vec4::ONE,
            base_color_texture: Some(binding),
            alpha_mode: AlphaMode::Opaque,
            double_sided: true,
        }],
        textures: vec![texture],
        ..Default::default()
    };
    let camera = Camera::look_at(
        input.vec3(-6.0, 6.0),
        input.vec3(-1.0, 1.0),
        input.f32_in(0.01, 3.0),
        1.0,
    );
    let finite_camera = camera.position.is_finite()
        && camera.target.is_finite()
        && camera.vertical_fov_rad.is_finite();
    let options = FilterOptions {
        lod: match input.u8() % 3 {
            0 => LodChoice::Fixed(u32::from(input.u8() % 14)),
            _ => LodChoice::Auto {
                bias: f64::from(input.f32_in(-4.0, 4.0)).clamp(-16.0, 16.0),
            },
        },
        fragments: match input.u8() % 4 {
            0 => FragmentMode::BoundingBox,
            1 => FragmentMode::Slabs(1 + u32::from(input.u8() % 16)),
            2 => FragmentMode::CellSlabs,
            _ => FragmentMode::Exact,
        },
        reference_samples_per_axis: 1 + u32::from(input.u8() % 4),
        reconstruction: if input.u8().is_multiple_of(2) {
            Reconstruction::Bilinear
        } else {
            Reconstruction::Nearest
        },
        pixel_filter: if input.u8().is_multiple_of(2) {
            PixelFilter::Box
        } else {
            PixelFilter::Gauss
        },
        // Drawn from no byte, so the corpus's inputs keep their meaning.
        ..FilterOptions::default()
    };
    let samples_per_pixel = 1 + u32::from(input.u8() % 2);
    let scene = Arc::new(scene);
    let bvh = Arc::new(Bvh::build(&scene));
    // A filter that cannot run here (`gpu` without an adapter) is not rendered.
    for &kind in FilterKind::ALL
        .iter()
        .filter(|k| k.unavailable_reason().is_none())
    {
        let mut settings = RenderSettings::new(4, 4, camera.clone());
        settings.coarse_blocks_px = vec![2];
        settings.samples_per_pixel = samples_per_pixel;
        let (fb, report) = render_blocking(
            scene.clone(),
            bvh.clone(),
            settings,
            kind.build_with(&options),
        );
        if let Some(error) = report.error {
            panic!("{} panicked in a render worker: {error}", kind.name());
        }
        if finite_geometry && finite_camera {
            for colour in fb.colors() {
                assert!(
                    colour.is_finite(),
                    "{} gave a non-finite colour {colour} from finite inputs ({options:?})",
                    kind.name()
                );
            }
        }
    }
}
