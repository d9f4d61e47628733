//! [`GpuFilter`]: the `gpu` filter as the renderer runs it, a batch filter
//! ([`BatchFilter`]) whose pass is one `textureSampleGrad` dispatch per texture.

use std::collections::HashMap;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, RwLock, Weak};

use glam::{DVec2, Vec4};

use crate::filter::gpu::device::{GpuDevice, gpu_device};
use crate::filter::gpu::pass::{GpuQuery, sample_grad};
use crate::filter::gpu::upload::{UploadedPyramid, upload};
use crate::filter::interface::{
    BatchFilter, FilterSample, FilterStats, SampleRequest, TextureFilter, request_footprint,
};
use crate::filter::options::FilterOptions;
use crate::filter::prepared::{PreparedTexture, PyramidCache};
use crate::footprint::Footprint;
use crate::texture::wrap::WrapMode;

/// The filter's name, which the registry (`FilterKind::Gpu`) gives it.
pub(crate) const NAME: &str = "gpu";

/// What identifies a sample within a pass: the texture (its address, held alive by the
/// recorded request) and the sample's region (origin and side, as bits). Every sample of a
/// pass has a region of its own.
type SampleKey = (usize, [u32; 3]);

/// A recorded request: its key, what it is checked against when read, and the query.
struct Recorded {
    key: SampleKey,
    texture: Arc<crate::texture::Texture>,
    wraps: (WrapMode, WrapMode),
    uv_bits: [u64; 2],
    query: GpuQuery,
}

/// A computed sample: the uv it was computed for (a request with the same key and another
/// uv, from another job of the same filter, is computed on its own) and the colour.
#[derive(Clone, Copy)]
struct Answer {
    uv_bits: [u64; 2],
    color: Vec4,
}

/// The `gpu` filter: the adapter's own anisotropic sampler ([`crate::filter::gpu`]) on the
/// project's pyramid. Its samples report no level and no cells: what the sampler read is
/// not observable.
pub struct GpuFilter {
    /// The sampler's anisotropy clamp, [`FilterOptions::max_anisotropy`].
    max_anisotropy: u32,
    cache: Arc<PyramidCache>,
    uploads: Mutex<Vec<(Weak<PreparedTexture>, Arc<UploadedPyramid>)>>,
    recorded: Mutex<Vec<Recorded>>,
    answers: RwLock<HashMap<SampleKey, Answer>>,
    /// Requests answered on their own because no batch held them.
    alone: AtomicU64,
}

impl std::fmt::Debug for GpuFilter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GpuFilter").finish_non_exhaustive()
    }
}

impl GpuFilter {
    /// A `gpu` filter reading its pyramids from `cache`, with `options`' anisotropy clamp
    /// (the only option it reads).
    pub fn new(options: &FilterOptions, cache: Arc<PyramidCache>) -> Self {
        Self {
            max_anisotropy: options.max_anisotropy,
            cache,
            uploads: Mutex::new(Vec::new()),
            recorded: Mutex::new(Vec::new()),
            answers: RwLock::new(HashMap::new()),
            alone: AtomicU64::new(0),
        }
    }

    /// How many requests this filter answered on their own, with a dispatch each, because
    /// no batch had recorded them (the inspector's; a render's passes record all of theirs,
    /// so a render adds none).
    pub fn samples_computed_alone(&self) -> u64 {
        self.alone.load(Ordering::Relaxed)
    }

    /// The pyramid of `prepared` on the device, uploaded on first use.
    fn uploaded(
        &self,
        device: &GpuDevice,
        prepared: &Arc<PreparedTexture>,
    ) -> Result<Arc<UploadedPyramid>, String> {
        let mut uploads = self.uploads.lock().unwrap_or_else(|p| p.into_inner());
        uploads.retain(|(w, _)| w.strong_count() > 0);
        let known = uploads
            .iter()
            .find(|(w, _)| std::ptr::eq(w.as_ptr(), Arc::as_ptr(prepared)));
        if let Some((_, u)) = known {
            return Ok(Arc::clone(u));
        }
        let u = Arc::new(upload(device, prepared.pyramid())?);
        uploads.push((Arc::downgrade(prepared), Arc::clone(&u)));
        Ok(u)
    }

    /// One request computed on its own (a request no batch recorded).
    fn sample_alone(&self, r: &SampleRequest<'_>) -> Result<Vec4, String> {
        let device = gpu_device().map_err(|e| e.to_string())?;
        let prepared = self.cache.get(&r.scene.textures[r.binding.texture]);
        let uploaded = self.uploaded(device, &prepared)?;
        let query = query(&request_footprint(r), r.binding.wrap_u, r.binding.wrap_v);
        let wraps = (r.binding.wrap_u, r.binding.wrap_v);
        let out = sample_grad(device, &uploaded, wraps, self.max_anisotropy, &[query])?;
        Ok(out[0])
    }
}

/// The sample's key and its uv's bits.
fn key_of(r: &SampleRequest<'_>) -> (SampleKey, [u64; 2]) {
    let texture = Arc::as_ptr(&r.scene.textures[r.binding.texture]) as usize;
    let region = [
        r.region_origin_px.x.to_bits(),
        r.region_origin_px.y.to_bits(),
        r.region_side_px.to_bits(),
    ];
    ((texture, region), [r.uv.x.to_bits(), r.uv.y.to_bits()])
}

/// The query for footprint `f`: its centre and its two axes (the derivatives the `aniso`
/// model takes, [`Footprint::axes_uv`]). The centre is first moved by whole periods of a
/// repeating wrap towards [0, 1) (two periods for a mirrored one, whose period is 2), in f64,
/// so that f32 keeps its precision on planes whose uv runs far from the origin.
pub fn query(f: &Footprint, wrap_u: WrapMode, wrap_v: WrapMode) -> GpuQuery {
    let f = f.finite_or_point();
    let (ddx, ddy) = f.axes_uv();
    let reduce = |x: f64, wrap: WrapMode| match wrap {
        WrapMode::Repeat => x - x.floor(),
        WrapMode::MirroredRepeat => x - 2.0 * (x * 0.5).floor(),
        WrapMode::ClampToEdge => x,
    };
    let uv = DVec2::new(reduce(f.centre_uv.x, wrap_u), reduce(f.centre_uv.y, wrap_v));
    GpuQuery {
        uv: uv.as_vec2().to_array(),
        ddx: ddx.as_vec2().to_array(),
        ddy: ddy.as_vec2().to_array(),
    }
}

/// The statistics a `gpu` sample reports: none (the sampler's reads are not observable).
fn gpu_sample(color: Vec4) -> FilterSample {
    FilterSample {
        color,
        stats: FilterStats::default(),
    }
}

/// A footprint sampled on its own (the registry's single-footprint form: the inspector), on
/// a fresh upload of `prepared`'s pyramid, with anisotropy clamp `max_anisotropy`.
pub fn sample_footprint(
    prepared: &PreparedTexture,
    footprint: &Footprint,
    (wrap_u, wrap_v): (WrapMode, WrapMode),
    max_anisotropy: u32,
) -> Result<FilterSample, String> {
    let footprints = std::slice::from_ref(footprint);
    sample_footprints(prepared, footprints, (wrap_u, wrap_v), max_anisotropy)
        .map(|mut v| v.remove(0))
}

/// Footprints on one texture sampled in one dispatch (`lookup`'s rows), with anisotropy
/// clamp `max_anisotropy`.
pub fn sample_footprints(
    prepared: &PreparedTexture,
    footprints: &[Footprint],
    (wrap_u, wrap_v): (WrapMode, WrapMode),
    max_anisotropy: u32,
) -> Result<Vec<FilterSample>, String> {
    let device = gpu_device().map_err(|e| e.to_string())?;
    let uploaded = upload(device, prepared.pyramid())?;
    let queries: Vec<GpuQuery> = footprints
        .iter()
        .map(|f| query(f, wrap_u, wrap_v))
        .collect();
    let colors = sample_grad(
        device,
        &uploaded,
        (wrap_u, wrap_v),
        max_anisotropy,
        &queries,
    )?;
    Ok(colors.into_iter().map(gpu_sample).collect())
}

impl TextureFilter for GpuFilter {
    fn name(&self) -> &str {
        NAME
    }

    fn identity(&self) -> Option<String> {
        // The same adapter gives the same sample for the same request.
        let adapter = gpu_device().ok()?.adapter_name.clone();
        Some(format!("{NAME}:{}:{adapter}", self.max_anisotropy))
    }

    fn sample(&self, r: &SampleRequest<'_>) -> FilterSample {
        let (key, uv_bits) = key_of(r);
        let answer = (self.answers.read().unwrap_or_else(|p| p.into_inner()))
            .get(&key)
            .copied();
        if let Some(a) = answer.filter(|a| a.uv_bits == uv_bits) {
            return gpu_sample(a.color);
        }
        self.alone.fetch_add(1, Ordering::Relaxed);
        // Where the device fails here (it answered the batch just before, so it was lost
        // since), the sample is NaN rather than a colour that looks like an answer.
        gpu_sample(self.sample_alone(r).unwrap_or(Vec4::NAN))
    }

    fn batch(&self) -> Option<&dyn BatchFilter> {
        Some(self)
    }
}

impl BatchFilter for GpuFilter {
    fn record(&self, r: &SampleRequest<'_>) {
        let (key, uv_bits) = key_of(r);
        let (wrap_u, wrap_v) = (r.binding.wrap_u, r.binding.wrap_v);
        let recorded = Recorded {
            key,
            texture: Arc::clone(&r.scene.textures[r.binding.texture]),
            wraps: (wrap_u, wrap_v),
            uv_bits,
            query: query(&request_footprint(r), wrap_u, wrap_v),
        };
        (self.recorded.lock().unwrap_or_else(|p| p.into_inner())).push(recorded);
    }

    fn run(&self) -> Result<(), String> {
        let mut recorded =
            std::mem::take(&mut *self.recorded.lock().unwrap_or_else(|p| p.into_inner()));
        // In the order of the pixels (row by row; the bits of non-negative floats sort as
        // the floats), not of the tiles' threads: a sampler may read other queries' lanes
        // (lavapipe's anisotropic path does, module doc), and a render must not depend on
        // which tile finished first.
        recorded.sort_unstable_by_key(|r| (r.key.0, r.key.1[1], r.key.1[0], r.key.1[2]));
        let device = gpu_device().map_err(|e| e.to_string())?;
        // One dispatch per texture and wrap pair.
        let mut groups: HashMap<(usize, (WrapMode, WrapMode)), Vec<&Recorded>> = HashMap::new();
        for r in &recorded {
            groups.entry((r.key.0, r.wraps)).or_default().push(r);
        }
        let mut answers = HashMap::with_capacity(recorded.len());
        for (&(_, (wrap_u, wrap_v)), group) in &groups {
            let prepared = self.cache.get(&group[0].texture);
            let uploaded = self.uploaded(device, &prepared)?;
            let queries: Vec<GpuQuery> = group.iter().map(|r| r.query).collect();
            let wraps = (wrap_u, wrap_v);
            let colors = sample_grad(device, &uploaded, wraps, self.max_anisotropy, &queries)?;
            for (r, color) in group.iter().zip(colors) {
                answers.insert(
                    r.key,
                    Answer {
                        uv_bits: r.uv_bits,
                        color,
                    },
                );
            }
        }
        *self.answers.write().unwrap_or_else(|p| p.into_inner()) = answers;
        Ok(())
    }
}
