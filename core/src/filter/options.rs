//! The options of the footprint filters (`--k`, `--fragments`, `--reconstruction`,
//! `--pixel-filter`, `--reference-samples`) and the Gaussian pixel kernel's constants.

use crate::footprint::fragments::FragmentMode;
use crate::footprint::lod::LodChoice;
/// The default number of reference samples per pixel axis (16 × 16 = 256 rays per pixel).
pub const DEFAULT_REFERENCE_SAMPLES_PER_AXIS: u32 = 16;
/// How the texels between their centres are reconstructed before the pixel's box filter
/// (`quadtree`, `sat`).
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "kebab-case")]
pub enum Reconstruction {
    /// The paper's: the level-k texture is piecewise constant (each cell its colour), and
    /// the box integral over the footprint is exact for it. Magnified texels show as crisp
    /// squares.
    Nearest,
    /// As the `bilinear` and `reference` filters see the texture. With `--fragments exact`
    /// at k = N, exactly ([`crate::integrate::exact::integrate_quad_bilinear`]) for a fixed k
    /// and, under the automatic one, for footprints narrower than
    /// [`crate::footprint::lod::EXACT_TEXELS_MAX_MINOR`] texels; on coarser levels, on level N
    /// for wider footprints under the automatic k,
    /// and for the cover modes, the quad (or each axis of the cut, from L to
    /// √(L² + texel²)) is widened to the moments of the exact kernel, the box convolved
    /// with a one-texel box ([`crate::footprint::fragments::widen_quad_to_texel`],
    /// [`crate::footprint::fragments::widen_to_texel`]), so a vanishing footprint returns the bilinear
    /// value and a large one its plain box.
    #[default]
    Bilinear,
}

impl Reconstruction {
    /// Every choice, in menu order.
    pub const ALL: &'static [Reconstruction] = &[Reconstruction::Bilinear, Reconstruction::Nearest];

    /// The command-line name.
    pub fn name(self) -> &'static str {
        match self {
            Reconstruction::Nearest => "nearest",
            Reconstruction::Bilinear => "bilinear",
        }
    }

    /// Parses a name as written by [`Reconstruction::name`].
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.iter().copied().find(|r| r.name() == name)
    }
}

/// The pixel's own filter kernel in screen space (`--pixel-filter`).
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "kebab-case")]
pub enum PixelFilter {
    /// The paper's: the pixel's own square, weight 1.
    #[default]
    Box,
    /// A Gaussian, σ = [`GAUSS_SIGMA_PX`], truncated to the square of half-width
    /// [`GAUSS_RADIUS_PX`] (3 × 3 pixels): for `quadtree` and `sat` as the weighted sum of
    /// the nested squares [`GAUSS_SQUARES`], each its own footprint integrated exactly on
    /// the k of the pixel's own footprint (the squares' own widths would put the outer ones
    /// on coarser levels, which blurred: −1.2 to −3 dB, docs/benchmarks.md), `auto` with
    /// [`crate::footprint::lod::DEFAULT_GAUSS_LOD_BIAS`]; for `reference` as Gaussian-weighted samples
    /// over the support.
    Gauss,
}

impl PixelFilter {
    /// Every choice, in menu order.
    pub const ALL: &'static [PixelFilter] = &[PixelFilter::Box, PixelFilter::Gauss];

    /// The command-line name.
    pub fn name(self) -> &'static str {
        match self {
            PixelFilter::Box => "box",
            PixelFilter::Gauss => "gauss",
        }
    }

    /// Parses a name as written by [`PixelFilter::name`].
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.iter().copied().find(|p| p.name() == name)
    }
}
/// σ of the Gaussian pixel filter, in pixels.
pub const GAUSS_SIGMA_PX: f64 = 0.5;

/// Half-width of the Gaussian pixel filter's square support, in pixels.
pub const GAUSS_RADIUS_PX: f64 = 1.5;

/// The nested screen-space squares (half-width in pixels, weight) whose weighted sum of
/// unit-mass boxes approximates the truncated Gaussian. Fitted by least squares over
/// [−1.5, 1.5]² (half-widths searched, weights solved with Σ w = 1 and w ≥ 0): relative L2
/// error 0.255 (on a 300² grid, checked by a test; one box of the best size: ≈ 0.53, two
/// squares: ≈ 0.34, on a coarser grid). A sum of squares cannot
/// be round, so the residual is mostly the corners; what it buys is the smooth spectrum
/// (no box side lobes) at three exact integrals per pixel.
pub const GAUSS_SQUARES: [(f64, f64); 3] = [(0.437, 0.186), (0.710, 0.366), (1.082, 0.448)];

/// Options shared by the footprint filters (`--k`, `--fragments`, reference samples).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FilterOptions {
    /// How the final level k is chosen (`quadtree`, `sat`).
    pub lod: LodChoice,
    /// How the footprint is cut into fragments (`quadtree`, `sat`).
    pub fragments: FragmentMode,
    /// Reference samples per pixel axis (`reference`), at least 1.
    pub reference_samples_per_axis: u32,
    /// Texel reconstruction under the box (`quadtree`, `sat`).
    pub reconstruction: Reconstruction,
    /// The pixel kernel (`quadtree`, `sat`, `reference`; batch lookups of a given footprint
    /// ignore it).
    pub pixel_filter: PixelFilter,
    /// The largest anisotropy the `aniso` filter follows (`TEXTURE_MAX_ANISOTROPY_EXT`),
    /// one of [`ANISO_MAX_ANISOTROPY_CHOICES`]; beyond it the level is
    /// raised instead (the grazing blur). Absent from older saved options: the default.
    #[serde(default = "default_max_anisotropy")]
    pub max_anisotropy: u32,
}

/// [`DEFAULT_ANISO_MAX_ANISOTROPY`], for serde.
fn default_max_anisotropy() -> u32 {
    DEFAULT_ANISO_MAX_ANISOTROPY
}

impl Default for FilterOptions {
    fn default() -> Self {
        Self {
            lod: LodChoice::default(),
            fragments: FragmentMode::default(),
            reference_samples_per_axis: DEFAULT_REFERENCE_SAMPLES_PER_AXIS,
            reconstruction: Reconstruction::default(),
            pixel_filter: PixelFilter::default(),
            max_anisotropy: default_max_anisotropy(),
        }
    }
}

/// The maximum anisotropies the `aniso` filter accepts (`TEXTURE_MAX_ANISOTROPY_EXT`), in
/// menu order: the rates real samplers offer. They stand beside the option rather than in
/// `aniso`, so that the options import no filter family (ARCHITECTURE.md, Layers).
pub const ANISO_MAX_ANISOTROPY_CHOICES: [u32; 5] = [1, 2, 4, 8, 16];

/// The default maximum anisotropy of the `aniso` filter: 16, the largest the common
/// desktop implementations support and what games set at "16× AF".
pub const DEFAULT_ANISO_MAX_ANISOTROPY: u32 = 16;

/// A `--max-anisotropy` value that is not one of [`ANISO_MAX_ANISOTROPY_CHOICES`].
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("max anisotropy {0:?} is not one of 1, 2, 4, 8 or 16 (the rates samplers offer)")]
pub struct MaxAnisotropyError(pub String);

/// Parses a maximum anisotropy (`--max-anisotropy`): one of
/// [`ANISO_MAX_ANISOTROPY_CHOICES`], written as a whole number.
pub fn parse_max_anisotropy(text: &str) -> Result<u32, MaxAnisotropyError> {
    text.trim()
        .parse::<u32>()
        .ok()
        .filter(|n| ANISO_MAX_ANISOTROPY_CHOICES.contains(n))
        .ok_or_else(|| MaxAnisotropyError(text.to_owned()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_the_sampler_rates_parse_as_a_max_anisotropy() {
        for n in ANISO_MAX_ANISOTROPY_CHOICES {
            assert_eq!(parse_max_anisotropy(&n.to_string()), Ok(n));
        }
        for bad in ["0", "3", "32", "-1", "x", "", "16.0"] {
            let e = parse_max_anisotropy(bad).unwrap_err().to_string();
            assert!(e.contains("1, 2, 4, 8 or 16"), "{bad}: {e}");
        }
    }
}
