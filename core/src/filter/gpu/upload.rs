//! The project's own pyramid uploaded as a texture's mip chain: mip level m is pyramid level
//! N − m (N the finest), texel for texel, so that the GPU filters between the same area-exact
//! means the CPU filters read, not a mip chain of its own making.

use glam::Vec4;

use crate::filter::gpu::device::{GpuDevice, block_on};
use crate::texture::pyramid::Pyramid;

/// A pyramid on the device: one 2D texture with a mip level per pyramid level.
#[derive(Debug)]
pub(crate) struct UploadedPyramid {
    /// The texture itself, which only the readback of a level (a test) names: the view
    /// holds it for the pass.
    #[cfg_attr(not(test), allow(dead_code))]
    pub(crate) texture: wgpu::Texture,
    pub(crate) view: wgpu::TextureView,
    /// The pyramid's finest level N (mip 0 is 2^N × 2^N).
    #[cfg_attr(not(test), allow(dead_code))]
    pub(crate) finest_level: u32,
}

/// Uploads `pyramid` in the device's format (`rgba32float`, or `rgba16float` rounded to
/// nearest even).
pub(crate) fn upload(device: &GpuDevice, pyramid: &Pyramid) -> Result<UploadedPyramid, String> {
    let n = pyramid.finest_level();
    let side = 1u32 << n;
    if side > device.max_texture_side_px() {
        return Err(format!(
            "the texture's pyramid is {side} × {side} texels, more than the adapter's largest \
             texture side, {}",
            device.max_texture_side_px()
        ));
    }
    let scope = device
        .device
        .push_error_scope(wgpu::ErrorFilter::OutOfMemory);
    let texture = device.device.create_texture(&wgpu::TextureDescriptor {
        label: Some("footprint pyramid"),
        size: wgpu::Extent3d {
            width: side,
            height: side,
            depth_or_array_layers: 1,
        },
        mip_level_count: n + 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: device.format,
        usage: wgpu::TextureUsages::TEXTURE_BINDING
            | wgpu::TextureUsages::COPY_DST
            | wgpu::TextureUsages::COPY_SRC,
        view_formats: &[],
    });
    for mip in 0..=n {
        let level = n - mip;
        let level_side = 1u32 << level;
        let bytes = texel_bytes(device.format, pyramid.level(level));
        device.queue.write_texture(
            wgpu::TexelCopyTextureInfo {
                texture: &texture,
                mip_level: mip,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            &bytes,
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(level_side * bytes_per_texel(device.format)),
                rows_per_image: Some(level_side),
            },
            wgpu::Extent3d {
                width: level_side,
                height: level_side,
                depth_or_array_layers: 1,
            },
        );
    }
    if let Some(e) = block_on(scope.pop()) {
        return Err(format!("uploading the pyramid: {e}"));
    }
    let view = texture.create_view(&wgpu::TextureViewDescriptor::default());
    Ok(UploadedPyramid {
        texture,
        view,
        finest_level: n,
    })
}

/// Bytes per texel of the two formats used.
fn bytes_per_texel(format: wgpu::TextureFormat) -> u32 {
    match format {
        wgpu::TextureFormat::Rgba32Float => 16,
        _ => 8,
    }
}

/// One level's texels as the format's little-endian bytes.
fn texel_bytes(format: wgpu::TextureFormat, texels: &[Vec4]) -> Vec<u8> {
    let mut out = Vec::with_capacity(texels.len() * bytes_per_texel(format) as usize);
    for t in texels {
        for c in t.to_array() {
            match format {
                wgpu::TextureFormat::Rgba32Float => out.extend_from_slice(&c.to_le_bytes()),
                _ => out.extend_from_slice(&f16_bits(c).to_le_bytes()),
            }
        }
    }
    out
}

/// Reads mip level `mip` back from the device (for the test that the chain is the pyramid).
#[cfg(test)]
pub(crate) fn read_mip(
    device: &GpuDevice,
    uploaded: &UploadedPyramid,
    mip: u32,
) -> Result<Vec<Vec4>, String> {
    let side = 1u32 << (uploaded.finest_level - mip);
    let texel = bytes_per_texel(device.format);
    // Rows of a texture-to-buffer copy are padded to 256 bytes.
    let row_bytes = (side * texel).next_multiple_of(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT);
    let buffer = device.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("footprint mip readback"),
        size: row_bytes as u64 * side as u64,
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    let mut encoder = device
        .device
        .create_command_encoder(&wgpu::CommandEncoderDescriptor::default());
    encoder.copy_texture_to_buffer(
        wgpu::TexelCopyTextureInfo {
            texture: &uploaded.texture,
            mip_level: mip,
            origin: wgpu::Origin3d::ZERO,
            aspect: wgpu::TextureAspect::All,
        },
        wgpu::TexelCopyBufferInfo {
            buffer: &buffer,
            layout: wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(row_bytes),
                rows_per_image: Some(side),
            },
        },
        wgpu::Extent3d {
            width: side,
            height: side,
            depth_or_array_layers: 1,
        },
    );
    device.queue.submit([encoder.finish()]);
    let bytes = crate::filter::gpu::pass::map_and_read(device, &buffer)?;
    let mut out = Vec::with_capacity((side * side) as usize);
    for row in bytes.chunks_exact(row_bytes as usize) {
        for t in row[..(side * texel) as usize].chunks_exact(texel as usize) {
            let c: [f32; 4] = std::array::from_fn(|i| match texel {
                16 => f32::from_le_bytes(t[i * 4..i * 4 + 4].try_into().expect("4 bytes")),
                _ => f16_to_f32(u16::from_le_bytes(
                    t[i * 2..i * 2 + 2].try_into().expect("2 bytes"),
                )),
            });
            out.push(Vec4::from_array(c));
        }
    }
    Ok(out)
}

/// `x` as IEEE half-float bits, rounded to nearest even (overflow to infinity, NaN kept).
pub(crate) fn f16_bits(x: f32) -> u16 {
    let b = x.to_bits();
    let sign = ((b >> 16) & 0x8000) as u16;
    let exp = ((b >> 23) & 0xff) as i32;
    let man = b & 0x7f_ffff;
    if exp == 0xff {
        return sign | 0x7c00 | if man != 0 { 0x200 } else { 0 };
    }
    let e = exp - 127 + 15;
    if e >= 0x1f {
        return sign | 0x7c00;
    }
    let round = |kept: u32, rest: u32, half: u32| {
        if rest > half || (rest == half && kept & 1 == 1) {
            kept + 1
        } else {
            kept
        }
    };
    if e <= 0 {
        // A subnormal half: the implicit bit joins the mantissa, shifted to units of 2^-24.
        if e < -10 {
            return sign;
        }
        let m = man | 0x80_0000;
        let shift = (14 - e) as u32;
        let kept = m >> shift;
        let rest = m & ((1 << shift) - 1);
        return sign | round(kept, rest, 1 << (shift - 1)) as u16;
    }
    // A carry out of the mantissa moves into the exponent, which is the right rounding
    // (up to infinity at the top).
    let kept = ((e as u32) << 10) | (man >> 13);
    sign | round(kept, man & 0x1fff, 0x1000) as u16
}

/// The value of IEEE half-float bits `h`.
#[cfg(test)]
pub(crate) fn f16_to_f32(h: u16) -> f32 {
    let sign = if h & 0x8000 != 0 { -1.0f32 } else { 1.0 };
    let exp = ((h >> 10) & 0x1f) as i32;
    let man = (h & 0x3ff) as f32;
    match exp {
        0 => sign * man * (2.0f32).powi(-24),
        0x1f if man == 0.0 => sign * f32::INFINITY,
        0x1f => f32::NAN,
        _ => sign * (1.0 + man / 1024.0) * (2.0f32).powi(exp - 15),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every finite half converts back to its own bits, and a float between two halves goes
    /// to the nearer (the even one at the midpoint).
    #[test]
    fn half_floats_round_to_nearest_even() {
        for h in 0..=u16::MAX {
            let x = f16_to_f32(h);
            if x.is_finite() && !(x == 0.0 && h == 0x8000) {
                assert_eq!(f16_bits(x), h, "{h:#x} = {x}");
            }
        }
        assert_eq!(f16_bits(-0.0), 0x8000);
        assert_eq!(
            f16_bits(1.0 + 1.0 / 2048.0),
            f16_bits(1.0),
            "a tie goes to even"
        );
        assert_eq!(f16_bits(1.0 + 3.0 / 2048.0), f16_bits(1.0 + 2.0 / 1024.0));
        assert_eq!(f16_bits(1.0 + 1.1 / 2048.0), f16_bits(1.0 + 1.0 / 1024.0));
        assert_eq!(f16_bits(70000.0), 0x7c00);
        assert_eq!(f16_bits(1e-9), 0);
        assert!(f16_to_f32(f16_bits(f32::NAN)).is_nan());
        let mut rng = crate::testing::Lcg::new(3);
        for _ in 0..100_000 {
            let x = rng.next_f64() as f32;
            let got = f16_to_f32(f16_bits(x));
            let err = (got - x).abs();
            // No other half is nearer than the one chosen.
            let (below, above) = (
                f16_to_f32(f16_bits(x).saturating_sub(1)),
                f16_to_f32(f16_bits(x) + 1),
            );
            assert!(err <= (below - x).abs() && err <= (above - x).abs(), "{x}");
        }
    }

    /// The uploaded mip chain is the pyramid: every level read back equals the pyramid's
    /// level (to the bit in rgba32float, to the half's rounding in rgba16float).
    #[test]
    fn the_uploaded_mip_chain_is_the_pyramid() {
        let Some(device) =
            crate::filter::gpu::tests::device_or_skip("the_uploaded_mip_chain_is_the_pyramid")
        else {
            return;
        };
        let pyramid = Pyramid::build(&crate::testing::random_texture(37, 20, 5));
        let uploaded = upload(device, &pyramid).unwrap();
        let n = pyramid.finest_level();
        for mip in 0..=n {
            let back = read_mip(device, &uploaded, mip).unwrap();
            let level = pyramid.level(n - mip);
            assert_eq!(back.len(), level.len());
            for (got, want) in back.iter().zip(level) {
                let want = match device.format {
                    wgpu::TextureFormat::Rgba32Float => *want,
                    _ => Vec4::from_array(want.to_array().map(|c| f16_to_f32(f16_bits(c)))),
                };
                assert_eq!(
                    got.to_array().map(f32::to_bits),
                    want.to_array().map(f32::to_bits)
                );
            }
        }
    }
}
