//! The `stf` filter: stochastic texture filtering (Pharr, Wronski, Salvi and Fajardo,
//! "Filtering After Shading with Stochastic Texture Filtering", I3D 2024). Each sample reads
//! ONE cell, the nearest on a level chosen from the footprint, at a position drawn from the
//! filter kernel, so the filter is a one-lookup estimator whose mean is the filtered value:
//!
//! - the box over the footprint quad: a uniform point in the quad (one of its two triangles
//!   by area, then a uniform point in it), so the mean is the box integral over the quad of
//!   the level-k texture;
//! - under the Gaussian pixel kernel ([`PixelFilter::Gauss`], renderer only): a screen-space
//!   offset drawn from the truncated Gaussian (σ = [`GAUSS_SIGMA_PX`], support half-width
//!   [`GAUSS_RADIUS_PX`], in units of the request's region), taken to uv by the projective
//!   map of the pixel's quad (exact on the hit's plane), so the mean is the Gaussian-filtered
//!   texture as the `reference` sees it;
//! - magnification under [`Reconstruction::Bilinear`] as the paper's stochastic bilinear:
//!   the texel-space position is jittered by a uniform offset in [−½, ½)² before the nearest
//!   cell is taken. A nearest lookup is the cell lattice convolved with a one-cell box, and
//!   a box convolved with a box is the bilinear tent, so the expected value is the bilinear
//!   interpolation exactly (a test checks it). [`Reconstruction::Nearest`] reads the cell
//!   under the point.
//!
//! The level is the options' [`crate::footprint::lod::LodChoice`] on the footprint (`--k`),
//! as `quadtree` takes it: its mean under the box is then the box integral over the quad of
//! the level-k texture, the quantity `quadtree` computes exactly. The random numbers are the
//! project's hash ([`crate::fastmath::splitmix64`]) of a seed from the request (its region's
//! origin and side, which the renderer's jitter moves per sample, so every jittered pass
//! draws new positions and a render is a deterministic function of its seed) and, for a bare
//! footprint (batch lookups), of its centre. The image is noisy at one sample per pixel and
//! converges as the renderer's jittered passes average it.

use glam::DVec2;

use crate::fastmath::{SPLITMIX_GAMMA, splitmix64};
use crate::filter::interface::{FilterSample, FilterStats, SampleRequest, request_footprint};
use crate::filter::options::{
    FilterOptions, GAUSS_RADIUS_PX, GAUSS_SIGMA_PX, PixelFilter, Reconstruction,
};
use crate::filter::point::cell_at_texel;
use crate::footprint::Footprint;
use crate::integrate::WrappedLevel;
use crate::texture::pyramid::Pyramid;
use crate::texture::wrap::WrapMode;

/// How many Gaussian offsets are drawn at most before one inside the support (and in front
/// of the horizon) is found; the last resort is the region's centre. Outside ±3σ on either
/// axis falls one draw in about 190, so a second draw is rare and a sixteenth never seen.
const GAUSS_DRAWS_MAX: u64 = 16;

/// The `i`-th uniform value in [0, 1) of the stream `seed` (splitmix64 of the seed advanced
/// by `i + 1` steps of its increment, 53 bits).
#[inline]
fn uniform(seed: u64, i: u64) -> f64 {
    let z = splitmix64(seed.wrapping_add((i + 1).wrapping_mul(SPLITMIX_GAMMA)));
    (z >> 11) as f64 / (1u64 << 53) as f64
}

/// The seed of a bare footprint: its centre's bits, so a batch lookup of the same footprint
/// gives the same sample.
pub(crate) fn footprint_seed(f: &Footprint) -> u64 {
    splitmix64(f.centre_uv.x.to_bits() ^ f.centre_uv.y.to_bits().rotate_left(32))
}

/// The seed of a render request: its region's origin (moved by the renderer's jitter, which
/// is seeded by the render's seed) and side.
fn request_seed(r: &SampleRequest<'_>) -> u64 {
    let origin =
        (r.region_origin_px.x.to_bits() as u64) | ((r.region_origin_px.y.to_bits() as u64) << 32);
    splitmix64(origin ^ splitmix64(r.region_side_px.to_bits() as u64))
}

/// A uniform point in the quad `uv` (corners in order) from the uniforms `u0`, `u1`, `u2`:
/// the triangle (0, 1, 2) or (0, 2, 3) by area, then the square-root map onto it. A quad
/// without area gives its first corner's triangle's point (all corners, for a point).
fn uniform_in_quad(uv: &[DVec2; 4], u0: f64, u1: f64, u2: f64) -> DVec2 {
    let [p0, p1, p2, p3] = *uv;
    let a1 = (p1 - p0).perp_dot(p2 - p0).abs();
    let a2 = (p2 - p0).perp_dot(p3 - p0).abs();
    let (b, c) = if u0 * (a1 + a2) < a1 {
        (p1, p2)
    } else {
        (p2, p3)
    };
    let r = u1.sqrt();
    p0 * (1.0 - r) + b * (r * (1.0 - u2)) + c * (r * u2)
}

/// Where one stochastic sample reads: the point drawn from the kernel, the texel position
/// on level `k` after the stochastic bilinear jitter, and the cell that position falls in.
/// What the `stf` filter reads (a bare footprint's sample and the renderer's), and what the
/// inspector draws.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StfDraw {
    /// The point drawn from the kernel, in unit uv (before the bilinear jitter).
    pub uv: DVec2,
    /// The level read.
    pub k: u32,
    /// The position on level `k` in that level's cells, jittered by [−½, ½)² under
    /// [`Reconstruction::Bilinear`]; the cell read is the one holding it (wrapped).
    pub texel: DVec2,
}

impl StfDraw {
    /// The draw at `uv` on level `k` with the uniforms `jitter` ∈ [0, 1)².
    fn new(uv: DVec2, k: u32, jitter: DVec2, reconstruction: Reconstruction) -> Self {
        let mut texel = uv * (1u32 << k) as f64;
        if reconstruction == Reconstruction::Bilinear {
            texel += jitter - 0.5;
        }
        Self { uv, k, texel }
    }

    /// The cell read, from `pyramid` under the wraps: a non-finite point reads the level's
    /// first cell.
    fn read(&self, pyramid: &Pyramid, wrap_u: WrapMode, wrap_v: WrapMode) -> FilterSample {
        let color = if self.uv.is_finite() {
            cell_at_texel(
                WrappedLevel::new(pyramid, self.k, wrap_u, wrap_v),
                self.texel,
            )
        } else {
            pyramid.cell(self.k, 0, 0)
        };
        FilterSample {
            color,
            stats: FilterStats::on_level(self.k, 1),
        }
    }
}

/// The draw of one stochastic sample of the box over footprint `f`: a uniform point of the
/// quad on the options' level, from the stream `seed`.
fn stf_footprint_draw(
    pyramid: &Pyramid,
    f: &Footprint,
    options: &FilterOptions,
    seed: u64,
) -> StfDraw {
    let k = options.lod.choose(f, pyramid.finest_level());
    let p = uniform_in_quad(&f.uv, uniform(seed, 0), uniform(seed, 1), uniform(seed, 2));
    let jitter = DVec2::new(uniform(seed, 3), uniform(seed, 4));
    StfDraw::new(p, k, jitter, options.reconstruction)
}

/// One stochastic sample of the box over footprint `f`: the level-k cell (k from the
/// options' level choice) at a uniform point of the quad, from the stream `seed`.
pub(crate) fn stf_footprint(
    pyramid: &Pyramid,
    f: &Footprint,
    options: &FilterOptions,
    seed: u64,
    wrap_u: WrapMode,
    wrap_v: WrapMode,
) -> FilterSample {
    stf_footprint_draw(pyramid, f, options, seed).read(pyramid, wrap_u, wrap_v)
}

/// An offset in pixels of the region drawn from the truncated Gaussian pixel kernel (σ =
/// [`GAUSS_SIGMA_PX`], |x|, |y| ≤ [`GAUSS_RADIUS_PX`]) by Box–Muller, from draw `draw` of
/// the stream `seed`; `None` outside the support.
fn gauss_offset(seed: u64, draw: u64) -> Option<DVec2> {
    // Uniforms 0..5 belong to the box sample; each draw takes two more.
    let (u1, u2) = (uniform(seed, 8 + 2 * draw), uniform(seed, 9 + 2 * draw));
    let radius = (-2.0 * (1.0 - u1).ln()).sqrt() * GAUSS_SIGMA_PX;
    let d = DVec2::from_angle(std::f64::consts::TAU * u2) * radius;
    (d.abs().max_element() <= GAUSS_RADIUS_PX).then_some(d)
}

/// The projective map of the unit square onto the quad `q` (corners for (0, 0), (1, 0),
/// (1, 1), (0, 1)), Heckbert's square-to-quad form: the pixel's screen square goes to the
/// footprint on the hit's plane this way exactly, points outside the square included.
/// Returns `None` for a point beyond the horizon (denominator ≤ 0) or a degenerate quad.
fn square_to_quad(q: &[DVec2; 4], s: f64, t: f64) -> Option<DVec2> {
    let [p0, p1, p2, p3] = *q;
    let sum = p0 - p1 + p2 - p3;
    let (d1, d2) = (p1 - p2, p3 - p2);
    let det = d1.perp_dot(d2);
    let (g, h) = if sum == DVec2::ZERO {
        (0.0, 0.0)
    } else if det != 0.0 {
        (sum.perp_dot(d2) / det, d1.perp_dot(sum) / det)
    } else {
        return None;
    };
    let a = p1 - p0 + p1 * g;
    let b = p3 - p0 + p3 * h;
    let w = g * s + h * t + 1.0;
    let p = (a * s + b * t + p0) / w;
    (w > 0.0 && p.is_finite()).then_some(p)
}

/// The draw of the renderer's sample: where the `stf` filter reads for request `r` (under
/// the box kernel a uniform point of the footprint quad, under the Gaussian an offset from
/// the truncated Gaussian through the quad's projective map).
pub fn stf_request_draw(
    pyramid: &Pyramid,
    options: &FilterOptions,
    r: &SampleRequest<'_>,
) -> StfDraw {
    let footprint = request_footprint(r).finite_or_point();
    let seed = request_seed(r);
    if options.pixel_filter != PixelFilter::Gauss {
        return stf_footprint_draw(pyramid, &footprint, options, seed);
    }
    let k = options.lod.choose(&footprint, pyramid.finest_level());
    // The offsets are in pixels of the region; the quad spans the region's square.
    let uv = (0..GAUSS_DRAWS_MAX)
        .filter_map(|draw| gauss_offset(seed, draw))
        .find_map(|d| square_to_quad(&footprint.uv, 0.5 + d.x, 0.5 + d.y))
        .unwrap_or(footprint.centre_uv);
    let jitter = DVec2::new(uniform(seed, 3), uniform(seed, 4));
    StfDraw::new(uv, k, jitter, options.reconstruction)
}

/// The renderer's sample: under the box kernel [`stf_footprint`] on the request's footprint;
/// under the Gaussian, the cell at a Gaussian offset from the region's centre taken through
/// the footprint's projective map, on the level of the pixel's own footprint. One cell read.
pub(crate) fn stf_request(
    pyramid: &Pyramid,
    options: &FilterOptions,
    r: &SampleRequest<'_>,
) -> FilterSample {
    stf_request_draw(pyramid, options, r).read(pyramid, r.binding.wrap_u, r.binding.wrap_v)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::filter::prepared::PreparedTexture;
    use crate::footprint::lod::LodChoice;
    use crate::texture::Texture;
    use glam::{DVec4, Vec4};

    /// A `side` × `side` checkerboard of `check` × `check`-texel squares of two colours.
    fn checkerboard(side: u32, check: u32, a: Vec4, b: Vec4) -> Texture {
        let texels = (0..side * side)
            .map(|i| {
                let (x, y) = (i % side / check, i / side / check);
                if (x + y) % 2 == 0 { a } else { b }
            })
            .collect();
        Texture::from_linear_premultiplied("checker", side, side, texels).unwrap()
    }

    /// The mean of `n` seeds of [`stf_footprint`].
    fn mean_over_seeds(
        p: &Pyramid,
        f: &Footprint,
        o: &FilterOptions,
        n: u64,
        wrap: WrapMode,
    ) -> DVec4 {
        let mut sum = DVec4::ZERO;
        for seed in 0..n {
            sum += stf_footprint(p, f, o, splitmix64(seed), wrap, wrap)
                .color
                .as_dvec4();
        }
        sum / n as f64
    }

    /// Over many seeds the mean converges to the exact box integral of the same footprint
    /// (`closed-form`, analytic on a checkerboard, nearest reconstruction on level N): within
    /// 4σ/√n, σ ≤ half the two colours' difference for a two-valued estimator.
    #[test]
    fn the_mean_over_seeds_converges_to_the_closed_form_box_integral() {
        let (a, b) = (
            Vec4::new(0.9, 0.1, 0.3, 1.0),
            Vec4::new(0.05, 0.7, 0.2, 1.0),
        );
        let texture = std::sync::Arc::new(checkerboard(64, 4, a, b));
        let prepared = PreparedTexture::new(texture);
        let p = prepared.pyramid();
        let options = FilterOptions {
            lod: LodChoice::Fixed(p.finest_level()),
            reconstruction: Reconstruction::Nearest,
            ..FilterOptions::default()
        };
        let n = 20_000u64;
        let sigma = ((a - b).abs() * 0.5).as_dvec4();
        let tolerance = sigma * (4.0 / (n as f64).sqrt());
        let mut rng = crate::testing::Lcg::new(5);
        let mut r = |lo: f64, hi: f64| lo + (hi - lo) * rng.next_f64();
        for case in 0..12 {
            let centre = DVec2::new(r(-0.5, 1.5), r(-0.5, 1.5));
            let f = Footprint::parallelogram(
                centre,
                DVec2::new(r(0.01, 0.2), r(-0.05, 0.05)),
                DVec2::new(r(-0.05, 0.05), r(0.01, 0.15)),
            );
            // A perspective-like quad too: one corner pulled in.
            let mut quad = f;
            quad.uv[2] = quad.uv[2] * 0.8 + quad.centre_uv * 0.2;
            for (f, wrap) in [(f, WrapMode::Repeat), (quad, WrapMode::MirroredRepeat)] {
                let exact = crate::filter::closed_form::filter(&prepared, &f, &options, wrap, wrap)
                    .color
                    .as_dvec4();
                let mean = mean_over_seeds(p, &f, &options, n, wrap);
                let err = (mean - exact).abs();
                assert!(
                    err.cmple(tolerance).all(),
                    "case {case}: mean {mean} against {exact}, tolerance {tolerance}"
                );
            }
        }
    }

    /// The stochastic bilinear jitter: at a point footprint the mean is the bilinear value.
    #[test]
    fn the_jittered_nearest_lookup_averages_to_bilinear() {
        let texture = crate::testing::random_opaque_texture(16, 16, 2);
        let p = Pyramid::build(&texture);
        let options = FilterOptions::default();
        let n = 40_000u64;
        for uv in [DVec2::new(0.31, 0.77), DVec2::new(0.02, 0.99)] {
            let f = Footprint::point(uv);
            let wrap = WrapMode::Repeat;
            let want = crate::filter::point::bilinear_on_level(
                crate::integrate::WrappedLevel::new(&p, 4, wrap, wrap),
                uv,
            )
            .as_dvec4();
            let mean = mean_over_seeds(&p, &f, &options, n, wrap);
            // Channels in [0, 1]: σ ≤ ½.
            let tolerance = 4.0 * 0.5 / (n as f64).sqrt();
            assert!(
                (mean - want).abs().max_element() < tolerance,
                "{uv}: {mean} against {want}"
            );
        }
    }

    /// The same seed gives the same sample; the seeds give different samples.
    #[test]
    fn a_sample_is_a_deterministic_function_of_its_seed() {
        let p = Pyramid::build(&crate::testing::random_texture(32, 32, 8));
        let f = Footprint::parallelogram(
            DVec2::new(0.4, 0.4),
            DVec2::new(0.2, 0.0),
            DVec2::new(0.0, 0.2),
        );
        // On the texels (32 × 32): the auto level of so wide a footprint has few cells.
        let o = FilterOptions {
            lod: LodChoice::Fixed(5),
            ..FilterOptions::default()
        };
        let wrap = WrapMode::Repeat;
        let mut distinct = std::collections::HashSet::new();
        for seed in 0..64 {
            let s1 = stf_footprint(&p, &f, &o, seed, wrap, wrap);
            let s2 = stf_footprint(&p, &f, &o, seed, wrap, wrap);
            assert_eq!(s1, s2);
            assert_eq!(s1.stats.cells_read, 1);
            distinct.insert(s1.color.to_array().map(f32::to_bits));
        }
        assert!(distinct.len() > 16, "{} distinct samples", distinct.len());
        assert_eq!(footprint_seed(&f), footprint_seed(&f));
    }

    /// The projective map sends the square's corners to the quad's, and the centre of a
    /// parallelogram to its centre; beyond the horizon it refuses.
    #[test]
    fn square_to_quad_maps_the_corners() {
        let q = [
            DVec2::new(0.1, 0.2),
            DVec2::new(0.9, 0.25),
            DVec2::new(0.6, 0.5),
            DVec2::new(0.3, 0.45),
        ];
        for (i, (s, t)) in [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]
            .into_iter()
            .enumerate()
        {
            let p = square_to_quad(&q, s, t).unwrap();
            assert!((p - q[i]).length() < 1e-12, "{i}: {p} against {}", q[i]);
        }
        let par = [
            DVec2::ZERO,
            DVec2::new(1.0, 0.0),
            DVec2::new(1.5, 1.0),
            DVec2::new(0.5, 1.0),
        ];
        assert_eq!(square_to_quad(&par, 0.5, 0.5), Some(DVec2::new(0.75, 0.5)));
        // A trapezoid narrowing towards t = 1 (its uv per pixel shrinking that way: the
        // plane comes nearer) has its horizon on the other side, at t = −1 (w = 1 + t).
        let receding = [
            DVec2::ZERO,
            DVec2::new(1.0, 0.0),
            DVec2::new(0.75, 1.0),
            DVec2::new(0.25, 1.0),
        ];
        assert!(square_to_quad(&receding, 0.5, 40.0).is_some());
        assert!(square_to_quad(&receding, 0.5, -0.9).is_some());
        assert_eq!(square_to_quad(&receding, 0.5, -1.5), None);
    }

    /// The Gaussian offsets have the truncated kernel's spread: mean 0, variance per axis
    /// σ² · (1 − 2·3·φ(3)/(2Φ(3) − 1)) ≈ 0.9733 σ² for the support at 3σ.
    #[test]
    fn gaussian_offsets_have_the_truncated_kernels_moments() {
        let n = 50_000u64;
        let (mut sum, mut sum2, mut count) = (DVec2::ZERO, DVec2::ZERO, 0.0);
        for seed in 0..n {
            if let Some(d) = (0..GAUSS_DRAWS_MAX).find_map(|i| gauss_offset(splitmix64(seed), i)) {
                assert!(d.abs().max_element() <= GAUSS_RADIUS_PX);
                sum += d;
                sum2 += d * d;
                count += 1.0;
            }
        }
        assert_eq!(count, n as f64);
        let mean = sum / count;
        let var = sum2 / count - mean * mean;
        let want = GAUSS_SIGMA_PX * GAUSS_SIGMA_PX * 0.9733;
        assert!(mean.abs().max_element() < 0.01, "{mean}");
        assert!(
            (var - want).abs().max_element() < 0.01 * want + 0.003,
            "{var} against {want}"
        );
    }
}
