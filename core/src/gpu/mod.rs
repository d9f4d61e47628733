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
mod experiment {
    use super::*;
    use crate::filter::PreparedTexture;
    use crate::footprint::Footprint;
    use crate::texture::wrap::WrapMode;
    use glam::DVec2;
    use std::sync::Arc;

    #[test]
    fn probe_lavapipe() {
        let Some(_) = tests::device_or_skip("probe") else { return };
        let tex = Arc::new(crate::testing::random_texture(4, 4, 1));
        let p = PreparedTexture::new(Arc::clone(&tex));
        let w = WrapMode::Repeat;
        let mut fps = Vec::new();
        for i in 0..8 {
            let c = DVec2::new((i % 4) as f64 / 4.0 + 0.125, 0.125 + (i / 4) as f64 / 4.0);
            fps.push(Footprint::parallelogram(c, DVec2::ZERO, DVec2::ZERO));
        }
        for clamp in [1, 16] {
            let got = sample_footprints(&p, &fps, (w, w), clamp).unwrap();
            for (f, g) in fps.iter().zip(&got) {
                let want = tex.nearest(f.centre_uv, w, w);
                eprintln!("clamp {clamp} {:?} got {:?} want {:?}", f.centre_uv, g.color, want);
            }
            let one: Vec<_> = fps.iter().map(|f| sample_footprint(&p, f, (w, w), clamp).unwrap().color).collect();
            eprintln!("one by one: {one:?}");
        }
    }
}
