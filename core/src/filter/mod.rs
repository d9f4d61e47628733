//! The footprint filters: every one takes the same [`Footprint`] (the pixel's quad in uv).
//!
//! - `quadtree` (this project's method): by default (`--fragments exact`) the exact integral
//!   of the level-k texture over the quad itself ([`crate::integrate::exact`]: per level-k row whole
//!   inner cells, walked by the paper's method where they form large blocks, and boundary
//!   cells by their exact overlap); with the other modes the quad is cut into fragments
//!   ([`crate::footprint::fragments`]), each fragment's weighted colour is the paper's exact walk over
//!   the level-k texture ([`crate::integrate`](mod@crate::integrate)); k chosen per pixel
//!   ([`crate::footprint::lod`]); the colour is Σ weighted / Σ area.
//! - `sat`: the same fragments and k, integrated with a summed-area table of level k: an
//!   independent exactness cross-check (and the classic constant-time baseline).
//! - `trilinear`: GPU-style: level of detail from the footprint's longer axis, bilinear on
//!   the two nearest pyramid levels, blended.
//! - `ewa`: pbrt-v4's elliptical weighted average: a Gaussian over the ellipse of the two
//!   footprint axes (the shorter grown to at most [`EWA_MAX_ANISOTROPY`]), on the two levels
//!   around the shorter axis's level, blended.
//! - `reference`: n × n stratified samples over the pixel, each bilinear on the full-resolution
//!   texture. In the renderer every sample is its own ray (so the ground truth knows nothing
//!   of footprints); for a bare footprint (batch lookups) the samples are spread over the quad
//!   with area weights.
//! - `closed-form`: the exact box integral over the quad itself, analytic for checkerboards,
//!   else by clipping small footprints against the texels, else the quadtree at k = N
//!   ([`crate::filter::closed_form`]).
//!
//! A footprint of zero area (a point, e.g. from a degenerate triangle) is a point lookup in
//! every filter: the footprint methods take the level-N texel that holds it (the limit of the
//! box integral as the box shrinks), trilinear and EWA do bilinear on level N.
//!
//! Pyramids (and summed-area tables) are built once per texture and shared by all threads,
//! see [`PyramidCache`].

pub mod closed_form;

use std::cell::RefCell;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, OnceLock, RwLock};

use glam::{DVec2, DVec4, Vec2, Vec4};

use crate::fastmath::{ceil_f, floor_f};
use crate::footprint::fragments::{FragmentMode, cut, widen_quad_to_texel, widen_to_texel};
use crate::footprint::lod::LodChoice;
use crate::footprint::{Footprint, clamp_anisotropy};
use crate::integrate::exact::integrate_quad;
use crate::integrate::sat::Sat;
use crate::integrate::{Integral, Rect, Trace, integrate, integrate_thin};
use crate::render::{FilterSample, FilterStats, LevelCells, SampleRequest, TextureFilter};
use crate::texture::Texture;
use crate::texture::pyramid::Pyramid;
use crate::texture::wrap::{PeriodRounding, WrapMode};

/// pbrt-v4's default maximum anisotropy for EWA.
pub const EWA_MAX_ANISOTROPY: f64 = 8.0;

/// The default number of reference samples per pixel axis (16 × 16 = 256 rays per pixel).
pub const DEFAULT_REFERENCE_SAMPLES_PER_AXIS: u32 = 16;

/// Summed-area tables are built for levels up to this (a level-12 table of f64 RGBA takes
/// 512 MiB); deeper requests use this level.
pub const SAT_MAX_LEVEL: u32 = 12;

/// The footprint filters (the point filters `nearest` and `bilinear` live in
/// [`crate::render::PointFilter`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// The paper's walk over fragments of the footprint.
    Quadtree,
    /// Summed-area table over the same fragments.
    Sat,
    /// GPU-style trilinear mipmapping.
    Trilinear,
    /// pbrt-v4's EWA.
    Ewa,
    /// Stratified supersampling with bilinear lookups on the full-resolution texture.
    Reference,
    /// The closed-form box integral over the footprint quad: analytic for checkerboards,
    /// exact clipping for small footprints on other textures, else the quadtree at k = N
    /// ([`crate::filter::closed_form`]).
    ClosedForm,
}

impl Method {
    /// The command-line name.
    pub fn name(self) -> &'static str {
        match self {
            Method::Quadtree => "quadtree",
            Method::Sat => "sat",
            Method::Trilinear => "trilinear",
            Method::Ewa => "ewa",
            Method::Reference => "reference",
            Method::ClosedForm => "closed-form",
        }
    }
}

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
    /// at k = N, exactly ([`crate::integrate::exact::integrate_quad_bilinear`]); on coarser levels,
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
}

impl Default for FilterOptions {
    fn default() -> Self {
        Self {
            lod: LodChoice::default(),
            fragments: FragmentMode::default(),
            reference_samples_per_axis: DEFAULT_REFERENCE_SAMPLES_PER_AXIS,
            reconstruction: Reconstruction::default(),
            pixel_filter: PixelFilter::default(),
        }
    }
}

/// A texture with its pyramid and (lazily) its summed-area tables and its structure for the
/// closed form.
#[derive(Debug)]
pub struct PreparedTexture {
    texture: Arc<Texture>,
    pyramid: Pyramid,
    sats: Vec<OnceLock<Sat>>,
    structure: OnceLock<crate::filter::closed_form::TextureStructure>,
}

impl PreparedTexture {
    /// Builds the pyramid of `texture` (the tables come on first use).
    pub fn new(texture: Arc<Texture>) -> Self {
        let pyramid = Pyramid::build(&texture);
        let sats = (0..=pyramid.finest_level().min(SAT_MAX_LEVEL))
            .map(|_| OnceLock::new())
            .collect();
        Self {
            texture,
            pyramid,
            sats,
            structure: OnceLock::new(),
        }
    }

    /// The full-resolution texture.
    pub fn texture(&self) -> &Texture {
        &self.texture
    }

    /// Its full quadtree.
    pub fn pyramid(&self) -> &Pyramid {
        &self.pyramid
    }

    /// The summed-area table of `level` (clamped to [`SAT_MAX_LEVEL`]), built on first use.
    pub fn sat(&self, level: u32) -> &Sat {
        let level = level.min(self.sats.len() as u32 - 1);
        self.sats[level as usize].get_or_init(|| Sat::new(&self.pyramid, level))
    }

    /// The uniform level and checkerboard of the texels ([`crate::filter::closed_form::analyze`]),
    /// found on first use.
    pub fn structure(&self) -> &crate::filter::closed_form::TextureStructure {
        self.structure
            .get_or_init(|| crate::filter::closed_form::analyze(&self.pyramid))
    }
}

type CacheEntry = (Arc<Texture>, Arc<OnceLock<Arc<PreparedTexture>>>);

/// Pyramids per texture, each built once (by the first thread that needs it, the others
/// wait for it) and shared. Keyed by the texture's `Arc` (the cache holds a clone, so the
/// address cannot be reused by another texture while the entry lives).
///
/// Dropping the cache frees its pyramids once no caller holds one.
#[derive(Debug)]
pub struct PyramidCache {
    id: u64,
    entries: RwLock<Vec<CacheEntry>>,
}

impl Default for PyramidCache {
    fn default() -> Self {
        static NEXT_ID: AtomicU64 = AtomicU64::new(1);
        Self {
            id: NEXT_ID.fetch_add(1, Ordering::Relaxed),
            entries: RwLock::new(Vec::new()),
        }
    }
}

/// Bumped whenever a [`PyramidCache`] is dropped: threads then forget their shortcuts.
static DROPPED_CACHES: AtomicU64 = AtomicU64::new(0);

/// A thread's shortcuts to the prepared textures it used last.
#[derive(Default)]
struct Recent {
    /// [`DROPPED_CACHES`] when `entries` was last checked.
    epoch: u64,
    /// (cache id, prepared texture).
    entries: Vec<(u64, Arc<PreparedTexture>)>,
}

thread_local! {
    /// The last few prepared textures this thread used, per cache: the hot path then takes
    /// no lock and touches no shared reference count (an `Arc` clone per sample, from both
    /// cores, bounced the count's cache line between them). Strong references, so they are
    /// dropped when any cache is dropped (see [`DROPPED_CACHES`]) at this thread's next
    /// lookup, or with the thread.
    static RECENT: RefCell<Recent> = RefCell::new(Recent::default());
    /// A reusable fragment buffer.
    static FRAGMENTS: RefCell<Vec<Rect>> = const { RefCell::new(Vec::new()) };
}

const RECENT_CAPACITY: usize = 8;

impl Drop for PyramidCache {
    fn drop(&mut self) {
        DROPPED_CACHES.fetch_add(1, Ordering::Release);
    }
}

impl PyramidCache {
    /// The prepared texture for `texture`, building it on first use.
    pub fn get(&self, texture: &Arc<Texture>) -> Arc<PreparedTexture> {
        self.with(texture, Arc::clone)
    }

    /// Calls `f` with the prepared texture for `texture` (built on first use), without
    /// cloning an `Arc` when this thread used it recently. `f` must not call `with` again
    /// (the thread's shortcut list is borrowed while it runs).
    pub fn with<R>(&self, texture: &Arc<Texture>, f: impl FnOnce(&Arc<PreparedTexture>) -> R) -> R {
        RECENT.with_borrow_mut(|recent| {
            let epoch = DROPPED_CACHES.load(Ordering::Acquire);
            if recent.epoch != epoch {
                recent.entries.clear();
                recent.epoch = epoch;
            }
            let hit = recent
                .entries
                .iter()
                .position(|(id, p)| *id == self.id && Arc::ptr_eq(&p.texture, texture));
            let index = match hit {
                Some(i) => i,
                None => {
                    let slot = self.slot(texture);
                    let prepared = Arc::clone(
                        slot.get_or_init(|| Arc::new(PreparedTexture::new(Arc::clone(texture)))),
                    );
                    if recent.entries.len() >= RECENT_CAPACITY {
                        recent.entries.remove(0);
                    }
                    recent.entries.push((self.id, prepared));
                    recent.entries.len() - 1
                }
            };
            f(&recent.entries[index].1)
        })
    }

    fn slot(&self, texture: &Arc<Texture>) -> Arc<OnceLock<Arc<PreparedTexture>>> {
        let find = |entries: &Vec<CacheEntry>| {
            entries
                .iter()
                .find(|(t, _)| Arc::ptr_eq(t, texture))
                .map(|(_, s)| Arc::clone(s))
        };
        if let Some(s) = find(&self.entries.read().unwrap_or_else(|e| e.into_inner())) {
            return s;
        }
        let mut entries = self.entries.write().unwrap_or_else(|e| e.into_inner());
        if let Some(s) = find(&entries) {
            return s;
        }
        let s = Arc::new(OnceLock::new());
        entries.push((Arc::clone(texture), Arc::clone(&s)));
        s
    }
}

/// One fragment's contribution, for the inspector.
#[derive(Clone, Debug)]
pub struct FragmentDetail {
    /// The fragment as integrated: under the bilinear reconstruction the cut's rectangle
    /// widened by one texel's variance ([`widen_to_texel`]); in the exact mode the
    /// bounding box of the footprint quad.
    pub rect: Rect,
    /// The fragment as the cut made it, before any widening (equal to `rect` under the
    /// nearest reconstruction and in the exact mode).
    pub cut_rect: Rect,
    /// The exact mode's polygon as integrated on level k ([`exact_integrated_quad`]): the
    /// footprint quad, or that quad widened; `None` for cover fragments and for the exact
    /// bilinear integral on the texels, which weights the texels under the quad itself.
    pub integrated_quad: Option<[DVec2; 4]>,
    /// Its integral on level k.
    pub integral: Integral,
    /// What the walk read.
    pub trace: Trace,
}

/// A footprint filter with its options and its pyramid cache.
#[derive(Debug)]
pub struct FootprintFilter {
    method: Method,
    options: FilterOptions,
    cache: Arc<PyramidCache>,
}

impl FootprintFilter {
    /// A filter of `method` with `options`.
    pub fn new(method: Method, options: FilterOptions) -> Self {
        Self::with_cache(method, options, Arc::new(PyramidCache::default()))
    }

    /// A filter of `method` with `options` that reads its pyramids from `cache`: the viewer
    /// builds a new filter for every change of k or kernel, and sharing the cache keeps each
    /// texture's pyramid built once per scene.
    pub fn with_cache(method: Method, options: FilterOptions, cache: Arc<PyramidCache>) -> Self {
        Self {
            method,
            options,
            cache,
        }
    }

    /// The method.
    pub fn method(&self) -> Method {
        self.method
    }

    /// The options.
    pub fn options(&self) -> &FilterOptions {
        &self.options
    }

    /// The pyramid cache (shared by every call of this filter).
    pub fn cache(&self) -> &PyramidCache {
        &self.cache
    }

    /// Filters `prepared` over `footprint`. For [`Method::Reference`] this is the
    /// footprint form (area-weighted stratified samples over the quad); the renderer's
    /// reference traces rays instead (see [`TextureFilter::sample`]).
    pub fn filter_footprint(
        &self,
        prepared: &PreparedTexture,
        footprint: &Footprint,
        wrap_u: WrapMode,
        wrap_v: WrapMode,
    ) -> FilterSample {
        self.filter_footprint_on(prepared, footprint, wrap_u, wrap_v, None)
    }

    /// [`FootprintFilter::filter_footprint`] with the final level given (`quadtree`, `sat`;
    /// `None`: chosen from this footprint by the options' [`LodChoice`]). The Gaussian
    /// kernel's squares take the level of the pixel's own footprint this way.
    pub fn filter_footprint_on(
        &self,
        prepared: &PreparedTexture,
        footprint: &Footprint,
        wrap_u: WrapMode,
        wrap_v: WrapMode,
        k: Option<u32>,
    ) -> FilterSample {
        let footprint = finite_footprint(footprint);
        match self.method {
            Method::Quadtree | Method::Sat => {
                let filter = FragmentFilter {
                    method: self.method,
                    options: &self.options,
                };
                FRAGMENTS.with_borrow_mut(|buf| {
                    filter.fragments_filter(prepared, &footprint, wrap_u, wrap_v, k, buf)
                })
            }
            Method::Trilinear => trilinear(prepared.pyramid(), &footprint, wrap_u, wrap_v),
            Method::Ewa => ewa(prepared.pyramid(), &footprint, wrap_u, wrap_v),
            Method::Reference => reference_over_quad(
                prepared.texture(),
                &footprint,
                self.options.reference_samples_per_axis,
                wrap_u,
                wrap_v,
            ),
            Method::ClosedForm => crate::filter::closed_form::filter(
                prepared,
                &footprint,
                &self.options,
                wrap_u,
                wrap_v,
            ),
        }
    }

    /// The quadtree filter with the walk's trace per fragment, for the inspector; the colour
    /// Σ weighted / Σ area equals [`FootprintFilter::filter_footprint`]'s for
    /// [`Method::Quadtree`] up to rounding (the filter first moves the quad by whole
    /// periods; the fragments here keep the footprint's own coordinates).
    pub fn quadtree_details(
        &self,
        prepared: &PreparedTexture,
        footprint: &Footprint,
        wrap_u: WrapMode,
        wrap_v: WrapMode,
    ) -> (u32, Vec<FragmentDetail>) {
        let pyramid = prepared.pyramid();
        let k = self.options.lod.choose(footprint, pyramid.finest_level());
        if self.options.fragments == FragmentMode::Exact && footprint.area_uv() > 0.0 {
            // One detail: the quad's bounding box, with the trace of the exact integral
            // (inner runs and walked rectangles as whole strips, boundary cells as partial
            // cells with their overlap areas), the same code path as the filter.
            let mut trace = Trace::default();
            let (rec, uv) = (self.options.reconstruction, &footprint.uv);
            if let Some(q) = exact_quad_integral(pyramid, uv, k, rec, wrap_u, wrap_v, &mut trace) {
                let bounds = crate::geometry::bounding_box(uv);
                let detail = FragmentDetail {
                    rect: bounds,
                    cut_rect: bounds,
                    integrated_quad: exact_integrated_quad(uv, k, pyramid.finest_level(), rec),
                    integral: Integral {
                        weighted: q.weighted,
                        area: q.area,
                        cells_read: q.cells_read,
                        separation_level: 0,
                        case: crate::integrate::Case::General,
                        pieces: trace.pieces.len() as u32,
                    },
                    trace,
                };
                return (k, vec![detail]);
            }
        }
        let mut rects = Vec::new();
        if footprint.area_uv() > 0.0 {
            cut(&footprint.uv, self.options.fragments, k, &mut rects);
        }
        let cut_rects = rects.clone();
        if self.options.reconstruction == Reconstruction::Bilinear {
            widen_to_texel(&mut rects, 1.0 / (1u64 << pyramid.finest_level()) as f64);
        }
        let details = rects
            .into_iter()
            .zip(cut_rects)
            .filter_map(|(rect, cut_rect)| {
                let mut trace = Trace::default();
                let integral = integrate(pyramid, rect, k, wrap_u, wrap_v, &mut trace).ok()?;
                Some(FragmentDetail {
                    rect,
                    cut_rect,
                    integrated_quad: None,
                    integral,
                    trace,
                })
            })
            .collect();
        (k, details)
    }
}

/// The fragment filters (`quadtree`, `sat`) of one method and its options, borrowed: what a
/// [`FootprintFilter`] of those runs, and what the closed form falls back to without building
/// a filter (whose pyramid cache, dropped after one pixel, would make every thread forget
/// its cached shortcuts).
struct FragmentFilter<'a> {
    method: Method,
    options: &'a FilterOptions,
}

impl FragmentFilter<'_> {
    /// [`FragmentMode::Exact`]: the quad (widened for the bilinear reconstruction) integrated
    /// exactly on level k; `None` when [`integrate_quad`] refuses it (not convex, too many
    /// rows), and the caller cuts it into cell slabs instead.
    fn exact_quad(
        &self,
        pyramid: &Pyramid,
        quad: &[DVec2; 4],
        k: u32,
        wrap_u: WrapMode,
        wrap_v: WrapMode,
    ) -> Option<FilterSample> {
        let mut by_level = LevelCells::default();
        let q = exact_quad_integral(
            pyramid,
            quad,
            k,
            self.options.reconstruction,
            wrap_u,
            wrap_v,
            &mut CountStrips(&mut by_level),
        )?;
        // Every partial read is on level k (boundary cells, and the walk's partial frame);
        // only whole strips can be on other levels, and those were counted as they came.
        let on_other_levels = by_level.total();
        by_level.add(k, q.cells_read.saturating_sub(on_other_levels));
        // A quad of denormal area (a uv triangle of 1e-33-sized corners, found by fuzzing)
        // passes `positive` but its ratio overflows: such a quad is a point, and the cut's
        // point lookup answers it.
        let color = (q.weighted / q.area).as_vec4();
        if !positive(q.area) || !color.is_finite() {
            return None;
        }
        Some(FilterSample {
            color,
            // The inspector's pieces: inner runs and rectangles, and boundary cells.
            stats: FilterStats::integrated(
                k as f32,
                q.inner_pieces + q.boundary_cells,
                q.cells_read,
                by_level,
            ),
        })
    }

    #[allow(clippy::too_many_arguments)]
    fn fragments_filter(
        &self,
        prepared: &PreparedTexture,
        footprint: &Footprint,
        wrap_u: WrapMode,
        wrap_v: WrapMode,
        k: Option<u32>,
        buf: &mut Vec<Rect>,
    ) -> FilterSample {
        let pyramid = prepared.pyramid();
        let finest = pyramid.finest_level();
        if footprint.area_uv() <= 0.0 {
            return zero_area_lookup(
                pyramid,
                footprint.centre_uv,
                self.options.reconstruction,
                wrap_u,
                wrap_v,
            );
        }
        let mut k = k.unwrap_or_else(|| self.options.lod.choose(footprint, finest));
        if self.method == Method::Sat {
            k = k.min(SAT_MAX_LEVEL);
        }
        // Whole periods do not change a repeating texture: moving the quad next to [0,1)²
        // lets most fragments skip the wrap split, and keeps the coordinates small.
        let shift = DVec2::new(
            wrap_u.period_shift(footprint.centre_uv.x, PeriodRounding::Down),
            wrap_v.period_shift(footprint.centre_uv.y, PeriodRounding::Down),
        );
        let quad = footprint.uv.map(|p| p - shift);
        if self.method == Method::Quadtree
            && self.options.fragments == FragmentMode::Exact
            && let Some(s) = self.exact_quad(pyramid, &quad, k, wrap_u, wrap_v)
        {
            return s;
        }
        cut(&quad, self.options.fragments, k, buf);
        if self.options.reconstruction == Reconstruction::Bilinear {
            widen_to_texel(buf, crate::fastmath::inv_pow2(finest));
        }
        let mut weighted = DVec4::ZERO;
        let mut area = 0.0;
        let mut cells = 0u64;
        let mut by_level = LevelCells::default();
        let mut thin_cells = 0u64;
        for r in buf.iter() {
            // Cell slabs are one level-k row (or column) thick, two at the widened ends:
            // formula (3) directly.
            if self.method == Method::Quadtree
                && let Some(t) = integrate_thin(pyramid, *r, k, wrap_u, wrap_v)
            {
                weighted += t.weighted;
                area += r.area();
                thin_cells += t.cells_read;
                continue;
            }
            let result = match self.method {
                Method::Sat => {
                    let i = prepared.sat(k).integrate(*r, wrap_u, wrap_v);
                    if let Ok(i) = &i {
                        by_level.add(k, i.cells_read);
                    }
                    i
                }
                _ => integrate(
                    pyramid,
                    *r,
                    k,
                    wrap_u,
                    wrap_v,
                    &mut CountLevels(&mut by_level),
                ),
            };
            // Fragments of a finite quad are finite and ordered, so the walk cannot fail;
            // a fragment it refused would only lose its share of the area.
            if let Ok(i) = result {
                weighted += i.weighted;
                area += i.area;
                cells += i.cells_read;
            }
        }
        cells += thin_cells;
        by_level.add(k, thin_cells);
        let color = (weighted / area).as_vec4();
        if !positive(area) || !color.is_finite() {
            return point_cell(pyramid, footprint.centre_uv, wrap_u, wrap_v);
        }
        FilterSample {
            color,
            stats: FilterStats::integrated(k as f32, buf.len() as u64, cells, by_level),
        }
    }
}

/// The `quadtree` filter with `options` over `footprint` (made finite as
/// [`FootprintFilter::filter_footprint`] makes it), with no filter object and so no pyramid
/// cache of its own: the closed form's fallback.
pub(crate) fn quadtree_filter(
    prepared: &PreparedTexture,
    footprint: &Footprint,
    options: &FilterOptions,
    wrap_u: WrapMode,
    wrap_v: WrapMode,
) -> FilterSample {
    let footprint = finite_footprint(footprint);
    let filter = FragmentFilter {
        method: Method::Quadtree,
        options,
    };
    FRAGMENTS.with_borrow_mut(|buf| {
        filter.fragments_filter(prepared, &footprint, wrap_u, wrap_v, None, buf)
    })
}

/// `footprint`, or the point footprint at its centre (at the origin if that is not finite
/// either) when a corner is not finite: no filter can integrate over such a quad.
fn finite_footprint(footprint: &Footprint) -> Footprint {
    if footprint.uv.iter().all(|p| p.is_finite()) {
        *footprint
    } else {
        Footprint::point(if footprint.centre_uv.is_finite() {
            footprint.centre_uv
        } else {
            DVec2::ZERO
        })
    }
}

/// The exact integral over the quad for [`FragmentMode::Exact`]: with the bilinear
/// reconstruction on the texels (k = N) the exact bilinear integral
/// ([`crate::integrate::exact::integrate_quad_bilinear`]); on a coarser level the quad widened by the
/// texel's variance ([`widen_quad_to_texel`], whose error against the exact bilinear box is
/// small once the footprint spans several texels, see docs/benchmarks.md) integrated on
/// level k; with the nearest reconstruction the quad itself.
fn exact_quad_integral<V: crate::integrate::Visitor>(
    pyramid: &Pyramid,
    quad: &[DVec2; 4],
    k: u32,
    reconstruction: Reconstruction,
    wrap_u: WrapMode,
    wrap_v: WrapMode,
    visitor: &mut V,
) -> Option<crate::integrate::exact::QuadIntegral> {
    match exact_integrated_quad(quad, k, pyramid.finest_level(), reconstruction) {
        Some(integrated) => integrate_quad(pyramid, &integrated, k, wrap_u, wrap_v, visitor),
        None => crate::integrate::exact::integrate_quad_bilinear(pyramid, quad, wrap_u, wrap_v, visitor),
    }
}

/// The polygon the exact mode integrates on level k of a pyramid whose finest level is
/// `finest_level`: `quad` itself under the nearest reconstruction, `quad` widened by one
/// texel's variance ([`widen_quad_to_texel`]) under the bilinear one on a coarser level,
/// and `None` for the bilinear reconstruction on the texels (k = N), where the exact
/// bilinear integral weights the texels under `quad` itself. The inspector draws it.
pub fn exact_integrated_quad(
    quad: &[DVec2; 4],
    k: u32,
    finest_level: u32,
    reconstruction: Reconstruction,
) -> Option<[DVec2; 4]> {
    match reconstruction {
        Reconstruction::Nearest => Some(*quad),
        Reconstruction::Bilinear if k == finest_level => None,
        Reconstruction::Bilinear => Some(widen_quad_to_texel(
            quad,
            crate::fastmath::inv_pow2(finest_level),
        )),
    }
}

/// A walk visitor that only counts the cells read on each level (for the per-level heat
/// maps): an add per strip or partial cell, nothing recorded.
struct CountLevels<'a>(&'a mut LevelCells);

impl crate::integrate::Visitor for CountLevels<'_> {
    #[inline]
    fn whole_strip(&mut self, level: u32, _row: u32, cols: std::ops::Range<u32>, _sum: DVec4) {
        self.0.add(level, cols.len() as u64);
    }
    #[inline]
    fn partial_cell(&mut self, level: u32, _row: u32, _col: u32, _area: f64, _color: Vec4) {
        self.0.add(level, 1);
    }
}

/// A visitor that counts only the whole strips per level (the exact quad's partial reads,
/// one call per boundary cell, are all on level k and counted in bulk).
struct CountStrips<'a>(&'a mut LevelCells);

impl crate::integrate::Visitor for CountStrips<'_> {
    #[inline]
    fn whole_strip(&mut self, level: u32, _row: u32, cols: std::ops::Range<u32>, _sum: DVec4) {
        self.0.add(level, cols.len() as u64);
    }
}

/// `x > 0`, false for NaN.
fn positive(x: f64) -> bool {
    x > 0.0
}

/// The box integral's limit as the footprint shrinks to `uv`: the texture there on the
/// finest level, as `reconstruction` makes it (the cell holding `uv`, or the bilinear value).
/// Every footprint filter answers a footprint without area with it.
pub(crate) fn zero_area_lookup(
    pyramid: &Pyramid,
    uv: DVec2,
    reconstruction: Reconstruction,
    wrap_u: WrapMode,
    wrap_v: WrapMode,
) -> FilterSample {
    match reconstruction {
        Reconstruction::Nearest => point_cell(pyramid, uv, wrap_u, wrap_v),
        Reconstruction::Bilinear => {
            let n = pyramid.finest_level();
            FilterSample {
                color: bilinear_on_level(pyramid, n, uv, wrap_u, wrap_v),
                stats: FilterStats::on_level(n, 4),
            }
        }
    }
}

/// The level-N cell holding `uv`: the box integral's limit for a vanishing footprint.
fn point_cell(pyramid: &Pyramid, uv: DVec2, wrap_u: WrapMode, wrap_v: WrapMode) -> FilterSample {
    let n = pyramid.finest_level();
    let side = 1u32 << n;
    let col = wrap_u.wrap_index((uv.x * side as f64).floor(), side);
    let row = wrap_v.wrap_index((uv.y * side as f64).floor(), side);
    FilterSample {
        color: pyramid.cell(n, row, col),
        stats: FilterStats::on_level(n, 1),
    }
}

/// Bilinear interpolation on one pyramid level (cell centres at (i + 0.5)/2^level).
pub fn bilinear_on_level(
    pyramid: &Pyramid,
    level: u32,
    uv: DVec2,
    wrap_u: WrapMode,
    wrap_v: WrapMode,
) -> Vec4 {
    let side = 1u32 << level;
    if !uv.is_finite() {
        return pyramid.cell(level, 0, 0);
    }
    let x = uv.x * side as f64 - 0.5;
    let y = uv.y * side as f64 - 0.5;
    let (x0, y0) = (floor_f(x), floor_f(y));
    let (fx, fy) = ((x - x0) as f32, (y - y0) as f32);
    let xa = wrap_u.wrap_index(x0, side);
    let xb = wrap_u.wrap_index(x0 + 1.0, side);
    let ya = wrap_v.wrap_index(y0, side);
    let yb = wrap_v.wrap_index(y0 + 1.0, side);
    let c = |r, col| pyramid.cell(level, r, col);
    let top = c(ya, xa).lerp(c(ya, xb), fx);
    let bottom = c(yb, xa).lerp(c(yb, xb), fx);
    top.lerp(bottom, fy)
}

fn trilinear(pyramid: &Pyramid, f: &Footprint, wrap_u: WrapMode, wrap_v: WrapMode) -> FilterSample {
    let n = pyramid.finest_level();
    let (a, b) = f.axes_uv();
    // GPU rule: ρ = the longer axis in level-N texels, λ = log₂ ρ levels above N.
    let rho = a.length().max(b.length()) * (1u64 << n) as f64;
    let lambda = if rho > 0.0 { rho.log2() } else { 0.0 };
    let (color, k, by_level) = if !positive(lambda) {
        (
            bilinear_on_level(pyramid, n, f.centre_uv, wrap_u, wrap_v),
            n as f32,
            LevelCells::single(n, 4),
        )
    } else if lambda >= n as f64 {
        (pyramid.mean(), 0.0, LevelCells::single(0, 1))
    } else {
        let fine = n - floor_f(lambda) as u32;
        let t = (lambda - floor_f(lambda)) as f32;
        let c0 = bilinear_on_level(pyramid, fine, f.centre_uv, wrap_u, wrap_v);
        let c1 = bilinear_on_level(pyramid, fine - 1, f.centre_uv, wrap_u, wrap_v);
        let mut by_level = LevelCells::single(fine, 4);
        by_level.add(fine - 1, 4);
        (c0.lerp(c1, t), (n as f64 - lambda) as f32, by_level)
    };
    FilterSample {
        color,
        stats: FilterStats::integrated(k, 0, by_level.total(), by_level),
    }
}

fn ewa(pyramid: &Pyramid, f: &Footprint, wrap_u: WrapMode, wrap_v: WrapMode) -> FilterSample {
    let n = pyramid.finest_level();
    let (mut d0, mut d1) = f.axes_uv();
    if d0.length_squared() < d1.length_squared() {
        std::mem::swap(&mut d0, &mut d1);
    }
    if d1.length() > 0.0 {
        clamp_anisotropy(&mut d0, &mut d1, EWA_MAX_ANISOTROPY);
    }
    let shorter = d1.length();
    if !positive(shorter) {
        return zero_area_lookup(
            pyramid,
            f.centre_uv,
            Reconstruction::Bilinear,
            wrap_u,
            wrap_v,
        );
    }
    // pbrt counts levels from the finest (0) up; ours count from the coarsest.
    let lod = (n as f64 + shorter.log2()).max(0.0);
    let ilod = floor_f(lod);
    let t = (lod - ilod) as f32;
    let mut cells = 0u32;
    let mut by_level = LevelCells::default();
    let mut at = |pbrt_level: f64| -> Vec4 {
        if pbrt_level >= n as f64 {
            cells += 1;
            by_level.add(0, 1);
            return pyramid.mean();
        }
        let level = n - pbrt_level as u32;
        let before = cells;
        let c = ewa_on_level(
            pyramid,
            level,
            f.centre_uv,
            d0,
            d1,
            wrap_u,
            wrap_v,
            &mut cells,
        );
        by_level.add(level, (cells - before) as u64);
        c
    };
    let c0 = at(ilod);
    let c1 = at(ilod + 1.0);
    FilterSample {
        color: c0.lerp(c1, t),
        stats: FilterStats::integrated((n as f64 - lod).max(0.0) as f32, 0, cells as u64, by_level),
    }
}

/// pbrt-v4's `MIPMap::EWA` on one level: the ellipse of the axes `d0`, `d1` (plus one texel
/// of reconstruction filter), a truncated Gaussian exp(−2r²) − exp(−2) over the texels inside.
#[allow(clippy::too_many_arguments)]
fn ewa_on_level(
    pyramid: &Pyramid,
    level: u32,
    uv: DVec2,
    d0: DVec2,
    d1: DVec2,
    wrap_u: WrapMode,
    wrap_v: WrapMode,
    cells: &mut u32,
) -> Vec4 {
    let side = 1u32 << level;
    let res = side as f64;
    let st = uv * res - 0.5;
    let (d0, d1) = (d0 * res, d1 * res);
    let mut a = d0.y * d0.y + d1.y * d1.y + 1.0;
    let mut b = -2.0 * (d0.x * d0.y + d1.x * d1.y);
    let mut c = d0.x * d0.x + d1.x * d1.x + 1.0;
    let inv_f = 1.0 / (a * c - b * b * 0.25);
    a *= inv_f;
    b *= inv_f;
    c *= inv_f;
    let det = -b * b + 4.0 * a * c;
    let inv_det = 1.0 / det;
    let (u_sqrt, v_sqrt) = ((det * c).max(0.0).sqrt(), (a * det).max(0.0).sqrt());
    let s0 = ceil_f(st.x - 2.0 * inv_det * u_sqrt);
    let s1 = floor_f(st.x + 2.0 * inv_det * u_sqrt);
    let t0 = ceil_f(st.y - 2.0 * inv_det * v_sqrt);
    let t1 = floor_f(st.y + 2.0 * inv_det * v_sqrt);
    if !(s0.is_finite() && s1.is_finite() && t0.is_finite() && t1.is_finite())
        || (s1 - s0 + 1.0) * (t1 - t0 + 1.0) > 1e6
    {
        return bilinear_on_level(pyramid, level, uv, wrap_u, wrap_v);
    }
    let cutoff = (-2.0f64).exp();
    let mut sum = DVec4::ZERO;
    let mut sum_w = 0.0;
    // Integer counters: beyond 2^53 `x += 1.0` stops advancing, and a float loop over a
    // footprint that far out never ended (found by fuzzing the filters).
    for j in 0..crate::fastmath::float_count(t0, t1) {
        let it = t0 + j as f64;
        let tt = it - st.y;
        let row = wrap_v.wrap_index(it, side);
        for i in 0..crate::fastmath::float_count(s0, s1) {
            let is = s0 + i as f64;
            let ss = is - st.x;
            let r2 = a * ss * ss + b * ss * tt + c * tt * tt;
            if r2 < 1.0 {
                let w = (-2.0 * r2).exp() - cutoff;
                sum += pyramid
                    .cell(level, row, wrap_u.wrap_index(is, side))
                    .as_dvec4()
                    * w;
                sum_w += w;
                *cells += 1;
            }
        }
    }
    if sum_w > 0.0 {
        (sum / sum_w).as_vec4()
    } else {
        bilinear_on_level(pyramid, level, uv, wrap_u, wrap_v)
    }
}

/// A deterministic value in [0, 1) from a few integers (splitmix64).
fn hash01(a: u64, b: u64, c: u64) -> f64 {
    // The three inputs are spread by odd multipliers before the mix, so that permuting them
    // gives another value.
    let z = a
        .wrapping_mul(crate::fastmath::SPLITMIX_GAMMA)
        .wrapping_add(b.wrapping_mul(0xbf58_476d_1ce4_e5b9))
        .wrapping_add(c.wrapping_mul(0x94d0_49bb_1331_11eb));
    (crate::fastmath::splitmix64(z) >> 11) as f64 / (1u64 << 53) as f64
}

/// Stratified samples over the quad (bilinear in its corners), each bilinear on the texture
/// and weighted by the local area of the quad's parametrisation, so the estimate is the box
/// integral over the quad, not over its parameter square.
fn reference_over_quad(
    texture: &Texture,
    f: &Footprint,
    per_axis: u32,
    wrap_u: WrapMode,
    wrap_v: WrapMode,
) -> FilterSample {
    let n = per_axis.max(1);
    let [p0, p1, p2, p3] = f.uv;
    let mut sum = DVec4::ZERO;
    let mut sum_w = 0.0;
    let seed = f.centre_uv.x.to_bits() ^ f.centre_uv.y.to_bits().rotate_left(32);
    for j in 0..n {
        for i in 0..n {
            let s = (i as f64 + hash01(seed, (j * n + i) as u64, 1)) / n as f64;
            let t = (j as f64 + hash01(seed, (j * n + i) as u64, 2)) / n as f64;
            let p = (p0 * (1.0 - s) + p1 * s) * (1.0 - t) + (p3 * (1.0 - s) + p2 * s) * t;
            let ds = (p1 - p0) * (1.0 - t) + (p2 - p3) * t;
            let dt = (p3 - p0) * (1.0 - s) + (p2 - p1) * s;
            let w = ds.perp_dot(dt).abs();
            sum += texture.bilinear(p, wrap_u, wrap_v).as_dvec4() * w;
            sum_w += w;
        }
    }
    let color = if sum_w > 0.0 {
        (sum / sum_w).as_vec4()
    } else {
        texture.bilinear(f.centre_uv, wrap_u, wrap_v)
    };
    FilterSample {
        color,
        // Bilinear samples of the texture itself, not of its pyramid.
        stats: FilterStats::texels(4 * n as u64 * n as u64),
    }
}

impl FootprintFilter {
    /// The renderer's reference: n × n stratified rays over the pixel's region, each hit on a
    /// surface with the same texture looked up bilinearly at its own uv. Samples that miss or
    /// hit another texture are left out, so the value is the texture's ground truth on this
    /// surface (coverage is the renderer's business, not the texture filter's).
    fn reference_rays(&self, r: &SampleRequest<'_>) -> FilterSample {
        let n = self.options.reference_samples_per_axis.max(1);
        let block = r.region_side_px;
        let gauss = self.options.pixel_filter == PixelFilter::Gauss;
        // The Gaussian's support is 3 × 3 pixels around the region's centre.
        let (o, span) = if gauss {
            let r_px = GAUSS_RADIUS_PX as f32 * block;
            (
                r.region_origin_px + Vec2::splat(block * 0.5 - r_px),
                2.0 * r_px,
            )
        } else {
            (r.region_origin_px, block)
        };
        let centre = r.region_origin_px + Vec2::splat(block * 0.5);
        let sigma = GAUSS_SIGMA_PX as f32 * block;
        let seed = (o.x.to_bits() as u64) | ((o.y.to_bits() as u64) << 32);
        let mut sum = DVec4::ZERO;
        let mut sum_w = 0.0;
        let mut count = 0u32;
        for j in 0..n {
            for i in 0..n {
                let idx = (j * n + i) as u64;
                let jx = hash01(seed, idx, 1) as f32;
                let jy = hash01(seed, idx, 2) as f32;
                let px = o + Vec2::new(i as f32 + jx, j as f32 + jy) * (span / n as f32);
                let weight = if gauss {
                    let d = (px - centre) / sigma;
                    (-0.5 * d.length_squared() as f64).exp()
                } else {
                    1.0
                };
                let ray = r.rays.ray(px.x, px.y);
                let Some(hit) = r.bvh.closest_hit(r.scene, &ray) else {
                    continue;
                };
                let mesh = &r.scene.meshes[hit.triangle.mesh as usize];
                let Some(binding) = &r.scene.materials[mesh.material].base_color_texture else {
                    continue;
                };
                if binding.texture != r.binding.texture {
                    continue;
                }
                let uv = binding.transform.apply(mesh.uv_at(
                    hit.triangle.triangle,
                    binding.tex_coord,
                    hit.barycentric,
                ));
                sum += r
                    .texture
                    .bilinear(uv, binding.wrap_u, binding.wrap_v)
                    .as_dvec4()
                    * weight;
                sum_w += weight;
                count += 1;
            }
        }
        let color = if sum_w > 0.0 {
            (sum / sum_w).as_vec4()
        } else {
            r.texture.bilinear(r.uv, r.binding.wrap_u, r.binding.wrap_v)
        };
        FilterSample {
            color,
            stats: FilterStats::texels(4 * count.max(1) as u64),
        }
    }
}

/// The footprint of a render request: the pixel's (or block's) corner rays on the hit
/// triangle's plane.
pub fn request_footprint(r: &SampleRequest<'_>) -> Footprint {
    Footprint::project(
        &r.corner_rays(),
        &r.ray,
        r.region_side_px as f64,
        r.triangle_positions(),
        r.triangle_uvs(),
        r.uv,
    )
}

/// One of the Gaussian kernel's nested squares ([`GAUSS_SQUARES`]) as the filter integrates
/// it for one pixel: a footprint of its own, weighted in the kernel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GaussSquare {
    /// Half the square's side, in pixels: [`GAUSS_SQUARES`]' half-width times the side of
    /// the request's footprint region.
    pub half_width_px: f64,
    /// Its weight in the kernel (the weights sum to one).
    pub weight: f64,
    /// The square's footprint on the hit triangle's plane.
    pub footprint: Footprint,
}

impl FootprintFilter {
    /// The Gaussian kernel's squares for request `r` on a pyramid whose finest level is
    /// `finest_level`, and the level k all of them are integrated on: what
    /// [`TextureFilter::sample`] filters and weights under [`PixelFilter::Gauss`] (and the
    /// inspector draws).
    pub fn gauss_squares(
        &self,
        r: &SampleRequest<'_>,
        finest_level: u32,
    ) -> (u32, [GaussSquare; 3]) {
        let block = r.region_side_px as f64;
        let centre = r.region_origin_px.as_dvec2() + DVec2::splat(block * 0.5);
        let (positions, uvs) = (r.triangle_positions(), r.triangle_uvs());
        // Every square takes k from the pixel's own footprint: the outer squares, 2.2 px
        // wide, would otherwise read coarser levels and blur what the kernel weights most.
        // "auto" means the automatic choice fitted for this kernel (see
        // [`crate::footprint::lod::DEFAULT_GAUSS_LOD_BIAS`]); an explicit bias or level is kept.
        let lod = match self.options.lod {
            l if l == LodChoice::default() => LodChoice::Auto {
                bias: crate::footprint::lod::DEFAULT_GAUSS_LOD_BIAS,
            },
            l => l,
        };
        let k_pixel = lod.choose(&request_footprint(r), finest_level);
        let squares = GAUSS_SQUARES.map(|(half_px, weight)| {
            let h = half_px * block;
            let ray = |dx: f64, dy: f64| {
                let p = centre + DVec2::new(dx, dy);
                r.rays.ray(p.x as f32, p.y as f32)
            };
            let corners = [ray(-h, -h), ray(h, -h), ray(h, h), ray(-h, h)];
            GaussSquare {
                half_width_px: h,
                weight,
                footprint: Footprint::project(&corners, &r.ray, 2.0 * h, positions, uvs, r.uv),
            }
        });
        (k_pixel, squares)
    }
}

impl TextureFilter for FootprintFilter {
    fn name(&self) -> &str {
        self.method.name()
    }

    fn sample(&self, r: &SampleRequest<'_>) -> FilterSample {
        if self.method == Method::Reference {
            return self.reference_rays(r);
        }
        self.cache
            .with(&r.scene.textures[r.binding.texture], |prepared| {
                self.sample_prepared(r, prepared)
            })
    }
}

impl FootprintFilter {
    /// [`TextureFilter::sample`] once the texture's pyramid is at hand.
    fn sample_prepared(&self, r: &SampleRequest<'_>, prepared: &PreparedTexture) -> FilterSample {
        let gauss = self.options.pixel_filter == PixelFilter::Gauss;
        if !gauss
            || !matches!(
                self.method,
                Method::Quadtree | Method::Sat | Method::ClosedForm
            )
        {
            let footprint = request_footprint(r);
            return self.filter_footprint(prepared, &footprint, r.binding.wrap_u, r.binding.wrap_v);
        }
        // Nested squares about the region's centre, each its own footprint, on one k.
        let (k_pixel, squares) = self.gauss_squares(r, prepared.pyramid().finest_level());
        let mut color = DVec4::ZERO;
        let mut stats = FilterStats::default();
        for square in squares {
            let s = self.filter_footprint_on(
                prepared,
                &square.footprint,
                r.binding.wrap_u,
                r.binding.wrap_v,
                Some(k_pixel),
            );
            color += s.color.as_dvec4() * square.weight;
            stats.k += s.stats.k * square.weight as f32;
            stats.fragments += s.stats.fragments;
            stats.cells_read += s.stats.cells_read;
            stats.cells_by_level.merge(&s.stats.cells_by_level);
        }
        FilterSample {
            color: color.as_vec4(),
            stats,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn regression_a_pyramid_built_inside_a_render_worker_steals_no_tile() {
        // Many lookups of fresh textures from a rayon pool: a pyramid build that split its
        // rows let its worker steal a sibling lookup, which re-entered the cache's borrowed
        // thread-local list ("RefCell already borrowed") in the viewer's first job.
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        let textures: Vec<Arc<Texture>> = (0..4)
            .map(|i| {
                let pixels = vec![Vec4::splat(i as f32 / 4.0); 1024 * 1024];
                Arc::new(Texture::from_linear_premultiplied("big", 1024, 1024, pixels).unwrap())
            })
            .collect();
        let cache = PyramidCache::default();
        pool.install(|| {
            use rayon::prelude::*;
            (0..256usize).into_par_iter().for_each(|i| {
                let t = &textures[i % textures.len()];
                let level0 = cache.with(t, |p| p.pyramid().cell(0, 0, 0));
                assert!((level0.x - (i % 4) as f32 / 4.0).abs() < 1e-6);
            });
        });
    }

    #[test]
    fn the_cache_builds_each_pyramid_once_and_frees_it_with_the_cache() {
        let texture = Arc::new(Texture::solid("grey", Vec4::splat(0.5)));
        let other = Arc::new(Texture::solid("grey too", Vec4::splat(0.5)));
        let cache = PyramidCache::default();
        let a = cache.get(&texture);
        let b = cache.get(&texture);
        assert!(Arc::ptr_eq(&a, &b));
        // Equal content is not the same texture.
        assert!(!Arc::ptr_eq(&a, &cache.get(&other)));
        // Another thread shares the same build.
        let c = std::thread::scope(|s| s.spawn(|| cache.get(&texture)).join().unwrap());
        assert!(Arc::ptr_eq(&a, &c));
        let weak = Arc::downgrade(&a);
        drop((a, b, c, cache));
        // This thread lets go of its shortcuts at its next lookup in any cache.
        let unrelated = PyramidCache::default();
        let _ = unrelated.get(&other);
        assert!(
            weak.upgrade().is_none(),
            "the thread-local shortcut kept a pyramid alive"
        );
        // A new cache for the same texture builds anew.
        let fresh = PyramidCache::default();
        assert_eq!(fresh.get(&texture).pyramid().finest_level(), 0);
    }
}
