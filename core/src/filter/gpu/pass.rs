//! The compute pass: a batch of (uv, ∂uv/∂x, ∂uv/∂y) queries sampled with
//! `textureSampleGrad` on an uploaded pyramid, the results read back.

use std::sync::OnceLock;

use glam::Vec4;

use crate::filter::gpu::device::{GpuDevice, block_on};
use crate::filter::gpu::upload::UploadedPyramid;
use crate::texture::wrap::WrapMode;

/// The largest anisotropy clamp of a sampler (the WebGPU specification's), and the `aniso`
/// model's default maximum: the `gpu` filter takes
/// [`FilterOptions::max_anisotropy`](crate::filter::FilterOptions::max_anisotropy) clamped to
/// it, so that the two compare at the same clamp.
pub const GPU_ANISOTROPY_CLAMP: u16 = 16;

/// Invocations per query: its 2 × 2 quad twice, so that a query fills a SIMD vector of 8
/// lanes (lavapipe's, 256 bits) alone (sample.wgsl, and the module doc of [`crate::filter::gpu`]).
const INVOCATIONS_PER_QUERY: usize = 8;

/// Queries per dispatch: 4 MiB of queries and 2 MiB of results, within every adapter's
/// storage-buffer binding limit (128 MiB by default), and 16,384 workgroups of 64
/// invocations, within the dispatch limit of 65,535 per dimension.
const CHUNK_QUERIES: usize = 1 << 17;

/// One lookup: the uv, and its derivatives along the pixel's x and y (the footprint's two
/// axes, [`crate::footprint::Footprint::axes_uv`]), in unit texture coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GpuQuery {
    /// Texture coordinates (glTF's: u right, v down, (0, 0) the image's top-left).
    pub uv: [f32; 2],
    /// ∂uv/∂x.
    pub ddx: [f32; 2],
    /// ∂uv/∂y.
    pub ddy: [f32; 2],
}

/// The pipeline and its bind group layout, built once per device.
struct SamplePass {
    layout: wgpu::BindGroupLayout,
    pipeline: wgpu::ComputePipeline,
}

fn sample_pass(device: &GpuDevice) -> Result<&'static SamplePass, String> {
    static PASS: OnceLock<Result<SamplePass, String>> = OnceLock::new();
    PASS.get_or_init(|| build_pass(device))
        .as_ref()
        .map_err(Clone::clone)
}

fn build_pass(device: &GpuDevice) -> Result<SamplePass, String> {
    let d = &device.device;
    let scope = d.push_error_scope(wgpu::ErrorFilter::Validation);
    let module = d.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("footprint gpu filter"),
        source: wgpu::ShaderSource::Wgsl(include_str!("sample.wgsl").into()),
    });
    let storage = |read_only| wgpu::BindingType::Buffer {
        ty: wgpu::BufferBindingType::Storage { read_only },
        has_dynamic_offset: false,
        min_binding_size: None,
    };
    let entry = |binding, ty| wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty,
        count: None,
    };
    let layout = d.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("footprint gpu filter"),
        entries: &[
            entry(
                0,
                wgpu::BindingType::Texture {
                    sample_type: wgpu::TextureSampleType::Float { filterable: true },
                    view_dimension: wgpu::TextureViewDimension::D2,
                    multisampled: false,
                },
            ),
            entry(
                1,
                wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
            ),
            entry(2, storage(true)),
            entry(3, storage(false)),
        ],
    });
    let pipeline_layout = d.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some("footprint gpu filter"),
        bind_group_layouts: &[Some(&layout)],
        immediate_size: 0,
    });
    let pipeline = d.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some("footprint gpu filter"),
        layout: Some(&pipeline_layout),
        module: &module,
        entry_point: Some("main"),
        compilation_options: Default::default(),
        cache: None,
    });
    if let Some(e) = block_on(scope.pop()) {
        return Err(format!("building the sampling pass: {e}"));
    }
    Ok(SamplePass { layout, pipeline })
}

/// The sampler's address mode for a glTF wrap mode.
fn address_mode(wrap: WrapMode) -> wgpu::AddressMode {
    match wrap {
        WrapMode::Repeat => wgpu::AddressMode::Repeat,
        WrapMode::MirroredRepeat => wgpu::AddressMode::MirrorRepeat,
        WrapMode::ClampToEdge => wgpu::AddressMode::ClampToEdge,
    }
}

/// Samples `pyramid` at every query with `textureSampleGrad`, linear magnification,
/// minification and mip filtering, the wraps given and anisotropy clamp
/// `max_anisotropy` (1 to [`GPU_ANISOTROPY_CLAMP`]); linear premultiplied colours, one per
/// query.
pub(crate) fn sample_grad(
    device: &GpuDevice,
    pyramid: &UploadedPyramid,
    (wrap_u, wrap_v): (WrapMode, WrapMode),
    max_anisotropy: u32,
    queries: &[GpuQuery],
) -> Result<Vec<Vec4>, String> {
    let pass = sample_pass(device)?;
    let d = &device.device;
    let sampler = d.create_sampler(&wgpu::SamplerDescriptor {
        label: Some("footprint gpu filter"),
        address_mode_u: address_mode(wrap_u),
        address_mode_v: address_mode(wrap_v),
        mag_filter: wgpu::FilterMode::Linear,
        min_filter: wgpu::FilterMode::Linear,
        mipmap_filter: wgpu::MipmapFilterMode::Linear,
        anisotropy_clamp: max_anisotropy.clamp(1, GPU_ANISOTROPY_CLAMP as u32) as u16,
        ..Default::default()
    });
    let mut out = Vec::with_capacity(queries.len());
    for chunk in queries.chunks(CHUNK_QUERIES) {
        out.extend(sample_chunk(device, pass, pyramid, &sampler, chunk)?);
    }
    Ok(out)
}

fn sample_chunk(
    device: &GpuDevice,
    pass: &SamplePass,
    pyramid: &UploadedPyramid,
    sampler: &wgpu::Sampler,
    queries: &[GpuQuery],
) -> Result<Vec<Vec4>, String> {
    use wgpu::util::DeviceExt as _;
    if queries.is_empty() {
        return Ok(Vec::new());
    }
    let d = &device.device;
    let scope = d.push_error_scope(wgpu::ErrorFilter::Validation);
    let mut bytes = Vec::with_capacity(queries.len() * 32);
    for q in queries {
        for x in [q.uv, q.ddx, q.ddy, [0.0; 2]].into_iter().flatten() {
            bytes.extend_from_slice(&x.to_le_bytes());
        }
    }
    let query_buffer = d.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("footprint gpu queries"),
        contents: &bytes,
        usage: wgpu::BufferUsages::STORAGE,
    });
    let result_bytes = queries.len() as u64 * 16;
    let results = d.create_buffer(&wgpu::BufferDescriptor {
        label: Some("footprint gpu results"),
        size: result_bytes,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
        mapped_at_creation: false,
    });
    let readback = d.create_buffer(&wgpu::BufferDescriptor {
        label: Some("footprint gpu readback"),
        size: result_bytes,
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    let bind_group = d.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("footprint gpu filter"),
        layout: &pass.layout,
        entries: &[
            wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::TextureView(&pyramid.view),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: wgpu::BindingResource::Sampler(sampler),
            },
            wgpu::BindGroupEntry {
                binding: 2,
                resource: query_buffer.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 3,
                resource: results.as_entire_binding(),
            },
        ],
    });
    let mut encoder = d.create_command_encoder(&wgpu::CommandEncoderDescriptor::default());
    {
        let mut cpass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor::default());
        cpass.set_pipeline(&pass.pipeline);
        cpass.set_bind_group(0, &bind_group, &[]);
        // Eight invocations per query (sample.wgsl: a quad per query, twice).
        let invocations = queries.len() * INVOCATIONS_PER_QUERY;
        cpass.dispatch_workgroups(invocations.div_ceil(64) as u32, 1, 1);
    }
    encoder.copy_buffer_to_buffer(&results, 0, &readback, 0, result_bytes);
    device.queue.submit([encoder.finish()]);
    if let Some(e) = block_on(scope.pop()) {
        return Err(format!("the sampling pass: {e}"));
    }
    let bytes = map_and_read(device, &readback)?;
    Ok(bytes
        .chunks_exact(16)
        .map(|t| {
            Vec4::from_array(std::array::from_fn(|i| {
                f32::from_le_bytes(t[i * 4..i * 4 + 4].try_into().expect("4 bytes"))
            }))
        })
        .collect())
}

/// Waits for the queue, maps `buffer` and copies its bytes out.
pub(crate) fn map_and_read(device: &GpuDevice, buffer: &wgpu::Buffer) -> Result<Vec<u8>, String> {
    let (send, receive) = std::sync::mpsc::channel();
    buffer.map_async(wgpu::MapMode::Read, .., move |r| {
        let _ = send.send(r);
    });
    device
        .device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| format!("waiting for the device: {e}"))?;
    receive
        .recv()
        .map_err(|e| format!("the readback was dropped: {e}"))?
        .map_err(|e| format!("mapping the readback: {e}"))?;
    if let Some(e) = device
        .uncaptured
        .lock()
        .unwrap_or_else(|p| p.into_inner())
        .take()
    {
        return Err(e);
    }
    let bytes = buffer
        .get_mapped_range(..)
        .map_err(|e| format!("reading the readback: {e}"))?
        .to_vec();
    buffer.unmap();
    Ok(bytes)
}
