//! The `gpu` filter: the real anisotropic sampler of the adapter wgpu finds (Mesa's
//! lavapipe on a machine without a GPU, the GPU's own hardware where there is one), beside
//! the `aniso` filter, which models what the specification of that sampler says.
//!
//! For every sample of a pass the filter takes the footprint's centre and its two axes (the
//! same derivatives `aniso` takes, [`crate::footprint::Footprint::axes_uv`]) and samples the
//! texture with `textureSampleGrad` in a compute pass (`sample.wgsl`): a sampler with the
//! glTF sampler's wrap modes, linear magnification, minification and mip filtering (the
//! scene keeps no glTF filter modes, and anisotropic filtering requires all three linear)
//! and `anisotropy_clamp` 16, on the project's own area-exact pyramid uploaded as the mip
//! chain (mip m is pyramid level N − m, `upload.rs`). Colour stays linear and
//! premultiplied: the texture is `rgba32float` where the adapter filters it
//! (`FLOAT32_FILTERABLE`, which lavapipe has), else `rgba16float` (relative error ≤ 2⁻¹¹
//! per texel, before the sampler's own rounding).
//!
//! # Where lavapipe differs from the specification's model, as measured
//!
//! On Mesa 22.3.6's lavapipe (llvmpipe, LLVM 15.0.6, 256-bit vectors):
//!
//! - At anisotropy clamp 1 the sampler is the `trilinear` model (isotropic λ = log₂ P_max,
//!   linear between the two levels): over 4,000 random footprints the mean per-channel
//!   error is 0.0010–0.0014 and the largest 0.021–0.027 by wrap (its λ and weights are
//!   rounded), so the upload, the uv convention and the wraps agree with the CPU's.
//! - At clamp 16 it is not the extension's model (`aniso`): mean error 0.038, largest 0.27
//!   on the same footprints; 23–28 dB against `aniso` on the built-ins at 640 × 360
//!   (docs/benchmarks.md, "`gpu`: lavapipe's sampler beside the `aniso` model").
//! - Its anisotropic path does not read the explicit gradients alone: it also takes the
//!   finite differences of the coordinates across the 2 × 2 quad of invocations, and
//!   shares work across its 8-lane vector. One query per invocation blurred the image
//!   (12.9–21.3 dB against `aniso`) and made a sample depend on its neighbours in the batch
//!   (a render changed from run to run). Each query therefore runs on eight invocations,
//!   its own quad twice (`sample.wgsl`), and a query's answer is the same alone or in a
//!   batch, bit for bit.
//! - Half floats (`FOOTPRINT_GPU_FORMAT=rgba16float`, [`FORMAT_VAR`]) cost 70–72 dB against
//!   the `rgba32float` render (8-bit PNGs, checker and room at 320 × 180).
//!
//! The renderer cannot call the GPU per pixel: the filter is a
//! [`crate::filter::BatchFilter`], and a job records every request of a pass before the
//! pass, runs one dispatch per texture, and shades the pass from the answers.
//!
//! The files: `device.rs` finds the adapter (once per process, with the reason where there
//! is none: [`GpuUnavailable`]), `upload.rs` uploads the pyramid, `pass.rs` runs the
//! dispatch, `filter.rs` is the filter.

mod device;
mod filter;
mod pass;
mod upload;

pub use device::{DISABLE_VAR, FORMAT_VAR, GpuDevice, GpuUnavailable, adapter_name, gpu_device};
pub(crate) use filter::NAME;
pub use filter::{GpuFilter, query, sample_footprint, sample_footprints};
pub use pass::{GPU_ANISOTROPY_CLAMP, GpuQuery};

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// The device, or `None` after a `skipped:` line (a panic where CI is set).
    pub(crate) fn device_or_skip(test_name: &str) -> Option<&'static GpuDevice> {
        match gpu_device() {
            Ok(d) => Some(d),
            Err(e) => {
                crate::testing::skip_unless_ci(
                    test_name,
                    "no wgpu adapter (install mesa-vulkan-drivers)",
                    &e.to_string(),
                );
                None
            }
        }
    }
}

#[cfg(test)]
mod model_tests {
    use std::sync::Arc;

    use glam::{DVec2, Vec4};

    use super::*;
    use crate::filter::PreparedTexture;
    use crate::filter::aniso::aniso;
    use crate::filter::mip::trilinear;
    use crate::footprint::Footprint;
    use crate::texture::wrap::WrapMode;

    /// Random parallelograms over a 64 × 64 texture: centres anywhere (outside [0, 1) too),
    /// axes from a tenth of a texel to 40 texels, at any angle and ratio.
    fn footprints(count: usize, seed: u64) -> Vec<Footprint> {
        let mut rng = crate::testing::Lcg::new(seed);
        let texel = 1.0 / 64.0;
        (0..count)
            .map(|_| {
                let centre = DVec2::new(rng.next_f64() * 3.0 - 1.0, rng.next_f64() * 3.0 - 1.0);
                let angle = rng.next_f64() * std::f64::consts::TAU;
                let long = texel * 0.1 * 400f64.powf(rng.next_f64());
                let short = long / 16f64.powf(rng.next_f64());
                let (s, c) = angle.sin_cos();
                Footprint::parallelogram(centre, DVec2::new(c, s) * long, DVec2::new(-s, c) * short)
            })
            .collect()
    }

    fn max_abs(a: Vec4, b: Vec4) -> f32 {
        (a - b).abs().max_element()
    }

    /// At anisotropy clamp 1 the adapter's sampler is the `trilinear` model (the spec's
    /// isotropic λ = log₂ P_max, linear between levels), within the sampler's own rounding
    /// of λ and of its weights. Measured on lavapipe over 4,000 footprints: mean error
    /// 0.0010–0.0014, largest 0.021–0.027 by wrap; asserted: mean under 0.005, largest
    /// under 0.05.
    #[test]
    fn at_clamp_one_the_sampler_is_the_trilinear_model() {
        let Some(_) = tests::device_or_skip("at_clamp_one_the_sampler_is_the_trilinear_model")
        else {
            return;
        };
        let prepared = PreparedTexture::new(Arc::new(crate::testing::random_texture(64, 64, 9)));
        let fps = footprints(4000, 21);
        for wrap in [
            WrapMode::Repeat,
            WrapMode::MirroredRepeat,
            WrapMode::ClampToEdge,
        ] {
            let got = sample_footprints(&prepared, &fps, (wrap, wrap), 1).unwrap();
            let errors: Vec<f32> = fps
                .iter()
                .zip(&got)
                .map(|(f, g)| max_abs(g.color, trilinear(prepared.pyramid(), f, wrap, wrap).color))
                .collect();
            let mean = errors.iter().sum::<f32>() / errors.len() as f32;
            let worst = errors.iter().copied().fold(0.0f32, f32::max);
            eprintln!("clamp 1, {wrap:?}: |gpu - trilinear| mean {mean}, largest {worst}");
            assert!(
                mean < 0.005 && worst < 0.05,
                "{wrap:?}: mean {mean}, largest {worst}"
            );
        }
    }

    /// At clamp 16 the sampler is compared with the `aniso` model: printed, and bounded
    /// only loosely (mean error under 0.05 on values in [0, 1]), because lavapipe's
    /// anisotropic path is not the extension's model (module doc, as measured). A query's
    /// answer does not depend on the batch it is in: alone it is the same, bit for bit.
    #[test]
    fn at_clamp_sixteen_the_sampler_is_near_the_aniso_model_and_each_query_stands_alone() {
        let Some(_) = tests::device_or_skip("at_clamp_sixteen_the_sampler_is_near_the_aniso_model")
        else {
            return;
        };
        let prepared = PreparedTexture::new(Arc::new(crate::testing::random_texture(64, 64, 9)));
        let fps = footprints(2000, 22);
        let wrap = WrapMode::Repeat;
        let got = sample_footprints(&prepared, &fps, (wrap, wrap), 16).unwrap();
        let errors: Vec<f32> = fps
            .iter()
            .zip(&got)
            .map(|(f, g)| max_abs(g.color, aniso(prepared.pyramid(), f, 16, wrap, wrap).color))
            .collect();
        let mean = errors.iter().sum::<f32>() / errors.len() as f32;
        let worst = errors.iter().copied().fold(0.0f32, f32::max);
        eprintln!("clamp 16: |gpu - aniso| mean {mean}, largest {worst}");
        assert!(mean < 0.05, "{mean}");
        for (f, g) in fps.iter().zip(&got).step_by(97) {
            let alone = sample_footprint(&prepared, f, (wrap, wrap), 16).unwrap();
            assert_eq!(
                alone.color.to_array().map(f32::to_bits),
                g.color.to_array().map(f32::to_bits)
            );
        }
    }
}
