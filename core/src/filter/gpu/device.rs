//! The adapter and device the `gpu` filter samples on: found once per process, with the
//! reason when there is none.

use std::sync::{Arc, Mutex, OnceLock};

/// Set to any value, this makes the `gpu` filter unavailable as if no adapter existed (the
/// tests of the unavailable path use it; so can a user who wants the filter off).
pub const DISABLE_VAR: &str = "FOOTPRINT_GPU_DISABLE";

/// Set to `rgba16float`, this uploads the pyramid as half floats even where the adapter can
/// filter 32-bit floats (to measure what the half-float path costs in accuracy).
pub const FORMAT_VAR: &str = "FOOTPRINT_GPU_FORMAT";

/// Why the `gpu` filter cannot run here: no adapter, no device, or the filter switched off.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("the gpu filter is unavailable: {0}")]
pub struct GpuUnavailable(pub String);

/// The adapter wgpu found and the device and queue opened on it, with the texel format the
/// pyramid is uploaded in.
pub struct GpuDevice {
    /// What the adapter calls itself, with its backend and driver (e.g. `llvmpipe (LLVM
    /// 15.0.7, 256 bits) (Vulkan, llvmpipe, Mesa 23.2.1)`): what `--stats`, the PNG metadata
    /// and the viewer show.
    pub adapter_name: String,
    pub(crate) device: wgpu::Device,
    pub(crate) queue: wgpu::Queue,
    /// `Rgba32Float` where the adapter filters it (`FLOAT32_FILTERABLE`), else `Rgba16Float`.
    pub(crate) format: wgpu::TextureFormat,
    /// A validation or device error the error scopes did not catch, kept instead of wgpu's
    /// default handler, which panics.
    pub(crate) uncaptured: Arc<Mutex<Option<String>>>,
}

impl std::fmt::Debug for GpuDevice {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GpuDevice")
            .field("adapter_name", &self.adapter_name)
            .field("format", &self.format)
            .finish()
    }
}

impl GpuDevice {
    /// The texel format of the uploaded pyramids, as WGSL names it (`rgba32float` or
    /// `rgba16float`).
    pub fn format_name(&self) -> &'static str {
        match self.format {
            wgpu::TextureFormat::Rgba32Float => "rgba32float",
            _ => "rgba16float",
        }
    }

    /// The largest texture side the device takes: a pyramid whose finest level is wider
    /// cannot be uploaded.
    pub fn max_texture_side_px(&self) -> u32 {
        self.device.limits().max_texture_dimension_2d
    }
}

/// The process's GPU device, opened on first use (adapter discovery takes tens of
/// milliseconds on lavapipe), or why there is none. Never panics.
pub fn gpu_device() -> Result<&'static GpuDevice, GpuUnavailable> {
    static DEVICE: OnceLock<Result<GpuDevice, GpuUnavailable>> = OnceLock::new();
    // The variable is read on every call, so that a test can switch the filter off in a
    // process that opened the device already.
    if std::env::var_os(DISABLE_VAR).is_some() {
        return Err(GpuUnavailable(format!("{DISABLE_VAR} is set")));
    }
    DEVICE
        .get_or_init(|| {
            std::panic::catch_unwind(open).unwrap_or_else(|payload| {
                Err(GpuUnavailable(format!(
                    "wgpu panicked while opening the adapter: {}",
                    crate::texture::panic_message(payload.as_ref())
                )))
            })
        })
        .as_ref()
        .map_err(Clone::clone)
}

/// The adapter's name, or why the `gpu` filter is unavailable.
pub fn adapter_name() -> Result<String, GpuUnavailable> {
    gpu_device().map(|d| d.adapter_name.clone())
}

/// Finds an adapter among the backends `WGPU_BACKEND` allows (all by default) and opens a
/// device with its own limits and, where it has it, `FLOAT32_FILTERABLE`.
fn open() -> Result<GpuDevice, GpuUnavailable> {
    let instance =
        wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
    let adapter = block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
        power_preference: wgpu::PowerPreference::HighPerformance,
        ..Default::default()
    }))
    .map_err(|e| GpuUnavailable(format!("no wgpu adapter: {e}")))?;
    let info = adapter.get_info();
    let adapter_name = describe(&info);
    let float32 = adapter
        .features()
        .contains(wgpu::Features::FLOAT32_FILTERABLE)
        && std::env::var(FORMAT_VAR).as_deref() != Ok("rgba16float");
    let required_features = if float32 {
        wgpu::Features::FLOAT32_FILTERABLE
    } else {
        wgpu::Features::empty()
    };
    let (device, queue) = block_on(adapter.request_device(&wgpu::DeviceDescriptor {
        label: Some("footprint gpu filter"),
        required_features,
        required_limits: adapter.limits(),
        ..Default::default()
    }))
    .map_err(|e| GpuUnavailable(format!("{adapter_name}: no device: {e}")))?;
    let uncaptured = Arc::new(Mutex::new(None));
    let sink = Arc::clone(&uncaptured);
    device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
        let mut slot = sink.lock().unwrap_or_else(|p| p.into_inner());
        slot.get_or_insert_with(|| e.to_string());
    }));
    Ok(GpuDevice {
        adapter_name,
        device,
        queue,
        format: if float32 {
            wgpu::TextureFormat::Rgba32Float
        } else {
            wgpu::TextureFormat::Rgba16Float
        },
        uncaptured,
    })
}

/// The adapter's name with its backend and driver.
fn describe(info: &wgpu::AdapterInfo) -> String {
    let mut parts = vec![format!("{:?}", info.backend)];
    parts.extend(
        [&info.driver, &info.driver_info]
            .into_iter()
            .filter(|s| !s.is_empty())
            .cloned(),
    );
    format!("{} ({})", info.name, parts.join(", "))
}

/// Runs a future to its end on this thread: wgpu's native futures are ready at once or
/// after the driver's own work, so a loop of polls with a waker that does nothing is enough
/// (the same as the viewer tests' probe).
pub(crate) fn block_on<F: Future>(future: F) -> F::Output {
    let mut future = std::pin::pin!(future);
    let mut cx = std::task::Context::from_waker(std::task::Waker::noop());
    loop {
        if let std::task::Poll::Ready(out) = future.as_mut().poll(&mut cx) {
            return out;
        }
        std::thread::yield_now();
    }
}
