//! From a hit to a pixel's colour: the texture filter's lookup over the sample's region,
//! the material's factor and alpha mode, and the lighting. The tracing passes, the
//! re-filtering of a G-buffer and the inspector all shade through `shade_hit`.

use glam::{Vec2, Vec3, Vec4};

use crate::bvh::Bvh;
use crate::camera::{Ray, RayGenerator};
use crate::filter::{FilterStats, SampleRequest, TextureFilter};
use crate::render::framebuffer::PixelHit;
use crate::render::settings::{RenderSettings, Shading};
use crate::scene::{AlphaMode, Hit, Scene};
/// The result of tracing and shading one sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShadedSample {
    /// Linear premultiplied colour (opaque unless the background is not).
    pub color: Vec4,
    /// The hit, or [`PixelHit::MISS`].
    pub hit: PixelHit,
    /// The filter's statistics (zero for misses and untextured materials).
    pub stats: FilterStats,
}
/// Traces and shades one sample: the ray through `sample_px` (continuous pixel coordinates),
/// standing for the square region of `block_px` pixels whose top-left is `region_origin_px`.
/// The inspector calls it; the tile loop traces its rays itself (or reads them from the
/// G-buffer) and calls the same `shade_hit`, with a region of 1/√n pixels for n samples
/// per pixel, so the two agree when the region is the same (one sample per pixel).
#[allow(clippy::too_many_arguments)]
pub fn shade_sample(
    scene: &Scene,
    bvh: &Bvh,
    settings: &RenderSettings,
    filter: &dyn TextureFilter,
    sample_px: Vec2,
    region_origin_px: Vec2,
    block_px: u32,
) -> ShadedSample {
    let rays = settings.camera.rays(settings.width_px, settings.height_px);
    let ray = rays.ray(sample_px.x, sample_px.y);
    let hit = bvh.closest_hit(scene, &ray);
    shade_hit(
        scene,
        bvh,
        settings,
        filter,
        &rays,
        ray,
        hit.as_ref(),
        region_origin_px,
        block_px as f32,
    )
}
/// Shades a traced sample: looks up the hit's texture with `filter` over the footprint of the
/// square region (`region_origin_px`, `region_side_px`), applies the material and lighting.
/// Both the tracing passes and the re-filtering of a [`GBuffer`] come through here, which is
/// why a re-filtered image equals a traced one bit for bit.
#[allow(clippy::too_many_arguments)]
pub(crate) fn shade_hit(
    scene: &Scene,
    bvh: &Bvh,
    settings: &RenderSettings,
    filter: &dyn TextureFilter,
    rays: &RayGenerator,
    ray: Ray,
    hit: Option<&Hit>,
    region_origin_px: Vec2,
    region_side_px: f32,
) -> ShadedSample {
    let Some(hit) = hit else {
        return ShadedSample {
            color: scene.background,
            hit: PixelHit::MISS,
            stats: FilterStats::default(),
        };
    };
    let mesh = &scene.meshes[hit.triangle.mesh as usize];
    let material = &scene.materials[mesh.material];
    let factor = crate::texture::premultiply(material.base_color_factor);
    let (texel, uv, stats) = match &material.base_color_texture {
        Some(binding) => {
            let uv = binding.transform.apply(mesh.uv_at(
                hit.triangle.triangle,
                binding.tex_coord,
                hit.barycentric,
            ));
            let request = SampleRequest {
                scene,
                bvh,
                rays: *rays,
                hit,
                ray,
                binding,
                texture: &scene.textures[binding.texture],
                uv,
                region_origin_px,
                region_side_px,
            };
            let s = filter.sample(&request);
            (s.color, uv.as_vec2(), s.stats)
        }
        None => (Vec4::ONE, Vec2::ZERO, FilterStats::default()),
    };
    // Premultiplied times premultiplied is premultiplied: (c₁a₁)(c₂a₂) has alpha a₁a₂.
    let surface = texel * factor;
    let mut color = match material.alpha_mode {
        // OPAQUE ignores alpha, and a MASK hit is opaque by construction (holes were
        // skipped by the tracer), so both show the straight colour.
        AlphaMode::Opaque | AlphaMode::Mask { .. } => {
            let straight = if surface.w > 0.0 {
                surface.truncate() / surface.w
            } else {
                Vec3::ZERO
            };
            straight.extend(1.0)
        }
        // BLEND is composited over the background only (no further geometry is traced).
        AlphaMode::Blend => surface + scene.background * (1.0 - surface.w),
    };
    if settings.shading == Shading::Lambert {
        let mut n = mesh.normal_at(hit.triangle.triangle, hit.barycentric);
        if n.dot(ray.direction) > 0.0 {
            n = -n;
        }
        let light = &scene.light;
        let lit = light.ambient + light.color * n.dot(-light.direction).max(0.0);
        color = (color.truncate() * lit).extend(color.w);
    }
    ShadedSample {
        color,
        hit: PixelHit {
            mesh: hit.triangle.mesh,
            triangle: hit.triangle.triangle,
            barycentric: hit.barycentric,
            uv,
            t: hit.t,
        },
        stats,
    }
}
