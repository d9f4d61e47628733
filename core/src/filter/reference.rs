//! The `reference` filter: n × n stratified samples, each bilinear on the full-resolution
//! texture; in the renderer every sample is its own ray, for a bare footprint the samples
//! are spread over the quad with area weights.

use glam::{DVec4, Vec2};

use crate::filter::interface::{FilterSample, FilterStats, SampleRequest};
use crate::filter::options::{FilterOptions, GAUSS_RADIUS_PX, GAUSS_SIGMA_PX, PixelFilter};
use crate::footprint::Footprint;
use crate::texture::Texture;
use crate::texture::wrap::WrapMode;
/// A deterministic value in [0, 1) from a few integers (splitmix64).
fn hash01(a: u64, b: u64, c: u64) -> f64 {
    // The three inputs are spread by odd multipliers before the mix, so that permuting them
    // gives another value.
    let z = a
        .wrapping_mul(crate::fastmath::SPLITMIX_GAMMA)
        .wrapping_add(b.wrapping_mul(0xbf58_476d_1ce4_e5b9))
        .wrapping_add(c.wrapping_mul(0x94d0_49bb_1331_11eb));
    (crate::fastmath::splitmix64(z) >> 11) as f64 / (1u64 << 53) as f64
}

/// Stratified samples over the quad (bilinear in its corners), each bilinear on the texture
/// and weighted by the local area of the quad's parametrisation, so the estimate is the box
/// integral over the quad, not over its parameter square.
pub(crate) fn reference_over_quad(
    texture: &Texture,
    f: &Footprint,
    per_axis: u32,
    wrap_u: WrapMode,
    wrap_v: WrapMode,
) -> FilterSample {
    let n = per_axis.max(1);
    let [p0, p1, p2, p3] = f.uv;
    let mut sum = DVec4::ZERO;
    let mut sum_w = 0.0;
    let seed = f.centre_uv.x.to_bits() ^ f.centre_uv.y.to_bits().rotate_left(32);
    for j in 0..n {
        for i in 0..n {
            let s = (i as f64 + hash01(seed, (j * n + i) as u64, 1)) / n as f64;
            let t = (j as f64 + hash01(seed, (j * n + i) as u64, 2)) / n as f64;
            let p = (p0 * (1.0 - s) + p1 * s) * (1.0 - t) + (p3 * (1.0 - s) + p2 * s) * t;
            let ds = (p1 - p0) * (1.0 - t) + (p2 - p3) * t;
            let dt = (p3 - p0) * (1.0 - s) + (p2 - p1) * s;
            let w = ds.perp_dot(dt).abs();
            sum += texture.bilinear(p, wrap_u, wrap_v).as_dvec4() * w;
            sum_w += w;
        }
    }
    let color = if sum_w > 0.0 {
        (sum / sum_w).as_vec4()
    } else {
        texture.bilinear(f.centre_uv, wrap_u, wrap_v)
    };
    FilterSample {
        color,
        // Bilinear samples of the texture itself, not of its pyramid.
        stats: FilterStats::texels(4 * n as u64 * n as u64),
    }
}
/// The renderer's reference: n × n stratified rays over the pixel's region, each hit on a
/// surface with the same texture looked up bilinearly at its own uv. Samples that miss or
/// hit another texture are left out, so the value is the texture's ground truth on this
/// surface (coverage is the renderer's business, not the texture filter's).
pub(crate) fn reference_rays(options: &FilterOptions, r: &SampleRequest<'_>) -> FilterSample {
    let n = options.reference_samples_per_axis.max(1);
    let block = r.region_side_px;
    let gauss = options.pixel_filter == PixelFilter::Gauss;
    // The Gaussian's support is 3 × 3 pixels around the region's centre.
    let (o, span) = if gauss {
        let r_px = GAUSS_RADIUS_PX as f32 * block;
        (
            r.region_origin_px + Vec2::splat(block * 0.5 - r_px),
            2.0 * r_px,
        )
    } else {
        (r.region_origin_px, block)
    };
    let centre = r.region_origin_px + Vec2::splat(block * 0.5);
    let sigma = GAUSS_SIGMA_PX as f32 * block;
    let seed = (o.x.to_bits() as u64) | ((o.y.to_bits() as u64) << 32);
    let mut sum = DVec4::ZERO;
    let mut sum_w = 0.0;
    let mut count = 0u32;
    for j in 0..n {
        for i in 0..n {
            let idx = (j * n + i) as u64;
            let jx = hash01(seed, idx, 1) as f32;
            let jy = hash01(seed, idx, 2) as f32;
            let px = o + Vec2::new(i as f32 + jx, j as f32 + jy) * (span / n as f32);
            let weight = if gauss {
                let d = (px - centre) / sigma;
                (-0.5 * d.length_squared() as f64).exp()
            } else {
                1.0
            };
            let ray = r.rays.ray(px.x, px.y);
            let Some(hit) = r.bvh.closest_hit(r.scene, &ray) else {
                continue;
            };
            let mesh = &r.scene.meshes[hit.triangle.mesh as usize];
            let Some(binding) = &r.scene.materials[mesh.material].base_color_texture else {
                continue;
            };
            if binding.texture != r.binding.texture {
                continue;
            }
            let uv = binding.transform.apply(mesh.uv_at(
                hit.triangle.triangle,
                binding.tex_coord,
                hit.barycentric,
            ));
            sum += r
                .texture
                .bilinear(uv, binding.wrap_u, binding.wrap_v)
                .as_dvec4()
                * weight;
            sum_w += weight;
            count += 1;
        }
    }
    let color = if sum_w > 0.0 {
        (sum / sum_w).as_vec4()
    } else {
        r.texture.bilinear(r.uv, r.binding.wrap_u, r.binding.wrap_v)
    };
    FilterSample {
        color,
        stats: FilterStats::texels(4 * count.max(1) as u64),
    }
}
