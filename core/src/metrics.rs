//! Image comparisons and per-pixel statistics as pictures: PSNR, difference images and the
//! heat maps of the footprint filters' statistics (`--aov`).
//!
//! PSNR is computed on the 8-bit sRGB values people look at (straight alpha, RGB only),
//! peak 255: PSNR = 10·log₁₀(255² / MSE). FLIP is NVIDIA's ꟻLIP (LDR), through the `nv-flip`
//! crate, at its default 67 pixels per degree; 0 means identical, higher is worse.

use crate::render::{FilterStats, Framebuffer, PixelHit};

/// A per-pixel filter statistic drawn as a heat map.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Aov {
    /// The final level k.
    K,
    /// The number of fragments.
    Fragments,
    /// Cells (or texels) read, on a log scale.
    Cells,
    /// Pyramid cells read on one level (`cells:L`), on a log scale.
    CellsOnLevel(u8),
}

/// A `--aov` value that is not `k`, `fragments`, `cells` or `cells:L` (L a pyramid level).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error(
    "aov {0:?} is not k, fragments, cells, or cells:L with a level L from 0 to {max}",
    max = crate::quadtree::MAX_LEVEL
)]
pub struct AovError(pub String);

impl Aov {
    /// The statistics without a parameter, in menu order (`cells:L` comes per level).
    pub const ALL: &'static [Aov] = &[Aov::K, Aov::Fragments, Aov::Cells];

    /// The command-line name (`k`, `fragments`, `cells`, `cells:L`).
    pub fn name(self) -> String {
        match self {
            Aov::K => "k".to_owned(),
            Aov::Fragments => "fragments".to_owned(),
            Aov::Cells => "cells".to_owned(),
            Aov::CellsOnLevel(level) => format!("cells:{level}"),
        }
    }

    /// Parses a name as written by [`Aov::name`].
    pub fn parse(name: &str) -> Result<Self, AovError> {
        let err = || AovError(name.to_owned());
        match name {
            "k" => Ok(Aov::K),
            "fragments" => Ok(Aov::Fragments),
            "cells" => Ok(Aov::Cells),
            _ => {
                let level: u8 = name
                    .strip_prefix("cells:")
                    .ok_or_else(err)?
                    .parse()
                    .map_err(|_| err())?;
                if (level as u32) <= crate::quadtree::MAX_LEVEL {
                    Ok(Aov::CellsOnLevel(level))
                } else {
                    Err(err())
                }
            }
        }
    }

    /// [`Aov::parse`] as an option.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::parse(name).ok()
    }

    /// Whether the heat map is of log₂(1 + count).
    fn is_log(self) -> bool {
        matches!(self, Aov::Cells | Aov::CellsOnLevel(_))
    }

    /// The statistic's value for one pixel (log₂(1 + cells) for the cell counts).
    pub fn value(self, stats: &FilterStats) -> f64 {
        match self {
            Aov::K => stats.k as f64,
            Aov::Fragments => stats.fragments as f64,
            Aov::Cells => (1.0 + stats.cells_read as f64).log2(),
            Aov::CellsOnLevel(level) => (1.0 + stats.cells_by_level.on(level as u32) as f64).log2(),
        }
    }
}

/// A heat map of one statistic: pixels that hit geometry are coloured from dark blue (the
/// image's smallest value) through green to yellow (its largest); misses are black. Returns
/// the image and the (min, max) of the values mapped (before the log for cells: the raw
/// counts), so a legend can be printed.
pub fn heat_map(fb: &Framebuffer, aov: Aov) -> (image::RgbaImage, (f64, f64)) {
    let values: Vec<Option<f64>> = fb
        .hits()
        .iter()
        .zip(fb.stats())
        .map(|(h, s): (&PixelHit, &FilterStats)| h.is_hit().then(|| aov.value(s)))
        .collect();
    let (lo, hi) = values
        .iter()
        .flatten()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        });
    let span = if hi > lo { hi - lo } else { 1.0 };
    let mut img = image::RgbaImage::new(fb.width_px(), fb.height_px());
    for (p, v) in img.pixels_mut().zip(&values) {
        *p = match v {
            Some(v) => {
                let c = ramp(((v - lo) / span) as f32);
                image::Rgba([c[0], c[1], c[2], 255])
            }
            None => image::Rgba([0, 0, 0, 255]),
        };
    }
    let raw = |v: f64| if aov.is_log() { v.exp2() - 1.0 } else { v };
    let range = if lo <= hi {
        (raw(lo), raw(hi))
    } else {
        (0.0, 0.0)
    };
    (img, range)
}

/// A viridis-like ramp through five stops, t in [0, 1].
fn ramp(t: f32) -> [u8; 3] {
    const STOPS: [[f32; 3]; 5] = [
        [68.0, 1.0, 84.0],
        [59.0, 82.0, 139.0],
        [33.0, 145.0, 140.0],
        [94.0, 201.0, 98.0],
        [253.0, 231.0, 37.0],
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    } * 4.0;
    let i = (t.floor() as usize).min(3);
    let f = t - i as f32;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    [0, 1, 2].map(|c| (a[c] + (b[c] - a[c]) * f).round() as u8)
}

/// Mean squared error over the RGB channels of two equally sized 8-bit images, in 8-bit
/// units squared; `None` when the sizes differ.
pub fn mse_rgb8(a: &image::RgbaImage, b: &image::RgbaImage) -> Option<f64> {
    if a.dimensions() != b.dimensions() {
        return None;
    }
    let mut sum = 0.0;
    for (p, q) in a.pixels().zip(b.pixels()) {
        for c in 0..3 {
            let d = p[c] as f64 - q[c] as f64;
            sum += d * d;
        }
    }
    let n = (a.width() as f64 * a.height() as f64 * 3.0).max(1.0);
    Some(sum / n)
}

/// PSNR in dB of `a` against `b` (8-bit RGB, peak 255); infinite for identical images,
/// `None` when the sizes differ.
pub fn psnr_rgb8(a: &image::RgbaImage, b: &image::RgbaImage) -> Option<f64> {
    let mse = mse_rgb8(a, b)?;
    Some(if mse == 0.0 {
        f64::INFINITY
    } else {
        10.0 * (255.0 * 255.0 / mse).log10()
    })
}

/// The absolute difference per RGB channel, scaled by `gain` (clamped), opaque.
pub fn difference_image(
    a: &image::RgbaImage,
    b: &image::RgbaImage,
    gain: f32,
) -> Option<image::RgbaImage> {
    if a.dimensions() != b.dimensions() {
        return None;
    }
    let mut out = image::RgbaImage::new(a.width(), a.height());
    for ((o, p), q) in out.pixels_mut().zip(a.pixels()).zip(b.pixels()) {
        let d = |c: usize| ((p[c] as f32 - q[c] as f32).abs() * gain).min(255.0) as u8;
        *o = image::Rgba([d(0), d(1), d(2), 255]);
    }
    Some(out)
}

/// The result of a FLIP comparison.
#[derive(Clone, Debug)]
pub struct Flip {
    /// Mean FLIP error over the image, in [0, 1] (0 = indistinguishable).
    pub mean: f64,
    /// The per-pixel error through the magma colour map, the usual FLIP picture.
    pub error_map: image::RgbaImage,
}

/// LDR FLIP of `test` against `reference` (8-bit sRGB RGB; alpha ignored); `None` when the
/// sizes differ.
pub fn flip_rgb8(test: &image::RgbaImage, reference: &image::RgbaImage) -> Option<Flip> {
    if test.dimensions() != reference.dimensions() {
        return None;
    }
    let (w, h) = test.dimensions();
    let rgb = |img: &image::RgbaImage| -> Vec<u8> {
        img.pixels().flat_map(|p| [p[0], p[1], p[2]]).collect()
    };
    let reference_img = nv_flip::FlipImageRgb8::with_data(w, h, &rgb(reference));
    let test_img = nv_flip::FlipImageRgb8::with_data(w, h, &rgb(test));
    let errors = nv_flip::flip(reference_img, test_img, nv_flip::DEFAULT_PIXELS_PER_DEGREE);
    let mean = nv_flip::FlipPool::from_image(&errors).mean() as f64;
    let magma = errors.apply_color_lut(&nv_flip::magma_lut()).to_vec();
    let error_map = image::RgbaImage::from_fn(w, h, |x, y| {
        let i = (y as usize * w as usize + x as usize) * 3;
        image::Rgba([magma[i], magma[i + 1], magma[i + 2], 255])
    });
    Some(Flip { mean, error_map })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flip_is_zero_for_identical_images_and_grows_with_the_error() {
        let a = image::RgbaImage::from_fn(32, 32, |x, y| {
            let v = if (x / 4 + y / 4) % 2 == 0 { 40 } else { 200 };
            image::Rgba([v, v, v, 255])
        });
        let same = flip_rgb8(&a, &a).unwrap();
        assert!(same.mean < 1e-6, "{}", same.mean);
        let mut b = a.clone();
        for p in b.pixels_mut().take(512) {
            p[0] = 255 - p[0];
        }
        let mut c = a.clone();
        for p in c.pixels_mut() {
            p[0] = 255 - p[0];
        }
        let small = flip_rgb8(&b, &a).unwrap().mean;
        let large = flip_rgb8(&c, &a).unwrap().mean;
        assert!(
            0.0 < small && small < large && large <= 1.0,
            "{small} {large}"
        );
        assert_eq!(same.error_map.dimensions(), (32, 32));
        assert!(flip_rgb8(&a, &image::RgbaImage::new(3, 3)).is_none());
    }

    #[test]
    fn psnr_of_a_known_error() {
        let a = image::RgbaImage::from_pixel(4, 4, image::Rgba([100, 100, 100, 255]));
        let mut b = a.clone();
        assert_eq!(psnr_rgb8(&a, &b), Some(f64::INFINITY));
        // Every channel off by 5: MSE = 25, PSNR = 10·log₁₀(65025 / 25) = 34.15 dB.
        for p in b.pixels_mut() {
            *p = image::Rgba([105, 95, 105, 0]);
        }
        let psnr = psnr_rgb8(&a, &b).unwrap();
        assert!((psnr - 34.151).abs() < 1e-3, "{psnr}");
        assert_eq!(psnr_rgb8(&a, &image::RgbaImage::new(3, 4)), None);
        let d = difference_image(&a, &b, 10.0).unwrap();
        assert_eq!(d.get_pixel(0, 0).0, [50, 50, 50, 255]);
    }

    #[test]
    fn heat_map_spans_the_ramp_and_blacks_out_misses() {
        assert_eq!(ramp(0.0), [68, 1, 84]);
        assert_eq!(ramp(1.0), [253, 231, 37]);
        assert_eq!(ramp(f32::NAN), [68, 1, 84]);
        assert_eq!(Aov::from_name("cells"), Some(Aov::Cells));
        let s = FilterStats {
            k: 3.0,
            fragments: 4,
            cells_read: 7,
            cells_by_level: crate::render::LevelCells::single(5, 3),
        };
        assert_eq!(Aov::Cells.value(&s), 3.0);
        assert_eq!(Aov::CellsOnLevel(5).value(&s), 2.0);
        assert_eq!(Aov::CellsOnLevel(4).value(&s), 0.0);
    }

    #[test]
    fn aov_names_round_trip_and_bad_levels_are_refused() {
        for a in [
            Aov::K,
            Aov::Fragments,
            Aov::Cells,
            Aov::CellsOnLevel(0),
            Aov::CellsOnLevel(13),
        ] {
            assert_eq!(Aov::parse(&a.name()), Ok(a));
        }
        for bad in ["cells:14", "cells:", "cells:-1", "cell", "K"] {
            assert!(Aov::parse(bad).is_err(), "{bad}");
        }
    }
}
