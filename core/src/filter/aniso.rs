//! The `aniso` filter: a model of the hardware anisotropic sampler as the OpenGL extension
//! EXT_texture_filter_anisotropic specifies it (its "Additions to Chapter 3 of the 1.2
//! Specification", the replacement of Section 3.8.5): two scale factors from the
//! derivatives, N trilinear probes along the major axis on a level of detail raised by
//! log₂ N, equal weights.
//!
//! What is followed, from the extension's text:
//!
//! - Px = √(du/dx² + dv/dx²), Py = √(du/dy² + dv/dy²) (here the footprint's two axes,
//!   [`Footprint::axes_uv`], the derivatives for a parallelogram, in level-N texels),
//!   P_max = max(Px, Py), P_min = min(Px, Py);
//! - N = min(⌈P_max / P_min⌉, maxAniso), λ′ = log₂(P_max / N);
//! - τ_aniso = 1/N Σᵢ₌₁..N τ(u(x − ½ + i/(N + 1), y), v(x − ½ + i/(N + 1), y)) when Px > Py
//!   (the y form otherwise): N probes spaced 1/(N + 1) of the major axis apart, symmetric
//!   about the centre, each an ordinary trilinear lookup (this project's
//!   [`FilterKind::Trilinear`](crate::filter::FilterKind::Trilinear) arithmetic, on λ′
//!   instead of log₂ P_max).
//!
//! The clamp is what makes a grazing plane blur: beyond maxAniso the level is chosen for
//! P_max / maxAniso, which is wider than the footprint's minor axis, so the probes read a
//! level too coarse across it.
//!
//! Where real GPUs differ (the extension allows each of these; none is modelled here):
//!
//! - Px and Py may be approximated by any function between max(|du|, |dv|) and |du| + |dv|,
//!   and many implementations take the axes of the footprint's ellipse (or of a
//!   parallelogram fitted to it) rather than the two screen axes, which changes both N and
//!   the direction for sheared footprints.
//! - N may be rounded up to a supported rate (often a power of two), and the probes are
//!   often weighted at the ends (Talisman's "end samples are weighted") or placed to span
//!   the whole axis rather than at i/(N + 1).
//! - λ′ is rounded to a few fractional bits (8 on most desktop parts), LOD bias and clamps
//!   apply, and some vendors use a cheaper "brilinear" blend that snaps to one level near
//!   integer λ′; the texel weights are fixed-point (8 bits of fraction on many parts).
//! - Per vendor the choice of which of these differs, and it is not documented; a real
//!   sampler can be compared with this model only by measuring it: the `gpu` filter
//!   ([`crate::filter::gpu`]) does, and its module doc says how lavapipe differs.

use glam::{DVec2, DVec4};

use crate::filter::interface::{FilterSample, FilterStats, LevelCells};
use crate::filter::mip::{trilinear, trilinear_probe};
use crate::footprint::Footprint;
use crate::texture::pyramid::Pyramid;
use crate::texture::wrap::WrapMode;

/// The number of probes N = min(⌈P_max / P_min⌉, `max_anisotropy`) for the axis lengths
/// `p_max` ≥ `p_min` (at least 1; a footprint without length, or with a NaN, takes one).
pub fn probe_count(p_max: f64, p_min: f64, max_anisotropy: u32) -> u32 {
    let max_anisotropy = max_anisotropy.max(1);
    let ratio = p_max / p_min;
    // A NaN ratio (0 / 0) takes one probe; an infinite one (p_min = 0) takes the clamp.
    if ratio.is_nan() || ratio < 1.0 {
        return 1;
    }
    let n = ratio.ceil();
    if n >= max_anisotropy as f64 {
        max_anisotropy
    } else {
        n as u32
    }
}

/// Where the sampler model looks on a footprint: its N trilinear probes along the major
/// axis and the level of detail λ′ they share (in levels above the finest), as the `aniso`
/// filter takes them and the inspector draws them. Plain values, no allocation: the filter
/// builds one per pixel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AnisoProbes {
    /// N, the number of probes (1 for an isotropic footprint or a maximum of 1).
    pub count: u32,
    /// The footprint's centre in unit uv (the one probe when N = 1).
    pub centre_uv: DVec2,
    /// The major axis in unit uv (the longer of [`Footprint::axes_uv`]).
    pub major_uv: DVec2,
    /// λ′ = log₂(P_max / N) (with one probe the trilinear λ = log₂ P_max, 0 for a point).
    pub lambda: f64,
}

impl AnisoProbes {
    /// The probes' centres in unit uv: i/(N + 1) − ½ of the major axis from the centre for
    /// i = 1…N, or the centre itself when N = 1.
    pub fn centres_uv(&self) -> impl Iterator<Item = DVec2> + '_ {
        let n = self.count;
        (1..=n).map(move |i| match n {
            1 => self.centre_uv,
            _ => self.centre_uv + self.major_uv * (i as f64 / (n + 1) as f64 - 0.5),
        })
    }
}

/// The probes of the sampler model on footprint `f` over a pyramid whose finest level is
/// `finest_level` (see the module's doc).
pub fn aniso_probes(finest_level: u32, f: &Footprint, max_anisotropy: u32) -> AnisoProbes {
    let (a, b) = f.axes_uv();
    let texels = (1u64 << finest_level) as f64;
    let (px, py) = (a.length() * texels, b.length() * texels);
    let (p_max, p_min, major) = if px >= py { (px, py, a) } else { (py, px, b) };
    let count = probe_count(p_max, p_min, max_anisotropy);
    let lambda = if count == 1 {
        // The trilinear lookup's own λ (mip.rs, `trilinear`).
        let rho = a.length().max(b.length()) * texels;
        if rho > 0.0 { rho.log2() } else { 0.0 }
    } else {
        (p_max / count as f64).log2()
    };
    AnisoProbes {
        count,
        centre_uv: f.centre_uv,
        major_uv: major,
        lambda,
    }
}

/// The hardware anisotropic sampler's model on footprint `f` (see the module's doc): N
/// trilinear probes on λ′ = log₂(P_max / N), equal weights. With N = 1 (an isotropic
/// footprint, or `max_anisotropy` 1) it is [`trilinear`] itself, bit for bit.
#[inline]
pub(crate) fn aniso(
    pyramid: &Pyramid,
    f: &Footprint,
    max_anisotropy: u32,
    wrap_u: WrapMode,
    wrap_v: WrapMode,
) -> FilterSample {
    let probes = aniso_probes(pyramid.finest_level(), f, max_anisotropy);
    if probes.count == 1 {
        // One probe at the centre on log₂ P_max: the trilinear lookup, so it is taken as is.
        return trilinear(pyramid, f, wrap_u, wrap_v);
    }
    let mut sum = DVec4::ZERO;
    let mut by_level = LevelCells::default();
    let mut k = 0.0;
    for uv in probes.centres_uv() {
        let (color, probe_k, cells) = trilinear_probe(pyramid, probes.lambda, uv, wrap_u, wrap_v);
        sum += color.as_dvec4();
        by_level.merge(&cells);
        k = probe_k;
    }
    FilterSample {
        color: (sum / probes.count as f64).as_vec4(),
        stats: FilterStats::integrated(k, 0, by_level.total(), by_level),
    }
}

#[cfg(test)]
mod tests {
    use glam::DVec2;

    use super::*;
    use proptest::prelude::*;

    fn wrap_of(i: u8) -> WrapMode {
        [
            WrapMode::Repeat,
            WrapMode::MirroredRepeat,
            WrapMode::ClampToEdge,
        ][i as usize % 3]
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

        /// At maximum anisotropy 1 the sampler is trilinear, to the bit, colour and stats,
        /// for any quad (not only parallelograms) on any texture and wrap.
        #[test]
        fn at_max_anisotropy_one_aniso_is_trilinear_bit_for_bit(
            w in 1u32..40, h in 1u32..40, seed in any::<u64>(),
            corners in proptest::array::uniform4((-2.0f64..3.0, -2.0f64..3.0)),
            spread in 0.0f64..0.3,
            wu in 0u8..3, wv in 0u8..3,
        ) {
            let p = Pyramid::build(&crate::testing::random_texture(w, h, seed));
            let c = DVec2::new(corners[0].0, corners[0].1);
            let uv = corners.map(|(x, y)| c + (DVec2::new(x, y) - c) * spread);
            let f = Footprint { uv, centre_uv: (uv[0] + uv[1] + uv[2] + uv[3]) * 0.25, ..Footprint::point(c) };
            let (wu, wv) = (wrap_of(wu), wrap_of(wv));
            let want = trilinear(&p, &f, wu, wv);
            let got = aniso(&p, &f, 1, wu, wv);
            prop_assert_eq!(got.color.to_array().map(f32::to_bits), want.color.to_array().map(f32::to_bits));
            prop_assert_eq!(got.stats, want.stats);
        }
    }

    #[test]
    fn the_probe_count_is_the_ceiling_of_the_ratio_clamped() {
        assert_eq!(probe_count(3.5, 1.0, 16), 4);
        assert_eq!(probe_count(4.0, 1.0, 16), 4);
        assert_eq!(probe_count(40.0, 1.0, 16), 16);
        assert_eq!(probe_count(40.0, 1.0, 8), 8);
        assert_eq!(probe_count(1.0, 1.0, 16), 1);
        assert_eq!(probe_count(5.0, 0.0, 16), 16);
        assert_eq!(probe_count(0.0, 0.0, 16), 1);
        assert_eq!(probe_count(f64::NAN, 1.0, 16), 1);
        assert_eq!(probe_count(9.0, 1.0, 0), 1);
    }

    /// A footprint 40 × 1 level-N texels at maximum 16 takes 16 probes on λ′ = log₂(40/16),
    /// each 8 cells; at maximum 4 it takes 4 on log₂ 10 (coarser: the clamp's blur).
    #[test]
    fn a_long_footprint_takes_clamped_probes_on_a_raised_level() {
        let p = Pyramid::build(&crate::testing::random_texture(256, 256, 4));
        let texel = 1.0 / 256.0;
        let f = Footprint::parallelogram(
            DVec2::new(0.4, 0.6),
            DVec2::new(40.0 * texel, 0.0),
            DVec2::new(0.0, texel),
        );
        let wrap = WrapMode::Repeat;
        for (max, probes) in [(16, 16u32), (4, 4)] {
            let s = aniso(&p, &f, max, wrap, wrap);
            assert_eq!(s.stats.cells_read, 8 * probes);
            let lambda = (40.0f64 / probes as f64).log2();
            assert!(
                (s.stats.level.unwrap() as f64 - (8.0 - lambda)).abs() < 1e-5,
                "{max}: {:?}",
                s.stats.level
            );
        }
    }

    /// The probes are the extension's: at i/(N + 1) − ½ of the major axis about the centre,
    /// equal weights (checked by recomputing the mean of the N trilinear probes).
    #[test]
    fn the_probes_are_the_extensions_positions_with_equal_weights() {
        let p = Pyramid::build(&crate::testing::random_texture(64, 64, 7));
        let wrap = WrapMode::ClampToEdge;
        let (major, minor) = (DVec2::new(0.05, 0.12), DVec2::new(-0.012, 0.005));
        // The major axis is the pixel's y axis here, so the probes run along it.
        let f = Footprint::parallelogram(DVec2::new(0.3, 0.45), minor, major);
        let s = aniso(&p, &f, 16, wrap, wrap);
        let (px, py) = (minor.length() * 64.0, major.length() * 64.0);
        let n = probe_count(py, px, 16);
        assert!(n > 2, "the test wants several probes: {n}");
        let lambda = (py / n as f64).log2();
        let mut sum = DVec4::ZERO;
        for i in 1..=n {
            let uv = f.centre_uv + major * (i as f64 / (n + 1) as f64 - 0.5);
            sum += trilinear_probe(&p, lambda, uv, wrap, wrap).0.as_dvec4();
        }
        assert_eq!(s.color, (sum / n as f64).as_vec4());
    }
}
