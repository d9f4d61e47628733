//! The interactive viewer: state, logic and drawing apart.
//!
//! - [`settings`]: what persists ([`ViewerSettings`], serde).
//! - [`command`]: every user action as a [`Command`], with its name, shortcut and help.
//! - this module: [`Viewer`], the logic. It owns the loaded scene, the renderer and the
//!   presenting thread, and is the only place that applies a command. It knows no egui
//!   widget, so tests drive it directly.
//! - [`app`]: [`app::ViewerApp`], the eframe app: reads the state, draws it, turns input into
//!   commands.
//! - [`export`]: PNG files with text metadata, written atomically.
//!
//! Everything shown is computed by `footprint-core`: the renderer (which re-filters from its
//! G-buffer when only the filter changed), the sRGB encoding, the difference view, the
//! metrics.

pub mod app;
pub mod command;
pub mod export;
pub mod image_paint;
pub mod settings;

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, TryRecvError};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use footprint_core::bvh::Bvh;
use footprint_core::camera::{self, Camera};
use footprint_core::filter::{FilterKind, FilterStats};
use footprint_core::filter::{PixelFilter, PyramidCache};
use footprint_core::footprint::lod::LodChoice;
use footprint_core::glam::{Vec2, Vec4};
use footprint_core::inspect::{InspectorOverlay, PixelInspection, inspect_pixel, level_window};
use footprint_core::metrics;
use footprint_core::render::{
    Framebuffer, JobReport, PassPart, PixelHit, PixelRect, Progress, RenderSettings, Renderer, Seen,
};
use footprint_core::scene::Scene;

pub use command::Command;
pub use settings::{CompareMode, RenderSize, ViewerSettings};

/// Where the file dialogs come from: rfd in the app, a fixed answer in tests and headless
/// runs (rfd returns `None` at once without a desktop portal).
pub trait FileDialogs: Send {
    /// A glTF file to open, or `None` when cancelled.
    fn open_gltf(&mut self) -> Option<PathBuf>;
    /// A PNG path to save to (the dialog suggests `suggested_name`), or `None`.
    fn save_png(&mut self, suggested_name: &str) -> Option<PathBuf>;
}

/// The native dialogs (rfd).
pub struct NativeDialogs;

impl FileDialogs for NativeDialogs {
    fn open_gltf(&mut self) -> Option<PathBuf> {
        rfd::FileDialog::new()
            .add_filter("glTF 2.0", &["gltf", "glb"])
            .pick_file()
    }

    fn save_png(&mut self, suggested_name: &str) -> Option<PathBuf> {
        rfd::FileDialog::new()
            .add_filter("PNG image", &["png"])
            .set_file_name(suggested_name)
            .save_file()
    }
}

/// Dialogs that answer with fixed paths (tests, `--screenshot` runs).
#[derive(Default)]
pub struct FixedDialogs {
    /// What "open" answers.
    pub open: Option<PathBuf>,
    /// What "save" answers.
    pub save: Option<PathBuf>,
}

impl FileDialogs for FixedDialogs {
    fn open_gltf(&mut self) -> Option<PathBuf> {
        self.open.clone()
    }

    fn save_png(&mut self, _suggested_name: &str) -> Option<PathBuf> {
        self.save.clone()
    }
}

/// The wrap modes of the inspected pixel's base-colour sampler (repeat when it has none), so
/// the texture view continues the texture past its edge as the filter saw it.
fn sampler_wraps(
    scene: &Scene,
    inspection: &footprint_core::inspect::PixelInspection,
) -> (
    footprint_core::texture::wrap::WrapMode,
    footprint_core::texture::wrap::WrapMode,
) {
    inspection
        .hit
        .as_ref()
        .and_then(|h| scene.meshes.get(h.mesh as usize))
        .and_then(|m| scene.materials.get(m.material))
        .and_then(|m| m.base_color_texture.as_ref())
        .map_or(Default::default(), |b| (b.wrap_u, b.wrap_v))
}

/// A scene ready to render: the scene, its BVH, the renderer and the pyramid cache every
/// filter built for it shares. Cloning shares all of them.
#[derive(Clone)]
pub struct LoadedScene {
    /// `builtin:NAME` or the path.
    pub spec: String,
    /// The scene.
    pub scene: Arc<Scene>,
    /// The main renderer (filters A and B in one job).
    pub renderer: Arc<Renderer>,
    /// The reference renderer (a job of its own, so the main image stays interactive).
    pub reference: Arc<Renderer>,
    /// One pyramid per texture for every filter of this scene.
    pub cache: Arc<PyramidCache>,
    /// Seconds the load and BVH build took.
    pub load_secs: f64,
}

fn load_scene(spec: &str) -> Result<LoadedScene, String> {
    let start = Instant::now();
    // A panic inside a crate the loader calls becomes an error naming the file: the viewer
    // keeps the scene it shows.
    let loaded = std::panic::catch_unwind(|| Scene::load(spec)).map_err(|p| {
        format!(
            "{spec}: the loader panicked: {}",
            p.downcast_ref::<String>()
                .cloned()
                .or_else(|| p.downcast_ref::<&str>().map(|s| (*s).to_owned()))
                .unwrap_or_default()
        )
    })?;
    let scene = Arc::new(loaded.map_err(|e| e.to_string())?);
    if scene.triangle_count() == 0 {
        return Err(format!("{spec}: the scene has no triangles to show"));
    }
    let bvh = Arc::new(Bvh::build(&scene));
    // Every pyramid is built here, off the UI thread and with both cores, so that the first
    // image and the first re-filter do not wait for one.
    let cache = Arc::new(PyramidCache::default());
    for t in &scene.textures {
        let _ = cache.get(t);
    }
    Ok(LoadedScene {
        spec: spec.to_owned(),
        renderer: Arc::new(new_renderer(Arc::clone(&scene), Arc::clone(&bvh))),
        reference: Arc::new(new_renderer(Arc::clone(&scene), bvh)),
        scene,
        cache,
        load_secs: start.elapsed().as_secs_f64(),
    })
}

/// The scheduling priority (nice value, Linux) of the viewer's render threads unless
/// `FOOTPRINT_RENDER_NICE` (0 to 19) sets another: by default the UI's own.
///
/// A lower priority for the tracer lets the window's paint and the presenter run the moment
/// they are woken, but on this project's 2-core lavapipe machine the paint is the larger
/// consumer (~35 ms of CPU a frame, 80 % of the process's samples in a profile): at nice 10
/// a camera move's first image came 78–175 ms after the move instead of 134 ms, while the
/// tracer, starved by ~8 paints a second, took 9.8–14 s instead of 2.4 s to all 4 samples
/// (docs/benchmarks.md, "Latency work, session 6"). With a GPU, where a paint costs little
/// CPU, a positive value is worth trying.
const RENDER_NICE: i32 = 0;

/// The thread pool every render job of the viewer runs on: one thread per core, at the
/// scheduling priority [`RENDER_NICE`] (on Linux, within the viewer's own autogroup: it
/// shifts time between the viewer's threads, not away from other programs). `None` (the
/// renderer then uses rayon's global pool) when the pool cannot be built.
fn render_pool() -> Option<Arc<rayon::ThreadPool>> {
    static POOL: std::sync::OnceLock<Option<Arc<rayon::ThreadPool>>> = std::sync::OnceLock::new();
    POOL.get_or_init(|| {
        let nice = std::env::var("FOOTPRINT_RENDER_NICE")
            .ok()
            .and_then(|v| v.trim().parse::<i32>().ok())
            .unwrap_or(RENDER_NICE)
            .clamp(0, 19);
        rayon::ThreadPoolBuilder::new()
            .thread_name(|i| format!("footprint-render-{i}"))
            .start_handler(move |_| lower_this_threads_priority(nice))
            .build()
            .ok()
            .map(Arc::new)
    })
    .clone()
}

/// Lowers the calling thread's scheduling priority to `nice` (Linux: a thread's own nice
/// value; elsewhere nothing).
fn lower_this_threads_priority(nice: i32) {
    #[cfg(target_os = "linux")]
    if nice > 0 {
        // Best effort: a failure leaves the thread at the UI's priority, as before.
        let _ = rustix::process::setpriority_process(Some(rustix::thread::gettid()), nice);
    }
    #[cfg(not(target_os = "linux"))]
    let _ = nice;
}

/// A renderer on the viewer's render pool ([`render_pool`]).
fn new_renderer(scene: Arc<Scene>, bvh: Arc<Bvh>) -> Renderer {
    Renderer::with_pool(scene, bvh, render_pool())
}

/// A scene being loaded off the UI thread.
struct Loading {
    spec: String,
    started: Instant,
    result: Receiver<Result<LoadedScene, String>>,
}

/// What the current main job was started for; a different key starts a new job (the
/// renderer itself decides whether it re-filters its G-buffer or traces).
#[derive(Clone, Debug, PartialEq)]
struct JobKey {
    render: RenderSettings,
    filters: [FilterKind; 2],
    options: footprint_core::filter::FilterOptions,
}

/// What the reference was rendered for.
#[derive(Clone, Debug, PartialEq)]
struct ReferenceKey {
    render: RenderSettings,
    pixel_filter: PixelFilter,
    samples: u32,
}

/// The images to show, encoded to sRGB bytes by the presenting thread.
#[derive(Clone, Debug, Default)]
pub struct DisplayFrame {
    /// The framebuffer version they show.
    pub version: u64,
    /// The job they belong to.
    pub generation: u64,
    /// Passes of that job finished when they were read.
    pub passes_done: usize,
    /// Width and height in pixels.
    pub size: [u32; 2],
    /// The images hold one pixel per square of this many pixels (a finished coarse pass:
    /// ⌈width / block⌉ × ⌈height / block⌉), so a coarse pass costs a fraction of the bytes
    /// to encode and upload.
    pub block_px: u32,
    /// The image rows that differ from the frame the presenter sent before this one (`None`:
    /// all of them, e.g. after a change of size or block), so the UI uploads only those.
    pub changed_rows: Option<std::ops::Range<usize>>,
    /// Those rows of `a` and `b` as images of their own, cut by the presenting thread so
    /// that the UI frame uploads them without copying (`None` when no rows are listed).
    pub bands: Option<[Arc<egui::ColorImage>; 2]>,
    /// Filter A's image (straight sRGB, opaque but for BLEND over a transparent background),
    /// ready for a texture upload.
    pub a: Arc<egui::ColorImage>,
    /// Filter B's image.
    pub b: Arc<egui::ColorImage>,
    /// Means of A's and B's per-pixel statistics, recomputed once per finished pass (not
    /// per tile: they cost a pass over the framebuffer under the renderer's lock).
    pub stats: Option<Arc<[metrics::FrameStatMeans; 2]>>,
    /// The framebuffers' [`footprint_core::render::Framebuffer::stats_id`]s those means
    /// were computed from.
    pub stats_ids: [u64; 2],
    /// When the presenter began reading the framebuffers for it, released the renderer's
    /// lock, finished encoding it, and handed it to the UI (woken): the latency stages
    /// `--measure` reports.
    pub presenter_times: Option<[Instant; 4]>,
}

/// The framebuffer's sRGB bytes ([`Framebuffer::srgb8`], encoded by the render workers as
/// tiles came in) as the viewer's texels: a byte shuffle, ~1 ns a pixel. Encoding the
/// linear colours here instead held a re-filter's shown image 20-40 ms after its last tile
/// at 1280 × 720.
fn texels_of(srgb8: &[[u8; 4]]) -> Vec<egui::Color32> {
    srgb8
        .iter()
        .map(|&[r, g, b, a]| egui::Color32::from_rgba_unmultiplied(r, g, b, a))
        .collect()
}

/// The shortest time between two frames of tiles the presenter hands the UI while a
/// full-resolution pass runs (a finished pass goes out at once).
const TILE_FRAME_INTERVAL: Duration = Duration::from_millis(250);

/// A thread that waits for new framebuffer versions, encodes them and wakes the UI: the UI
/// frame then only uploads the bytes, and never waits on the tracer.
struct Presenter {
    stop: Arc<AtomicBool>,
    latest: Arc<Mutex<Option<DisplayFrame>>>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Presenter {
    fn start(renderer: Arc<Renderer>, wake: Arc<dyn Fn() + Send + Sync>) -> Self {
        let stop = Arc::new(AtomicBool::new(false));
        let latest = Arc::new(Mutex::new(None));
        let thread = {
            let (stop, latest) = (Arc::clone(&stop), Arc::clone(&latest));
            std::thread::Builder::new()
                .name("footprint-presenter".into())
                .spawn(move || {
                    // What the presenter has looked at, and the frame it sent last.
                    let mut seen = Seen::default();
                    let mut last: Option<DisplayFrame> = None;
                    while !stop.load(Ordering::Relaxed) {
                        // Woken by every tile, finished pass and new job (no polling).
                        let now = renderer.wait_for_news(seen, Duration::from_millis(100));
                        if !now.is_news_since(&seen) {
                            continue;
                        }
                        seen = now;
                        // A finished pass is news (its image and statistics), as is the
                        // first look.
                        let pass_news = last.as_ref().is_none_or(|l| {
                            l.generation != now.generation || l.passes_done != now.passes_done
                        });
                        // The tiles of a coarse pass are not shown one by one, nor is a new
                        // job before its first pass is done: the pass is short (the 1/8 one
                        // ~30 ms), its finished image goes out at once at its block
                        // resolution, and until then the old image stays. Encoding and
                        // uploading its tiles at full resolution (bands of up to 1280 × 256
                        // per side) kept the presenter and the UI busy when the pass finished,
                        // which held its image back by 100–200 ms.
                        let finished_pass = pass_news && now.passes_done > 0;
                        // Nor are the tiles of a re-filter's two parts: the shown part is
                        // short and its image goes out when it is done (the preview stays
                        // until then), and the rest changes only pixels not on screen. Each
                        // frame is a paint, which on lavapipe takes the cores from the
                        // re-filter.
                        if (now.block_px > 1 || now.part != PassPart::Whole) && !finished_pass {
                            continue;
                        }
                        // Statistics means that changed are computed after the frame is
                        // handed over: they are ~20 ms a framebuffer under the renderer's
                        // lock, which held back the image of every finished pass.
                        let (frame, stats_stale) =
                            encode_frame_with(&renderer, last.as_ref(), false);
                        seen.version = seen.version.max(frame.version);
                        // A job's first image, and each finished pass, go out at once;
                        // tiles in between at most [`TILE_FRAME_INTERVAL`] apart: each frame
                        // the UI takes is a paint of the window, which on lavapipe costs
                        // the two cores ~35 ms of CPU, taken from the tracer.
                        let pace = last.as_ref().is_some_and(|l| {
                            l.generation == frame.generation && frame.passes_done == l.passes_done
                        });
                        last = Some(frame.clone());
                        {
                            let mut slot = latest.lock().unwrap_or_else(|e| e.into_inner());
                            // A frame the UI has not taken yet is replaced, so the rows it
                            // changed must be uploaded with this one's.
                            let mut frame = match slot.take() {
                                Some(untaken) => frame.after_untaken(&untaken),
                                None => frame,
                            };
                            if let Some(t) = &mut frame.presenter_times {
                                t[3] = Instant::now();
                            }
                            *slot = Some(frame);
                        }
                        wake();
                        if stats_stale && let Some(l) = &mut last {
                            let (ids, means) = frame_stats(&renderer, l.known_stats());
                            l.stats = Some(Arc::clone(&means));
                            l.stats_ids = ids;
                            let mut slot = latest.lock().unwrap_or_else(|e| e.into_inner());
                            match slot.as_mut() {
                                // Not taken yet: it goes with its new means.
                                Some(untaken) => {
                                    untaken.stats = Some(means);
                                    untaken.stats_ids = ids;
                                }
                                // Taken, and the job is done (no frame will follow): the
                                // same images again (no rows to upload) with the new means.
                                // While it runs the next frame brings them, without a paint
                                // of its own taking the cores from the job.
                                None if renderer.progress().finished => {
                                    *slot = Some(DisplayFrame {
                                        changed_rows: Some(0..0),
                                        bands: None,
                                        presenter_times: None,
                                        ..l.clone()
                                    });
                                    drop(slot);
                                    wake();
                                }
                                None => {}
                            }
                        }
                        if pace {
                            // The pause ends at once when a pass finishes, the job ends or a
                            // new one starts: a pass's finished image must not wait out a
                            // pause begun on its tiles.
                            let until = Instant::now() + TILE_FRAME_INTERVAL;
                            let job = Seen {
                                version: u64::MAX,
                                ..seen
                            };
                            while !stop.load(Ordering::Relaxed) {
                                let left = until.saturating_duration_since(Instant::now());
                                if left.is_zero()
                                    || renderer.wait_for_news(job, left).is_news_since(&job)
                                {
                                    break;
                                }
                            }
                        }
                    }
                })
                .ok()
        };
        Self {
            stop,
            latest,
            thread,
        }
    }

    fn take(&self) -> Option<DisplayFrame> {
        self.latest.lock().unwrap_or_else(|e| e.into_inner()).take()
    }
}

impl Drop for Presenter {
    fn drop(&mut self) {
        // The thread is told to stop and left to end on its own (within its 100 ms wait):
        // joining it here stalled the UI thread for up to 140 ms at every scene load.
        self.stop.store(true, Ordering::Relaxed);
        drop(self.thread.take());
    }
}

impl DisplayFrame {
    /// Its statistics means with the ids they were computed from, if it has any.
    fn known_stats(&self) -> Option<([u64; 2], Arc<[metrics::FrameStatMeans; 2]>)> {
        Some((self.stats_ids, self.stats.clone()?))
    }

    /// This frame, standing in for `untaken` as well (a frame the UI never took): the rows
    /// either changed, or all of them when the two differ in size or block.
    fn after_untaken(mut self, untaken: &DisplayFrame) -> Self {
        let same_layout = untaken.size == self.size && untaken.block_px == self.block_px;
        self.changed_rows = match (&self.changed_rows, &untaken.changed_rows) {
            (Some(a), Some(b)) if same_layout => {
                if a.is_empty() {
                    Some(b.clone())
                } else if b.is_empty() {
                    Some(a.clone())
                } else {
                    Some(a.start.min(b.start)..a.end.max(b.end))
                }
            }
            _ => None,
        };
        self.with_bands()
    }

    /// This frame with its presenter times: read from `started`, the lock released at
    /// `copied`, encoded now (and handed over now, until the presenter says when).
    fn timed(mut self, started: Instant, copied: Instant) -> Self {
        let now = Instant::now();
        self.presenter_times = Some([started, copied, now, now]);
        self
    }

    /// This frame with `bands` cut from its images for `changed_rows`.
    fn with_bands(mut self) -> Self {
        self.bands = self
            .changed_rows
            .as_ref()
            .filter(|r| !r.is_empty())
            .map(|rows| {
                let band = |image: &Arc<egui::ColorImage>| {
                    // The band of every row is the image itself (no copy of it).
                    if rows.len() == image.size[1] {
                        return Arc::clone(image);
                    }
                    let w = image.size[0];
                    Arc::new(egui::ColorImage::new(
                        [w, rows.len()],
                        image.pixels[rows.start * w..rows.end * w].to_vec(),
                    ))
                };
                [band(&self.a), band(&self.b)]
            });
        self
    }
}

/// Drops `value` on a short-lived thread: freeing a scene's textures must not stall the UI.
fn drop_elsewhere<T: Send + 'static>(value: T) {
    // When no thread can be spawned the closure, and the value in it, is dropped here.
    let _ = std::thread::Builder::new()
        .name("footprint-drop".into())
        .spawn(move || drop(value));
}

/// Copies the display bytes ([`Framebuffer::srgb8`]) out under the renderer's lock (a memcpy
/// of 4 bytes a pixel) and makes the texels from them outside it.
/// `last` is the previous frame: its statistics are kept unless a pass finished since, and
/// when it has the same layout only the rows written since are copied. A finished coarse
/// pass is copied at its block resolution.
fn encode_frame(renderer: &Renderer, last: Option<&DisplayFrame>) -> DisplayFrame {
    encode_frame_with(renderer, last, true).0
}

/// [`encode_frame`], which with `stats_now` false does not compute statistics means that
/// changed: the frame carries `last`'s (and their ids), and the second value says they are
/// stale, for the presenter to compute them once the frame is handed over
/// ([`frame_stats`]).
fn encode_frame_with(
    renderer: &Renderer,
    last: Option<&DisplayFrame>,
    stats_now: bool,
) -> (DisplayFrame, bool) {
    // The means are a pass over every pixel's hit and statistics under the renderer's lock
    // (~20 ms a framebuffer at 1280 × 720 here, which the UI waits out when it starts a job
    // then): they are recomputed only when a framebuffer's statistics changed, not for
    // every finished pass (jittered passes refine only the colours).
    let known = last.and_then(DisplayFrame::known_stats);
    let mut stale = false;
    /// The sRGB bytes copied out: all of them at the block resolution, or the changed rows.
    enum Copied {
        Whole([u32; 2], Vec<Vec<[u8; 4]>>),
        /// The changed rows, their bytes per framebuffer (`None`: none of its rows
        /// changed, as for an image the job keeps), and the last frame's images they patch.
        Rows(
            std::ops::Range<usize>,
            Vec<Option<Vec<[u8; 4]>>>,
            [Arc<egui::ColorImage>; 2],
        ),
    }
    struct Read {
        version: u64,
        generation: u64,
        passes_done: usize,
        size: [u32; 2],
        block_px: u32,
        copied: Copied,
        stats: Option<Arc<[metrics::FrameStatMeans; 2]>>,
        stats_ids: [u64; 2],
    }
    let started = Instant::now();
    let read = renderer.with_framebuffers_and_progress(|fbs, progress| {
        let (ids, means) = stats_of(fbs, known.clone());
        let (stats, stats_ids) = match known {
            Some((known_ids, known_means)) if known_ids == ids => (Some(known_means), ids),
            _ if stats_now => (Some(means()), ids),
            // Stale: `last`'s means with their own ids, for the presenter to replace.
            _ => {
                stale = true;
                (
                    last.and_then(|l| l.stats.clone()),
                    last.map_or([0, 0], |l| l.stats_ids),
                )
            }
        };
        let fb = &fbs[0];
        let size = [fb.width_px(), fb.height_px()];
        let block_px = fb.block_px();
        // The framebuffers of a job take the same tiles at the same versions, but an image
        // the job keeps lists no changed rows: its colours are neither copied nor encoded.
        let copied = match last {
            Some(l) if l.size == size && l.block_px == 1 && block_px == 1 => {
                let changed: Vec<_> = fbs
                    .iter()
                    .map(|f| f.rows_changed_since(l.version))
                    .collect();
                let ranges = || changed.iter().flatten();
                let rows = match (
                    ranges().map(|r| r.start).min(),
                    ranges().map(|r| r.end).max(),
                ) {
                    (Some(start), Some(end)) => start as usize..end as usize,
                    _ => 0..0,
                };
                let w = size[0] as usize;
                let colors = fbs
                    .iter()
                    .zip(&changed)
                    .map(|(f, c)| {
                        c.as_ref()
                            .map(|_| f.srgb8()[rows.start * w..rows.end * w].to_vec())
                    })
                    .collect();
                Copied::Rows(rows, colors, [Arc::clone(&l.a), Arc::clone(&l.b)])
            }
            _ => {
                let mut block_size = [0, 0];
                let colors = fbs
                    .iter()
                    .map(|f| {
                        let (w, h, c) = f.block_srgb8();
                        block_size = [w, h];
                        c
                    })
                    .collect();
                Copied::Whole(block_size, colors)
            }
        };
        Read {
            version: fb.version(),
            generation: progress.generation,
            passes_done: progress.passes_done,
            size,
            block_px,
            copied,
            stats,
            stats_ids,
        }
    });
    let copied = Instant::now();
    let (a, b, changed_rows) = match read.copied {
        Copied::Rows(rows, colors, [last_a, last_b]) => {
            let w = read.size[0] as usize;
            let patch = |old: &Arc<egui::ColorImage>, c: &Option<Vec<[u8; 4]>>| {
                let Some(c) = c.as_deref().filter(|_| !rows.is_empty()) else {
                    return Arc::clone(old);
                };
                // Every row changed (a finished pass): the new image is the encoded rows,
                // with no copy of the old one to overwrite.
                if rows.len() * w == old.pixels.len() {
                    return Arc::new(egui::ColorImage::new(old.size, texels_of(c)));
                }
                let mut image = egui::ColorImage::clone(old);
                image.pixels[rows.start * w..rows.end * w].copy_from_slice(&texels_of(c));
                Arc::new(image)
            };
            let a = patch(&last_a, &colors[0]);
            let b = match colors.get(1) {
                Some(c) => patch(&last_b, c),
                None => Arc::clone(&a),
            };
            (a, b, Some(rows))
        }
        Copied::Whole(block_size, colors) => {
            let image = |c: &[[u8; 4]]| {
                Arc::new(egui::ColorImage::new(
                    [block_size[0] as usize, block_size[1] as usize],
                    texels_of(c),
                ))
            };
            let a = image(&colors[0]);
            let b = match colors.get(1) {
                Some(c) => image(c),
                None => Arc::clone(&a),
            };
            (a, b, None)
        }
    };
    let frame = DisplayFrame {
        version: read.version,
        generation: read.generation,
        passes_done: read.passes_done,
        size: read.size,
        block_px: read.block_px,
        changed_rows,
        bands: None,
        a,
        b,
        stats: read.stats,
        stats_ids: read.stats_ids,
        presenter_times: None,
    }
    .with_bands()
    .timed(started, copied);
    (frame, stale)
}

/// The framebuffers' [`Framebuffer::stats_id`]s (A's and B's; B is A for a job of one
/// filter) and a closure computing their means, reusing those of `known` (means with their
/// ids) for a framebuffer whose id is the same: a side whose image a re-filter keeps costs
/// no pass over its pixels.
fn stats_of<'a>(
    fbs: &'a [Framebuffer],
    known: Option<([u64; 2], Arc<[metrics::FrameStatMeans; 2]>)>,
) -> (
    [u64; 2],
    impl FnOnce() -> Arc<[metrics::FrameStatMeans; 2]> + 'a,
) {
    let ids = [0, 1].map(|i| side(fbs, i).stats_id());
    (ids, move || {
        let means = |i: usize| match &known {
            Some((known_ids, means)) if known_ids[i] == ids[i] => means[i].clone(),
            _ => metrics::frame_stat_means(side(fbs, i)),
        };
        let a = means(0);
        // One id, one set of statistics (B is A for a job of one filter).
        let b = if ids[1] == ids[0] {
            a.clone()
        } else {
            means(1)
        };
        Arc::new([a, b])
    })
}

/// Side `i` of a job's framebuffers: A, then B (A again for a job of one filter).
fn side(fbs: &[Framebuffer], i: usize) -> &Framebuffer {
    fbs.get(i).unwrap_or(&fbs[0])
}

/// Rows of a framebuffer read per hold of the renderer's lock when [`frame_stats`] sums
/// them: 32 rows of 1280 pixels take ~1 ms here, where the whole image held the lock ~20 ms
/// (which the render workers' tiles and a UI frame starting a job waited out).
const STATS_BAND_ROWS: u32 = 32;

/// The framebuffers' statistics means as they are now, with their ids (`known` as for
/// [`stats_of`]). A side's means are summed a band of rows at a time
/// ([`metrics::FrameStatSums`]), letting go of the renderer's lock in between; should its
/// statistics change meanwhile (its `stats_id` moves), they are read again in one hold.
fn frame_stats(
    renderer: &Renderer,
    known: Option<([u64; 2], Arc<[metrics::FrameStatMeans; 2]>)>,
) -> ([u64; 2], Arc<[metrics::FrameStatMeans; 2]>) {
    let (ids, height) = renderer
        .with_framebuffers(|fbs| ([0, 1].map(|i| side(fbs, i).stats_id()), fbs[0].height_px()));
    let known_means = |i: usize| {
        known
            .as_ref()
            .filter(|(known_ids, _)| known_ids[i] == ids[i])
            .map(|(_, m)| m[i].clone())
    };
    // Side i's means a band at a time; `None` when its statistics changed meanwhile.
    let banded = |i: usize| {
        let mut sums = metrics::FrameStatSums::default();
        for y in (0..height).step_by(STATS_BAND_ROWS as usize) {
            let same = renderer.with_framebuffers(|fbs| {
                let fb = side(fbs, i);
                let same = fb.stats_id() == ids[i] && fb.height_px() == height;
                if same {
                    sums.add_rows(fb, y..y + STATS_BAND_ROWS);
                }
                same
            });
            if !same {
                return None;
            }
        }
        Some(sums.means())
    };
    let in_one_hold = || {
        renderer.with_framebuffers(|fbs| {
            let (ids, means) = stats_of(fbs, known.clone());
            (ids, means())
        })
    };
    let Some(a) = known_means(0).or_else(|| banded(0)) else {
        return in_one_hold();
    };
    // One id, one set of statistics (B is A for a job of one filter).
    let b = match known_means(1) {
        Some(m) => m,
        None if ids[1] == ids[0] => a.clone(),
        None => match banded(1) {
            Some(m) => m,
            None => return in_one_hold(),
        },
    };
    (ids, Arc::new([a, b]))
}

/// The shimmer mode's recording: frames of a slow dolly with filters A and B, their
/// references, and the flicker (as `footprint bench` defines it) with its per-pixel map.
#[derive(Clone, Debug, Default)]
pub struct Shimmer {
    /// Frames rendered so far (of `frames`).
    pub done: usize,
    /// Frames in the recording.
    pub frames: usize,
    /// Width and height of the frames.
    pub size: [u32; 2],
    /// A's frames, then B's (sRGB).
    pub sides: [Vec<image::RgbaImage>; 2],
    /// Flicker of A and B (mean over pixels of the temporal standard deviation of image −
    /// reference, in 8-bit units / 255), once all frames are in.
    pub flicker: Option<[f64; 2]>,
    /// The per-pixel deviation maps of A and B in false colour, once all frames are in.
    pub maps: Option<[image::RgbaImage; 2]>,
    /// The largest per-pixel deviation of either side (the maps' full scale).
    pub map_max: f32,
    /// Why the recording stopped early.
    pub error: Option<String>,
}

/// Renders the shimmer recording in the background: each frame of the path with A and B
/// (one trace) and the reference, then the flicker maps.
#[allow(clippy::too_many_arguments)]
fn record_shimmer(
    scene: &LoadedScene,
    render: RenderSettings,
    filters: [Arc<dyn footprint_core::filter::TextureFilter>; 2],
    reference: Arc<dyn footprint_core::filter::TextureFilter>,
    frames: usize,
    state: &Mutex<Shimmer>,
    stop: &AtomicBool,
    wake: &(dyn Fn() + Send + Sync),
) {
    let renderer = new_renderer(Arc::clone(&scene.scene), Arc::clone(scene.renderer.bvh()));
    let mut references = Vec::new();
    for camera in metrics::shimmer_path(&render.camera, frames) {
        if stop.load(Ordering::Relaxed) {
            return;
        }
        let mut s = render.clone();
        s.camera = camera;
        s.coarse_blocks_px = Vec::new();
        s.samples_per_pixel = 1;
        renderer.start_filters(s.clone(), filters.to_vec());
        let report = renderer.wait();
        if let Some(e) = report.error {
            state.lock().unwrap_or_else(|e| e.into_inner()).error = Some(e);
            return;
        }
        let (a, b) = renderer.with_framebuffers(|f| (f[0].to_srgb8(), f[1].to_srgb8()));
        renderer.start(s, Arc::clone(&reference));
        renderer.wait();
        references.push(renderer.with_framebuffer(|f| f.to_srgb8()));
        let mut st = state.lock().unwrap_or_else(|e| e.into_inner());
        st.sides[0].push(a);
        st.sides[1].push(b);
        st.done += 1;
        drop(st);
        wake();
    }
    let mut st = state.lock().unwrap_or_else(|e| e.into_inner());
    let (Some((fa, ma)), Some((fb, mb))) = (
        metrics::flicker_map(&st.sides[0], &references),
        metrics::flicker_map(&st.sides[1], &references),
    ) else {
        st.error = Some("no frames to measure".into());
        return;
    };
    let max = ma
        .iter()
        .chain(&mb)
        .fold(0.0f32, |m, &v| m.max(v))
        .max(1e-6);
    let [w, h] = st.size;
    let color = |m: &[f32]| {
        image::RgbaImage::from_fn(w, h, |x, y| {
            let c = metrics::heat_ramp(m[(y * w + x) as usize] / max);
            image::Rgba([c[0], c[1], c[2], 255])
        })
    };
    st.maps = Some([color(&ma), color(&mb)]);
    st.flicker = Some([fa, fb]);
    st.map_max = max;
    drop(st);
    wake();
}

/// PSNR and FLIP of A and B against the reference.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReferenceMetrics {
    /// PSNR of A, dB.
    pub psnr_a_db: f64,
    /// PSNR of B, dB.
    pub psnr_b_db: f64,
    /// Mean FLIP of A.
    pub flip_a: f64,
    /// Mean FLIP of B.
    pub flip_b: f64,
}

/// The most output pixels per texture cell the inspector's export draws.
pub const MAX_EXPORT_PX_PER_CELL: u32 = 64;

/// The inspector's texture view as saved (see [`Viewer::inspection_picture`]).
#[derive(Clone, Debug)]
pub struct InspectionPicture {
    /// The picture: `side_cells × px_per_cell` pixels on a side.
    pub image: image::RgbaImage,
    /// Cells of the shown level on a side of the window.
    pub side_cells: u32,
    /// Output pixels per cell.
    pub px_per_cell: u32,
}

/// A save that waits for the user's "overwrite?" answer.
#[derive(Clone, Debug, PartialEq)]
pub struct PendingOverwrite {
    /// The file that exists.
    pub path: PathBuf,
    /// Whether it is the view as shown (or filter A's image).
    pub view: bool,
    /// Whether it is the heat map alone (then `view` is ignored).
    pub heat_map: bool,
}

/// The image view's zoom and pan.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImageView {
    /// Physical screen pixels per rendered pixel; `None` fits the image to the panel.
    pub zoom: Option<f32>,
    /// Offset of the image centre from the panel centre, in points.
    pub offset: Vec2,
}

impl Default for ImageView {
    fn default() -> Self {
        Self {
            zoom: None,
            offset: Vec2::ZERO,
        }
    }
}

/// The largest magnification (physical pixels per rendered pixel).
pub const MAX_ZOOM: f32 = 128.0;

/// How the viewer was started.
#[derive(Clone, Debug, Default)]
pub struct ViewOptions {
    /// Overrides the stored scene.
    pub scene: Option<String>,
    /// Overrides filter A.
    pub filter: Option<FilterKind>,
    /// A fixed render size.
    pub size: Option<[u32; 2]>,
    /// Save a screenshot of the window here, then exit.
    pub screenshot: Option<PathBuf>,
    /// Passes to wait for before the screenshot.
    pub after_passes: Option<usize>,
    /// Ignore stored settings (screenshots and tests are reproducible).
    pub ignore_stored_settings: bool,
    /// Open the inspector on this pixel.
    pub inspect: Option<[u32; 2]>,
    /// Run the timing script (camera moves, filter and k switches) and write its figures
    /// here as JSON, then exit.
    pub measure: Option<PathBuf>,
    /// When the process started (the launch time of the measurement).
    pub launched: Option<Instant>,
}

/// The viewer's logic and state.
pub struct Viewer {
    /// What persists.
    pub settings: ViewerSettings,
    /// The scene shown (kept while another one loads, and when a load fails).
    pub scene: Option<LoadedScene>,
    loading: Option<Loading>,
    /// The current view.
    pub camera: Option<Camera>,
    /// The last error, shown until dismissed.
    pub error: Option<String>,
    /// A short message (a file saved), shown in the status bar.
    pub notice: Option<String>,
    /// The panel size in physical pixels, from the last frame.
    pub panel_px: [f32; 2],
    /// The rendered pixels the viewport showed in the last frame (`None`: all of them, or no
    /// image yet): a re-filter renders what is on screen first.
    pub visible_px: Option<PixelRect>,
    job: Option<JobKey>,
    /// When the current job started.
    pub job_started: Option<Instant>,
    /// The current job's generation.
    pub job_generation: u64,
    /// Latency of the last job's first image (seconds from start to the first new version).
    pub first_image_secs: Option<f64>,
    /// Seconds from the start of the current job to its full-resolution centre pass taken
    /// for display (the traced or re-filtered image at one sample per pixel), once it was.
    pub centre_image_secs: Option<f64>,
    /// Seconds from the start of the current job to the pixels on screen at full resolution
    /// taken for display: the centre pass, or of a re-filter told what is shown its
    /// [`PassPart::Shown`](footprint_core::render::PassPart::Shown) part.
    pub shown_image_secs: Option<f64>,
    /// The current job's first image: the presenter's times of its frame (read, encoded,
    /// handed over) and when the UI took it.
    pub first_image_times: Option<(Option<[Instant; 4]>, Instant)>,
    /// The same for the frame that set [`Viewer::shown_image_secs`].
    pub shown_image_times: Option<(Option<[Instant; 4]>, Instant)>,
    presenter: Option<Presenter>,
    /// The last frame taken from the presenter (or encoded synchronously).
    pub frame: Option<DisplayFrame>,
    /// Set when `frame` changed and the textures need an upload.
    pub frame_dirty: bool,
    reference_key: Option<ReferenceKey>,
    reference_image: Option<(u64, image::RgbaImage)>,
    /// PSNR and FLIP against the reference, once both are ready.
    pub metrics: Option<ReferenceMetrics>,
    metrics_for: Option<(u64, u64)>,
    /// Wakes the UI from other threads.
    wake: Arc<dyn Fn() + Send + Sync>,
    /// Render to completion before returning from [`Viewer::update`] (tests, no races).
    pub blocking: bool,
    dialogs: Box<dyn FileDialogs>,
    /// Zoom and pan of the image.
    pub view: ImageView,
    /// Show B while the key is held.
    pub peek_b: bool,
    /// A save waiting for confirmation.
    pub pending_overwrite: Option<PendingOverwrite>,
    /// Set by [`Command::Quit`].
    pub quit_requested: bool,
    /// Forces the next job to trace (drops the G-buffer match by a new renderer).
    force_retrace: bool,
    /// The pixel the inspector shows.
    pub inspected: Option<[u32; 2]>,
    /// A what-if k for the inspected pixel alone.
    pub inspect_k: Option<u32>,
    /// The pyramid level the texture view shows (`None`: the pixel's k).
    pub inspect_level: Option<u32>,
    /// The inspection of [`Viewer::inspected`] with filter A (core's `inspect_pixel`).
    pub inspection: Option<PixelInspection>,
    /// What the texture view draws over the texture.
    pub overlay: Option<InspectorOverlay>,
    /// The texture view's image: a window of one pyramid level, the uv rectangle it covers,
    /// its level, and a change counter for the upload.
    pub level_view: Option<(image::RgbaImage, [f64; 4], u32, u64)>,
    /// Milliseconds the last inspection took (click to data).
    pub inspection_ms: f64,
    /// Show the eight neighbouring pixels' footprints in the texture view.
    pub show_neighbours: bool,
    /// Those footprints, placed next to the inspected one (uv corners).
    pub neighbour_quads: Vec<[[f64; 2]; 4]>,
    /// Output pixels per texture cell in the inspector's saved view (`None`: about 512
    /// pixels on a side).
    pub inspect_export_px_per_cell: Option<u32>,
    /// The inspected hit's uv → pixel map (draws the cells inside the pixel when zoomed).
    pub pixel_map: Option<footprint_core::inspect::UvToPixel>,
    inspection_key: Option<InspectionKey>,
    /// The heat map of filter A's statistic: image, value range (raw units), histogram, and
    /// the (statistic, framebuffer version) it was made for.
    pub heat: Option<HeatMap>,
    heat_pass: (u64, usize),
    /// A heat map being computed off the UI thread: its statistic, the pass it is for, and
    /// where it arrives.
    heat_job: Option<(metrics::Aov, (u64, usize), Receiver<HeatMap>)>,
    /// The shimmer recording (shared with its thread).
    pub shimmer: Option<Arc<Mutex<Shimmer>>>,
    shimmer_stop: Arc<AtomicBool>,
    /// Frames the next shimmer recording takes.
    pub shimmer_frames: usize,
}

/// What an inspection was made for; a different key makes a new one.
#[derive(Clone, Debug, PartialEq)]
struct InspectionKey {
    pixel: [u32; 2],
    render: RenderSettings,
    filter: FilterKind,
    options: footprint_core::filter::FilterOptions,
    level: Option<u32>,
    scene: String,
    neighbours: bool,
}

/// A heat map of one per-pixel statistic, from the framebuffer's statistics (no re-trace).
#[derive(Clone, Debug)]
pub struct HeatMap {
    /// The statistic.
    pub aov: metrics::Aov,
    /// The framebuffer version it shows.
    pub version: u64,
    /// The coloured image (misses black).
    pub image: image::RgbaImage,
    /// The smallest and largest value, raw units; `None` when no pixel has a value (the k
    /// of a filter that reads no pyramid level).
    pub range: Option<(f64, f64)>,
    /// 32 bins: (centre, pixels).
    pub histogram: Vec<(f64, u64)>,
}

impl Viewer {
    /// A viewer with `settings`, waking the UI through `wake`. Starts loading the settings'
    /// scene.
    pub fn new(
        mut settings: ViewerSettings,
        wake: Arc<dyn Fn() + Send + Sync>,
        dialogs: Box<dyn FileDialogs>,
        blocking: bool,
    ) -> Self {
        settings.sanitize();
        let mut v = Self {
            settings,
            scene: None,
            loading: None,
            camera: None,
            error: None,
            notice: None,
            panel_px: [1280.0, 720.0],
            visible_px: None,
            job: None,
            job_started: None,
            job_generation: 0,
            first_image_secs: None,
            first_image_times: None,
            shown_image_times: None,
            centre_image_secs: None,
            shown_image_secs: None,
            presenter: None,
            frame: None,
            frame_dirty: false,
            reference_key: None,
            reference_image: None,
            metrics: None,
            metrics_for: None,
            wake,
            blocking,
            dialogs,
            view: ImageView::default(),
            peek_b: false,
            pending_overwrite: None,
            quit_requested: false,
            force_retrace: false,
            inspected: None,
            inspect_k: None,
            inspect_level: None,
            inspection: None,
            overlay: None,
            level_view: None,
            inspection_ms: 0.0,
            show_neighbours: false,
            neighbour_quads: Vec::new(),
            inspect_export_px_per_cell: None,
            pixel_map: None,
            inspection_key: None,
            heat: None,
            heat_pass: (0, 0),
            heat_job: None,
            shimmer: None,
            shimmer_stop: Arc::new(AtomicBool::new(false)),
            shimmer_frames: 8,
        };
        let spec = v.settings.scene.clone();
        v.begin_load(&spec);
        // A stored scene that no longer loads falls back to the built-in one.
        if v.blocking && v.scene.is_none() && spec != "builtin:checker" {
            v.begin_load("builtin:checker");
        }
        v
    }

    /// Whether a scene is being loaded (the UI shows a spinner).
    pub fn loading(&self) -> Option<(&str, f64)> {
        self.loading
            .as_ref()
            .map(|l| (l.spec.as_str(), l.started.elapsed().as_secs_f64()))
    }

    fn begin_load(&mut self, spec: &str) {
        if self.blocking {
            let result = load_scene(spec);
            self.finish_load(spec, result);
            return;
        }
        let (tx, rx) = std::sync::mpsc::channel();
        let wake = Arc::clone(&self.wake);
        let owned = spec.to_owned();
        std::thread::spawn(move || {
            let _ = tx.send(load_scene(&owned));
            wake();
        });
        self.loading = Some(Loading {
            spec: spec.to_owned(),
            started: Instant::now(),
            result: rx,
        });
    }

    fn finish_load(&mut self, spec: &str, result: Result<LoadedScene, String>) {
        self.loading = None;
        match result {
            Ok(loaded) => {
                self.presenter = None;
                // The previous scene's textures and pyramids (up to gigabytes) are freed on a
                // thread of their own, not in this UI frame.
                if let Some(old) = self.scene.replace(loaded) {
                    drop_elsewhere(old);
                }
                self.settings.scene = spec.to_owned();
                if !spec.starts_with("builtin:") {
                    self.settings.remember_file(spec);
                }
                let aspect = self.aspect();
                let scene = &self.scene.as_ref().expect("just set").scene;
                let scene_warnings = scene.warnings.clone();
                // A stored camera index the scene lacks falls back to its first view.
                if scene.camera(self.settings.camera, aspect).is_none() {
                    self.settings.camera = 0;
                }
                self.camera = scene.camera(self.settings.camera, aspect);
                self.job = None;
                self.frame = None;
                self.reference_key = None;
                self.reference_image = None;
                self.metrics = None;
                self.error = None;
                // What the loader dropped or reduced is said, not hidden.
                self.notice = (!scene_warnings.is_empty()).then(|| scene_warnings.join("; "));
            }
            Err(message) => {
                // The scene shown before stays.
                self.error = Some(message);
                if !spec.starts_with("builtin:") {
                    self.settings.recent_files.retain(|f| f != spec);
                }
            }
        }
    }

    fn aspect(&self) -> f32 {
        let [w, h] = self.render_size();
        w as f32 / h as f32
    }

    /// The size the next job renders at.
    pub fn render_size(&self) -> [u32; 2] {
        self.settings.size.resolve(self.panel_px)
    }

    /// The settings the main job renders with.
    pub fn render_settings(&self) -> Option<RenderSettings> {
        let camera = self.camera.clone()?;
        let [w, h] = self.render_size();
        let mut s = RenderSettings::new(w, h, camera.with_aspect(w as f32 / h as f32));
        s.shading = self.settings.shading;
        s.samples_per_pixel = self.settings.sample_budget;
        Some(s)
    }

    /// Applies one command: the only place state changes.
    pub fn apply(&mut self, command: Command) {
        match command {
            Command::OpenFile => {
                if let Some(path) = self.dialogs.open_gltf() {
                    self.begin_load(&path.to_string_lossy());
                }
            }
            Command::OpenScene(spec) => self.begin_load(&spec),
            Command::ReloadScene => {
                let spec = self.settings.scene.clone();
                self.begin_load(&spec);
            }
            Command::SaveImage => self.save(false, None),
            Command::SaveView => self.save(true, None),
            Command::FrameScene => {
                if let Some(s) = &self.scene {
                    // A loaded scene has triangles, so it has bounds; the unit box is a stand-in.
                    let (lo, hi) = s.scene.bounds().unwrap_or((
                        footprint_core::glam::Vec3::splat(-1.0),
                        footprint_core::glam::Vec3::ONE,
                    ));
                    let fov = self
                        .camera
                        .as_ref()
                        .map_or(45f32.to_radians(), |c| c.vertical_fov_rad);
                    self.camera = Some(Camera::frame_bounds(lo, hi, fov, self.aspect()));
                }
            }
            Command::SceneCamera(i) => {
                if let Some(s) = &self.scene
                    && let Some(c) = s.scene.camera(i, self.aspect())
                {
                    self.settings.camera = i;
                    self.camera = Some(c);
                }
            }
            Command::SetFilterA(f) => self.settings.filter_a = f,
            Command::SetFilterB(f) => self.settings.filter_b = f,
            Command::SwapFilters => {
                std::mem::swap(&mut self.settings.filter_a, &mut self.settings.filter_b);
            }
            Command::FlipAB => {
                self.settings.compare = match self.settings.compare {
                    CompareMode::OnlyA => CompareMode::OnlyB,
                    _ => CompareMode::OnlyA,
                };
            }
            Command::SetCompare(m) => self.settings.compare = m,
            Command::SetShading(s) => self.settings.shading = s,
            Command::SetPixelFilter(p) => self.settings.pixel_filter = p,
            Command::SetK(k) => self.settings.k = k,
            Command::SetFragments(f) => self.settings.fragments = f,
            Command::SetReconstruction(r) => self.settings.reconstruction = r,
            Command::SetSize(s) => self.settings.size = s,
            Command::SetSampleBudget(n) => self.settings.sample_budget = n.clamp(1, 64),
            Command::SetReferenceSamples(n) => self.settings.reference_samples = n.clamp(2, 32),
            Command::SetSplit(t) => {
                if t.is_finite() {
                    self.settings.split = t.clamp(0.0, 1.0);
                }
            }
            Command::SetDifferenceGain(g) => {
                if g.is_finite() {
                    self.settings.difference_gain = g.clamp(1.0, 256.0);
                }
            }
            Command::RenderReference => self.start_reference(),
            Command::ZoomFit => self.view = ImageView::default(),
            Command::ZoomOneToOne => {
                self.view = ImageView {
                    zoom: Some(1.0),
                    offset: Vec2::ZERO,
                }
            }
            Command::ZoomIn => self.zoom_by(2.0, Vec2::ZERO),
            Command::ZoomOut => self.zoom_by(0.5, Vec2::ZERO),
            Command::ZoomAt { factor, cursor } => self.zoom_by(factor, cursor),
            Command::PanImage(delta) => {
                if delta.is_finite() {
                    self.view.offset += delta;
                }
            }
            Command::SetFitZoom(z) => {
                // Turning "fit" into a number the first time the user zooms by hand.
                if self.view.zoom.is_none() && z.is_finite() && z > 0.0 {
                    self.view.zoom = Some(z);
                }
            }
            Command::Orbit { yaw_rad, pitch_rad } => {
                self.move_camera(|c| camera::orbit(c, yaw_rad, pitch_rad));
            }
            Command::PanCamera { right, up } => self.move_camera(|c| camera::pan(c, right, up)),
            Command::Dolly(factor) => self.move_camera(|c| camera::dolly(c, factor)),
            Command::Fly {
                forward,
                right,
                up,
                yaw_rad,
                pitch_rad,
            } => self.move_camera(|c| camera::fly(c, forward, right, up, yaw_rad, pitch_rad)),
            Command::ToggleControls => {
                self.settings.panels.controls = !self.settings.panels.controls;
            }
            Command::ToggleHelp => self.settings.panels.help = !self.settings.panels.help,
            Command::Rerender => {
                self.force_retrace = true;
                self.job = None;
            }
            Command::ConfirmOverwrite(yes) => {
                if let Some(p) = self.pending_overwrite.take()
                    && yes
                {
                    if p.heat_map {
                        self.save_heat_map(Some(p.path));
                    } else {
                        self.save(p.view, Some(p.path));
                    }
                }
            }
            Command::DismissError => self.error = None,
            Command::Inspect(p) => {
                let [w, h] = self.render_size();
                if p[0] < w && p[1] < h {
                    self.inspected = Some(p);
                }
            }
            Command::MoveInspected([dx, dy]) => {
                if let Some([x, y]) = self.inspected {
                    let [w, h] = self.render_size();
                    let nx = (x as i64 + dx as i64).clamp(0, w as i64 - 1) as u32;
                    let ny = (y as i64 + dy as i64).clamp(0, h as i64 - 1) as u32;
                    self.inspected = Some([nx, ny]);
                }
            }
            Command::SetInspectK(k) => self.inspect_k = k,
            Command::SetOverlay(o) => self.settings.overlay = o,
            Command::SetOverlayOpacity(a) => {
                if a.is_finite() {
                    self.settings.overlay_opacity = a.clamp(0.0, 1.0);
                }
            }
            Command::SetInspectLevel(l) => self.inspect_level = l,
            Command::ToggleNeighbours => self.show_neighbours = !self.show_neighbours,
            Command::RecordShimmer(frames) => self.record_shimmer(frames),
            Command::CloseShimmer => {
                self.shimmer_stop.store(true, Ordering::Relaxed);
                self.shimmer = None;
            }
            Command::SaveInspection => self.save_inspection(),
            Command::SaveHeatMap => self.save_heat_map(None),
            Command::SetInspectExportScale(s) => {
                self.inspect_export_px_per_cell = s.map(|s| s.clamp(1, MAX_EXPORT_PX_PER_CELL));
            }
            Command::CloseInspector => {
                self.inspected = None;
                self.inspection = None;
                self.overlay = None;
                self.level_view = None;
                self.inspection_key = None;
            }
            Command::Quit => self.quit_requested = true,
        }
    }

    fn move_camera(&mut self, f: impl FnOnce(&Camera) -> Camera) {
        if let Some(c) = &self.camera {
            let moved = f(c);
            if moved.position.is_finite() && moved.target.is_finite() {
                self.camera = Some(moved);
            }
        }
    }

    fn zoom_by(&mut self, factor: f32, cursor_from_centre: Vec2) {
        if !(factor.is_finite() && factor > 0.0) {
            return;
        }
        let old = self.view.zoom.unwrap_or(1.0);
        let new = (old * factor).clamp(1.0 / 16.0, MAX_ZOOM);
        let f = new / old;
        // Keep the image point under the cursor where it is.
        self.view.offset = cursor_from_centre + (self.view.offset - cursor_from_centre) * f;
        self.view.zoom = Some(new);
    }

    /// Once per UI frame: finishes loads, starts the job the settings ask for, takes the
    /// presenter's frame, follows the reference. Returns whether something visible changed.
    pub fn update(&mut self) -> bool {
        let mut changed = false;
        if let Some(l) = &self.loading {
            match l.result.try_recv() {
                Ok(result) => {
                    let spec = l.spec.clone();
                    self.finish_load(&spec, result);
                    changed = true;
                }
                Err(TryRecvError::Empty) => {}
                Err(TryRecvError::Disconnected) => {
                    let spec = l.spec.clone();
                    self.finish_load(&spec, Err(format!("{spec}: the loader stopped")));
                }
            }
        }
        self.ensure_job();
        if let Some(p) = &self.presenter
            && let Some(frame) = p.take()
        {
            self.take_frame(frame);
            changed = true;
        }
        self.follow_reference();
        changed |= self.follow_inspection();
        changed |= self.follow_heat_map();
        changed
    }

    /// Remakes the heat map when the statistic changes, or when the image does and a pass
    /// has finished (a heat map per tile would cost a pass over the framebuffer each time).
    fn follow_heat_map(&mut self) -> bool {
        let Some(aov) = self.settings.overlay else {
            let had = self.heat.is_some();
            self.heat = None;
            self.heat_job = None;
            return had;
        };
        let mut changed = false;
        // A map computed off the UI thread has arrived.
        if let Some((job_aov, pass, rx)) = &self.heat_job {
            match rx.try_recv() {
                Ok(map) => {
                    if *job_aov == aov {
                        self.heat_pass = *pass;
                        self.heat = Some(map);
                        changed = true;
                    }
                    self.heat_job = None;
                }
                Err(TryRecvError::Empty) => {}
                Err(TryRecvError::Disconnected) => self.heat_job = None,
            }
        }
        let (Some(scene), Some(frame)) = (&self.scene, &self.frame) else {
            return changed;
        };
        let pass = (frame.generation, frame.passes_done);
        // Another statistic: the old map must not stand for it while the new one is made.
        if self.heat.as_ref().is_some_and(|h| h.aov != aov) {
            self.heat = None;
            changed = true;
        }
        let stale = match &self.heat {
            None => true,
            Some(h) => h.version != frame.version && self.heat_pass != pass,
        };
        let pending = self
            .heat_job
            .as_ref()
            .is_some_and(|(a, p, _)| *a == aov && *p == pass);
        if !stale || pending {
            return changed;
        }
        let compute = move |renderer: &Renderer| {
            renderer.with_framebuffer(|fb| {
                let (image, range) = metrics::heat_map(fb, aov);
                HeatMap {
                    aov,
                    version: fb.version(),
                    image,
                    range,
                    histogram: metrics::aov_histogram(fb, aov, 32),
                }
            })
        };
        if self.blocking {
            self.heat_pass = pass;
            self.heat = Some(compute(&scene.renderer));
            return true;
        }
        // Off the UI thread: a 1280 × 720 map takes tens of milliseconds, a frame's budget
        // several times over. The previous map stays shown until this one arrives.
        let (tx, rx) = std::sync::mpsc::channel();
        let renderer = Arc::clone(&scene.renderer);
        let wake = Arc::clone(&self.wake);
        std::thread::spawn(move || {
            if tx.send(compute(&renderer)).is_ok() {
                wake();
            }
        });
        self.heat_job = Some((aov, pass, rx));
        changed
    }

    /// Recomputes the inspection when the pixel, the view or a setting changed: the same
    /// core function as `footprint inspect`, on the renderer's pyramids and footprint region.
    fn follow_inspection(&mut self) -> bool {
        let (Some([x, y]), Some(scene), Some(render)) =
            (self.inspected, &self.scene, self.render_settings())
        else {
            return false;
        };
        let mut options = self.settings.filter_options();
        if let Some(k) = self.inspect_k {
            options.lod = LodChoice::Fixed(k);
        }
        let key = InspectionKey {
            pixel: [x, y],
            render: render.clone(),
            filter: self.settings.filter_a,
            options,
            level: self.inspect_level,
            scene: scene.spec.clone(),
            neighbours: self.show_neighbours,
        };
        if self.inspection_key.as_ref() == Some(&key) {
            return false;
        }
        let start = Instant::now();
        let inspection = inspect_pixel(
            &scene.scene,
            scene.renderer.bvh(),
            &render,
            self.settings.filter_a,
            &options,
            &scene.cache,
            x,
            y,
        );
        self.overlay = inspection.as_ref().and_then(|i| i.overlay());
        self.level_view = inspection.as_ref().and_then(|i| {
            let tex = i.texture.as_ref()?.as_ref()?;
            let k = i.k?;
            let level = self.inspect_level.unwrap_or(k).min(tex.finest_level);
            let o = self.overlay.as_ref()?;
            let centre = o
                .quad
                .iter()
                .fold([0.0, 0.0], |a, p| [a[0] + p[0] * 0.25, a[1] + p[1] * 0.25]);
            let prepared = scene.cache.get(&scene.scene.textures[tex.index]);
            let (wrap_u, wrap_v) = sampler_wraps(&scene.scene, i);
            let (img, rect) = level_window(prepared.pyramid(), level, centre, 256, wrap_u, wrap_v);
            let counter = self.level_view.as_ref().map_or(0, |v| v.3 + 1);
            Some((img, rect, level, counter))
        });
        self.pixel_map = inspection.as_ref().and_then(|i| {
            let h = i.hit.as_ref()?;
            footprint_core::inspect::UvToPixel::new(&scene.scene, &render, h.mesh, h.triangle)
        });
        self.inspection = inspection;
        self.inspection_ms = start.elapsed().as_secs_f64() * 1e3;
        // The neighbours' footprints (cheap: no reference rays beyond one, nearest filter),
        // on the same texture only.
        self.neighbour_quads.clear();
        if self.show_neighbours
            && let (Some(o), Some(Some(tex))) = (
                &self.overlay,
                self.inspection.as_ref().and_then(|i| i.texture.clone()),
            )
        {
            let light = footprint_core::filter::FilterOptions {
                reference_samples_per_axis: 1,
                ..options
            };
            for (dx, dy) in [
                (-1, -1),
                (0, -1),
                (1, -1),
                (-1, 0),
                (1, 0),
                (-1, 1),
                (0, 1),
                (1, 1),
            ] {
                let (nx, ny) = (x as i64 + dx, y as i64 + dy);
                if nx < 0 || ny < 0 {
                    continue;
                }
                let n = inspect_pixel(
                    &scene.scene,
                    scene.renderer.bvh(),
                    &render,
                    FilterKind::Nearest,
                    &light,
                    &scene.cache,
                    nx as u32,
                    ny as u32,
                );
                if let Some(n) = n
                    && n.texture.as_ref().and_then(|t| t.as_ref()).map(|t| t.index)
                        == Some(tex.index)
                    && let Some(f) = &n.footprint
                {
                    self.neighbour_quads.push(o.place_near(f.uv));
                }
            }
        }
        self.inspection_key = Some(key);
        true
    }

    fn take_frame(&mut self, frame: DisplayFrame) {
        // The first image of a job: its first pass complete (the 1/8 pass after a camera
        // move, the re-filtered centre pass after a filter change).
        if let (None, Some(t)) = (self.first_image_secs, self.job_started)
            && frame.generation == self.job_generation
            && frame.passes_done >= 1
        {
            self.first_image_secs = Some(t.elapsed().as_secs_f64());
            self.first_image_times = Some((frame.presenter_times, Instant::now()));
        }
        if let (Some(t), Some(scene)) = (self.job_started, &self.scene)
            && frame.generation == self.job_generation
            && (self.centre_image_secs.is_none() || self.shown_image_secs.is_none())
        {
            let report = scene.renderer.report();
            // The centre pass's shown part (or the whole pass), then all of it.
            let centre = |whole_only: bool| {
                report.passes.iter().position(|p| {
                    p.pass.is_centre_ray() && !(whole_only && p.pass.part == PassPart::Shown)
                })
            };
            let done = |i: Option<usize>| {
                report.generation == frame.generation && i.is_some_and(|i| frame.passes_done > i)
            };
            let now = t.elapsed().as_secs_f64();
            if self.shown_image_secs.is_none() && done(centre(false)) {
                self.shown_image_secs = Some(now);
                self.shown_image_times = Some((frame.presenter_times, Instant::now()));
            }
            if self.centre_image_secs.is_none() && done(centre(true)) {
                self.centre_image_secs = Some(now);
            }
        }
        self.frame = Some(frame);
        self.frame_dirty = true;
    }

    fn ensure_job(&mut self) {
        let (Some(scene), Some(render)) = (&self.scene, self.render_settings()) else {
            return;
        };
        let key = JobKey {
            render,
            filters: [self.settings.filter_a, self.settings.filter_b],
            options: self.settings.filter_options(),
        };
        if self.job.as_ref() == Some(&key) {
            return;
        }
        if self.force_retrace {
            // A fresh renderer has no G-buffer: the job traces from the coarse passes.
            self.force_retrace = false;
            let renderer = Arc::new(new_renderer(
                Arc::clone(&scene.scene),
                Arc::clone(scene.renderer.bvh()),
            ));
            self.scene.as_mut().expect("checked").renderer = renderer;
            self.presenter = None;
        }
        let scene = self.scene.as_ref().expect("checked");
        let filters = key
            .filters
            .iter()
            .map(|f| f.build_shared(&key.options, &scene.cache))
            .collect();
        let shown = self.shown_regions(key.render.width_px, key.render.height_px);
        self.job_generation =
            scene
                .renderer
                .start_filters_showing(key.render.clone(), filters, &shown);
        self.job_started = Some(Instant::now());
        self.first_image_secs = None;
        self.first_image_times = None;
        self.centre_image_secs = None;
        self.shown_image_secs = None;
        self.shown_image_times = None;
        self.job = Some(key);
        if self.blocking {
            scene.renderer.wait();
            let frame = encode_frame(&scene.renderer, None);
            self.take_frame(frame);
        } else if self.presenter.is_none() {
            self.presenter = Some(Presenter::start(
                Arc::clone(&scene.renderer),
                Arc::clone(&self.wake),
            ));
        }
    }

    /// The pixels of A's and of B's image that the viewport shows, for a `width_px` ×
    /// `height_px` render: the visible part of the image, cut at the split line in a split
    /// compare (the column under the line counted on both sides), all of it for the side
    /// shown alone or in a difference, none for the side not shown.
    pub fn shown_regions(&self, width_px: u32, height_px: u32) -> [PixelRect; 2] {
        let whole = PixelRect::whole(width_px, height_px);
        let visible = self.visible_px.map_or(whole, |v| v.intersect(whole));
        let split_px = self.settings.split.clamp(0.0, 1.0) * width_px as f32;
        let columns = |x0: u32, x1: u32| visible.intersect(PixelRect { x0, x1, ..whole });
        match self.settings.compare {
            CompareMode::Split => [
                columns(0, split_px.ceil() as u32),
                columns(split_px.floor() as u32, width_px),
            ],
            CompareMode::OnlyA => [visible, PixelRect::default()],
            CompareMode::OnlyB => [PixelRect::default(), visible],
            CompareMode::Difference => [visible, visible],
        }
    }

    /// The main job's progress and report.
    pub fn progress(&self) -> Option<(Progress, JobReport)> {
        let s = self.scene.as_ref()?;
        Some((s.renderer.progress(), s.renderer.report()))
    }

    /// The reference job's progress, if one was started for the current view.
    pub fn reference_progress(&self) -> Option<Progress> {
        self.reference_key.as_ref()?;
        Some(self.scene.as_ref()?.reference.progress())
    }

    fn reference_key_now(&self) -> Option<ReferenceKey> {
        let mut render = self.render_settings()?;
        render.samples_per_pixel = 1;
        render.coarse_blocks_px = Vec::new();
        Some(ReferenceKey {
            render,
            pixel_filter: self.settings.pixel_filter,
            samples: self.settings.reference_samples,
        })
    }

    fn start_reference(&mut self) {
        let (Some(key), Some(scene)) = (self.reference_key_now(), &self.scene) else {
            return;
        };
        let options = footprint_core::filter::FilterOptions {
            reference_samples_per_axis: key.samples,
            pixel_filter: key.pixel_filter,
            ..self.settings.filter_options()
        };
        let filter = FilterKind::Reference.build_shared(&options, &scene.cache);
        scene.reference.start(key.render.clone(), filter);
        self.reference_key = Some(key);
        self.reference_image = None;
        self.metrics = None;
        self.metrics_for = None;
        if self.blocking {
            scene.reference.wait();
        }
    }

    fn follow_reference(&mut self) {
        let Some(key) = &self.reference_key else {
            return;
        };
        // A camera, size or kernel change makes the reference stale: drop it.
        if self.reference_key_now().as_ref() != Some(key) {
            if let Some(s) = &self.scene {
                s.reference.cancel();
            }
            self.reference_key = None;
            self.reference_image = None;
            self.metrics = None;
            return;
        }
        let Some(scene) = &self.scene else { return };
        let progress = scene.reference.progress();
        if progress.finished && self.reference_image.is_none() {
            let img = scene.reference.with_framebuffer(|fb| fb.to_srgb8());
            self.reference_image = Some((progress.generation, img));
            (self.wake)();
        }
        let Some((ref_gen, reference)) = &self.reference_image else {
            return;
        };
        let main = scene.renderer.progress();
        if !main.finished {
            return;
        }
        let version = scene.renderer.version();
        if self.metrics_for == Some((*ref_gen, version)) {
            return;
        }
        let (a, b) = Self::srgb_sides(scene);
        let psnr = |x| metrics::psnr_rgb8(x, reference).unwrap_or(f64::NAN);
        let flip = |x| metrics::flip_rgb8(x, reference).map_or(f64::NAN, |f| f.mean);
        self.metrics = Some(ReferenceMetrics {
            psnr_a_db: psnr(&a),
            psnr_b_db: psnr(&b),
            flip_a: flip(&a),
            flip_b: flip(&b),
        });
        self.metrics_for = Some((*ref_gen, version));
    }

    /// Colour (linear premultiplied), hit and statistics of pixel (`x`, `y`) of side `b`
    /// (false: A).
    pub fn pixel(&self, x: u32, y: u32, b: bool) -> Option<(Vec4, PixelHit, FilterStats)> {
        let s = self.scene.as_ref()?;
        s.renderer.with_framebuffers(|fbs| {
            let fb = if b { fbs.get(1)? } else { &fbs[0] };
            (x < fb.width_px() && y < fb.height_px())
                .then(|| (fb.color(x, y), fb.hit(x, y), fb.stat(x, y)))
        })
    }

    /// Means of filter A's statistics over the frame (the stats panel).
    pub fn frame_stats(&self) -> Option<Arc<[metrics::FrameStatMeans; 2]>> {
        self.frame.as_ref()?.stats.clone()
    }

    /// The name of each side's filter with its options, for labels and metadata.
    pub fn describe_filter(&self, kind: FilterKind) -> String {
        let s = &self.settings;
        // The point filters have no options, and the reference's samples are not described.
        if kind.point_filter().is_some() || kind == FilterKind::Reference {
            return kind.name().to_owned();
        }
        let mut d = format!("{} ({}", kind.name(), s.pixel_filter.name());
        if kind.reads_k_and_fragments() {
            d += &format!(", k {}, {}", s.k.name(), s.fragments.name());
        }
        if kind.integrates_box() {
            d += &format!(", {} texels", s.reconstruction.name());
        }
        d + ")"
    }

    /// Both sides' framebuffers as exact sRGB images (A, B; B is A for a one-filter job).
    fn srgb_sides(scene: &LoadedScene) -> (image::RgbaImage, image::RgbaImage) {
        scene
            .renderer
            .with_framebuffers(|f| (f[0].to_srgb8(), f.get(1).unwrap_or(&f[0]).to_srgb8()))
    }

    /// The image a save writes: filter A's (`view` false) or the view as shown.
    pub fn image_to_save(&self, view: bool) -> Option<image::RgbaImage> {
        let (a, b) = Self::srgb_sides(self.scene.as_ref()?);
        if !view {
            return Some(a);
        }
        let compare = if self.peek_b {
            CompareMode::OnlyB
        } else {
            self.settings.compare
        };
        let shown = self.compare_image(compare, a, b)?;
        // The heat-map overlay is part of the view as shown: blended as the display blends it.
        match (&self.heat, self.settings.overlay) {
            (Some(h), Some(aov)) if h.aov == aov => {
                metrics::blend_over(&shown, &h.image, self.settings.overlay_opacity)
            }
            _ => Some(shown),
        }
    }

    /// The compare view of the two sides' images.
    fn compare_image(
        &self,
        compare: CompareMode,
        a: image::RgbaImage,
        b: image::RgbaImage,
    ) -> Option<image::RgbaImage> {
        Some(match compare {
            CompareMode::OnlyA => a,
            CompareMode::OnlyB => b,
            CompareMode::Split => {
                let col = (self.settings.split * a.width() as f32).round() as u32;
                metrics::compose_split(&a, &b, col)?
            }
            CompareMode::Difference => {
                let mut out = Vec::new();
                metrics::difference_false_color(
                    a.as_raw(),
                    b.as_raw(),
                    self.settings.difference_gain,
                    &mut out,
                )?;
                image::RgbaImage::from_raw(a.width(), a.height(), out)?
            }
        })
    }

    /// The text metadata written into saved PNGs.
    pub fn metadata(&self, view: bool) -> Vec<(String, String)> {
        let s = &self.settings;
        let cam = self.camera.as_ref().map_or_else(String::new, |c| {
            format!(
                "position {:?} target {:?} vertical_fov_rad {}",
                c.position.to_array(),
                c.target.to_array(),
                c.vertical_fov_rad
            )
        });
        let spp = self
            .progress()
            .map_or(0, |(_, r)| r.samples_per_pixel_done());
        vec![
            (
                "Software".into(),
                format!("footprint {}", env!("CARGO_PKG_VERSION")),
            ),
            ("footprint:scene".into(), s.scene.clone()),
            ("footprint:camera".into(), cam),
            (
                "footprint:filter_a".into(),
                self.describe_filter(s.filter_a),
            ),
            (
                "footprint:filter_b".into(),
                self.describe_filter(s.filter_b),
            ),
            ("footprint:kernel".into(), s.pixel_filter.name().into()),
            ("footprint:k".into(), s.k.name()),
            ("footprint:fragments".into(), s.fragments.name()),
            (
                "footprint:reconstruction".into(),
                s.reconstruction.name().into(),
            ),
            ("footprint:samples_per_pixel".into(), spp.to_string()),
            (
                "footprint:image".into(),
                if view {
                    match (&self.heat, s.overlay) {
                        (Some(_), Some(aov)) => format!(
                            "view as shown ({}) under the heat map of {} at opacity {:.2}",
                            s.compare.label(),
                            aov.name(),
                            s.overlay_opacity
                        ),
                        _ => format!("view as shown ({})", s.compare.label()),
                    }
                } else {
                    "filter A".into()
                },
            ),
        ]
    }

    /// Starts the shimmer recording: `frames` frames of the dolly at half the render size
    /// (each needs its own reference), filters A and B, the reference for the current kernel.
    fn record_shimmer(&mut self, frames: usize) {
        let (Some(scene), Some(mut render)) = (&self.scene, self.render_settings()) else {
            return;
        };
        self.shimmer_stop.store(true, Ordering::Relaxed);
        let frames = frames.clamp(2, 64);
        self.shimmer_frames = frames;
        render.width_px = (render.width_px / 2).max(16);
        render.height_px = (render.height_px / 2).max(16);
        let options = self.settings.filter_options();
        let filters = [
            self.settings.filter_a.build_shared(&options, &scene.cache),
            self.settings.filter_b.build_shared(&options, &scene.cache),
        ];
        let reference = FilterKind::Reference.build_shared(&options, &scene.cache);
        let state = Arc::new(Mutex::new(Shimmer {
            frames,
            size: [render.width_px, render.height_px],
            ..Default::default()
        }));
        let stop = Arc::new(AtomicBool::new(false));
        self.shimmer_stop = Arc::clone(&stop);
        self.shimmer = Some(Arc::clone(&state));
        let loaded = scene.clone();
        let wake = Arc::clone(&self.wake);
        let job = move || {
            record_shimmer(
                &loaded, render, filters, reference, frames, &state, &stop, &*wake,
            )
        };
        if self.blocking {
            job();
        } else {
            std::thread::spawn(job);
        }
    }

    /// The inspector's texture view with its overlays as the saved PNG shows it: a window
    /// framing the footprint (three times its extent, 8 to 256 cells) rather than the view's
    /// whole window, at [`Viewer::inspect_export_px_per_cell`] output pixels per cell.
    pub fn inspection_picture(&self) -> Option<InspectionPicture> {
        let (Some(i), Some(o), Some(_)) = (&self.inspection, &self.overlay, &self.level_view)
        else {
            return None;
        };
        let (Some(scene), Some(Some(tex))) = (&self.scene, &i.texture) else {
            return None;
        };
        let level = self.level_view.as_ref().map_or(0, |v| v.2);
        let cells = (1u64 << level) as f64;
        let (lo, hi) = o.quad.iter().fold(
            ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]),
            |(lo, hi), p| {
                (
                    [lo[0].min(p[0]), lo[1].min(p[1])],
                    [hi[0].max(p[0]), hi[1].max(p[1])],
                )
            },
        );
        let extent = ((hi[0] - lo[0]).max(hi[1] - lo[1]) * cells * 3.0).ceil();
        let side = if extent.is_finite() {
            extent.clamp(8.0, 256.0) as u32
        } else {
            64
        };
        let centre = [(lo[0] + hi[0]) * 0.5, (lo[1] + hi[1]) * 0.5];
        let prepared = scene.cache.get(&scene.scene.textures[tex.index]);
        let (wrap_u, wrap_v) = sampler_wraps(&scene.scene, i);
        let (window, window_uv) = footprint_core::inspect::level_window(
            prepared.pyramid(),
            level,
            centre,
            side,
            wrap_u,
            wrap_v,
        );
        let scale = self
            .inspect_export_px_per_cell
            .unwrap_or((512 / window.width().max(1)).max(1))
            .clamp(1, MAX_EXPORT_PX_PER_CELL);
        let picture = footprint_core::inspect::draw_overlay(
            &window,
            window_uv,
            o,
            &self.neighbour_quads,
            scale,
        );
        Some(InspectionPicture {
            image: picture,
            side_cells: window.width(),
            px_per_cell: scale,
        })
    }

    /// Writes the inspection as JSON (what `footprint inspect` prints for the pixel) next to
    /// the texture view's PNG with its overlays.
    fn save_inspection(&mut self) {
        let (Some(i), Some(_), Some(_)) = (&self.inspection, &self.overlay, &self.level_view)
        else {
            self.error = Some("no textured pixel inspected".into());
            return;
        };
        let [x, y] = i.pixel;
        let Some(path) = self
            .dialogs
            .save_png(&format!("footprint-pixel-{x}-{y}.png"))
        else {
            return;
        };
        let json_path = path.with_extension("json");
        let Some(InspectionPicture { image: picture, .. }) = self.inspection_picture() else {
            return;
        };
        let Some(i) = &self.inspection else {
            return;
        };
        let json = match serde_json::to_value(i).and_then(|v| serde_json::to_string_pretty(&v)) {
            Ok(j) => j,
            Err(e) => {
                self.error = Some(format!("inspection to JSON: {e}"));
                return;
            }
        };
        let result = export::write_png(&path, &picture, &self.metadata(false)).and_then(|()| {
            crate::cli::render::write_atomically(&json_path, true, |w| {
                use std::io::Write as _;
                w.write_all(json.as_bytes())?;
                Ok(())
            })
        });
        match result {
            Ok(()) => {
                self.notice = Some(format!(
                    "saved {} and {}",
                    path.display(),
                    json_path.display()
                ))
            }
            Err(e) => self.error = Some(format!("{e:#}")),
        }
    }

    fn save(&mut self, view: bool, confirmed: Option<PathBuf>) {
        let path = match confirmed {
            Some(p) => p,
            None => {
                let name = if view {
                    "footprint-view.png"
                } else {
                    "footprint.png"
                };
                let Some(p) = self.dialogs.save_png(name) else {
                    return;
                };
                if p.exists() {
                    // Never overwrite without asking.
                    self.pending_overwrite = Some(PendingOverwrite {
                        path: p,
                        view,
                        heat_map: false,
                    });
                    return;
                }
                p
            }
        };
        let Some(img) = self.image_to_save(view) else {
            self.error = Some("nothing rendered yet to save".into());
            return;
        };
        match export::write_png(&path, &img, &self.metadata(view)) {
            Ok(()) => self.notice = Some(format!("saved {}", path.display())),
            Err(e) => self.error = Some(format!("{e:#}")),
        }
    }

    /// Saves the heat map alone (its colours, at render resolution, no image under it) as
    /// PNG, asking before it replaces a file; the metadata names the statistic and its
    /// value range.
    fn save_heat_map(&mut self, confirmed: Option<PathBuf>) {
        let Some(heat) = self.heat.clone() else {
            self.error = Some("no heat map shown: choose an overlay first".into());
            return;
        };
        let path = match confirmed {
            Some(p) => p,
            None => {
                let Some(p) = self
                    .dialogs
                    .save_png(&format!("footprint-heat-{}.png", heat.aov.name()))
                else {
                    return;
                };
                if p.exists() {
                    self.pending_overwrite = Some(PendingOverwrite {
                        path: p,
                        view: false,
                        heat_map: true,
                    });
                    return;
                }
                p
            }
        };
        let mut text = self.metadata(false);
        for (k, v) in &mut text {
            if k == "footprint:image" {
                *v = match heat.range {
                    Some((lo, hi)) => {
                        format!("heat map of {} (filter A), {lo} to {hi}", heat.aov.name())
                    }
                    None => format!(
                        "heat map of {} (filter A): no pixel has a value",
                        heat.aov.name()
                    ),
                };
            }
        }
        match export::write_png(&path, &heat.image, &text) {
            Ok(()) => self.notice = Some(format!("saved {}", path.display())),
            Err(e) => self.error = Some(format!("{e:#}")),
        }
    }

    /// Whether `path` names a file the viewer opens (a dropped file).
    pub fn is_scene_file(path: &Path) -> bool {
        path.extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| e.eq_ignore_ascii_case("gltf") || e.eq_ignore_ascii_case("glb"))
    }
}

/// Runs the viewer window until it is closed.
pub fn run(options: ViewOptions) -> anyhow::Result<()> {
    app::run_native(options)
}

#[cfg(test)]
mod tests {
    use super::*;
    use footprint_core::filter::FilterKind;
    use footprint_core::render::RenderSettings;

    /// What the UI's upload does with a frame: a whole new image when the size changes,
    /// otherwise the presenter's band of changed rows written into the texture it holds.
    fn apply(shown: &mut Option<egui::ColorImage>, frame: &DisplayFrame) {
        match (shown.as_mut(), &frame.changed_rows) {
            (Some(s), Some(rows)) if s.size == frame.a.size => {
                let w = s.size[0];
                match &frame.bands {
                    Some([band, _]) => {
                        assert_eq!(band.size, [w, rows.len()]);
                        s.pixels[rows.start * w..rows.end * w].copy_from_slice(&band.pixels);
                    }
                    None => assert!(rows.is_empty(), "rows {rows:?} listed without a band"),
                }
            }
            _ => *shown = Some(egui::ColorImage::clone(&frame.a)),
        }
    }

    /// builtin:checker and a renderer on a pool of one thread (tiles in a fixed order).
    fn checker_on_one_thread() -> (Arc<Scene>, Renderer) {
        let scene = Arc::new(Scene::load("builtin:checker").unwrap());
        let bvh = Arc::new(Bvh::build(&scene));
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let renderer = Renderer::with_pool(scene.clone(), bvh, Some(Arc::new(pool)));
        (scene, renderer)
    }

    #[test]
    fn partial_frames_rebuild_the_whole_image() {
        // The presenter's frames, some of them never taken (the UI was busy), applied the
        // way the UI uploads them: the texture ends equal to a whole encode of the finished
        // image, and every frame's rows outside its changed range equal the last frame's.
        let (scene, renderer) = checker_on_one_thread();
        let camera = scene.camera(0, 1.5).unwrap();
        let mut settings = RenderSettings::new(96, 64, camera);
        settings.tile_blocks = 4;
        settings.samples_per_pixel = 2;
        let mut shown: Option<egui::ColorImage> = None;
        let mut last: Option<DisplayFrame> = None;
        let mut untaken: Option<DisplayFrame> = None;
        let mut sizes = std::collections::BTreeSet::new();
        for (job, filter) in [FilterKind::Bilinear, FilterKind::Quadtree]
            .into_iter()
            .enumerate()
        {
            renderer.start(settings.clone(), filter.build());
            for i in 0.. {
                let finished = renderer.progress().finished;
                let frame = encode_frame(&renderer, last.as_ref());
                if let (Some(l), Some(rows)) = (&last, &frame.changed_rows) {
                    let w = frame.a.size[0];
                    for y in (0..frame.a.size[1]).filter(|y| !rows.contains(y)) {
                        assert_eq!(
                            frame.a.pixels[y * w..(y + 1) * w],
                            l.a.pixels[y * w..(y + 1) * w],
                            "job {job}, frame {i}, row {y} changed outside {rows:?}"
                        );
                    }
                }
                sizes.insert(frame.a.size);
                last = Some(frame.clone());
                let frame = match untaken.take() {
                    Some(u) => frame.after_untaken(&u),
                    None => frame,
                };
                // Every third frame is replaced before the UI takes it.
                if i % 3 == 1 {
                    untaken = Some(frame);
                } else {
                    apply(&mut shown, &frame);
                }
                if finished {
                    break;
                }
                std::thread::sleep(Duration::from_millis(1));
            }
        }
        if let Some(u) = untaken.take() {
            apply(&mut shown, &u);
        }
        let whole = encode_frame(&renderer, None);
        assert_eq!(whole.block_px, 1);
        assert_eq!(shown.unwrap().pixels, whole.a.pixels);
        // The last frame's statistics, kept from frame to frame while the framebuffers'
        // `stats_id` stayed (through the jittered pass), are those of the finished image.
        let last = last.unwrap();
        assert!(last.stats.is_some());
        assert_eq!(last.stats, whole.stats);
        assert_eq!(last.stats_ids, whole.stats_ids);
        // Whole images went out at the full size, or at a coarse pass's block resolution.
        let coarse = [[12, 8], [24, 16], [48, 32]];
        assert!(
            sizes.iter().all(|s| *s == [96, 64] || coarse.contains(s)),
            "{sizes:?}"
        );
    }

    /// A filter that holds every full-resolution sample until the test opens the gate, so
    /// the job stops between its coarse pass and its first full-resolution tile.
    struct Gate(std::sync::Mutex<bool>, std::sync::Condvar);

    impl footprint_core::filter::TextureFilter for Gate {
        fn name(&self) -> &str {
            "gate"
        }

        fn sample(
            &self,
            r: &footprint_core::filter::SampleRequest<'_>,
        ) -> footprint_core::filter::FilterSample {
            if r.region_side_px <= 1.0 {
                let mut open = self.0.lock().unwrap();
                while !*open {
                    open = self.1.wait(open).unwrap();
                }
            }
            footprint_core::filter::FilterSample::point(Vec4::new(r.uv.x as f32, 0.5, 0.0, 1.0), 1)
        }
    }

    /// A filter whose coarse samples wait at one gate once `free` of them have run, and whose
    /// full-resolution samples wait at another: the job stops inside its coarse pass with
    /// some of its tiles written, then before its first full-resolution tile.
    struct Staged {
        free: usize,
        coarse_calls: std::sync::atomic::AtomicUsize,
        coarse: Gate,
        fine: Gate,
    }

    impl Gate {
        fn new() -> Self {
            Gate(std::sync::Mutex::new(false), std::sync::Condvar::new())
        }

        fn wait(&self) {
            let mut open = self.0.lock().unwrap();
            while !*open {
                open = self.1.wait(open).unwrap();
            }
        }

        fn open(&self) {
            *self.0.lock().unwrap() = true;
            self.1.notify_all();
        }
    }

    impl footprint_core::filter::TextureFilter for Staged {
        fn name(&self) -> &str {
            "staged"
        }

        fn sample(
            &self,
            r: &footprint_core::filter::SampleRequest<'_>,
        ) -> footprint_core::filter::FilterSample {
            if r.region_side_px > 1.0 {
                if self.coarse_calls.fetch_add(1, Ordering::SeqCst) >= self.free {
                    self.coarse.wait();
                }
            } else {
                self.fine.wait();
            }
            footprint_core::filter::FilterSample::point(Vec4::new(r.uv.x as f32, 0.5, 0.0, 1.0), 1)
        }
    }

    #[test]
    fn statistics_means_summed_in_bands_equal_one_pass() {
        // Two bands and a part; one filter (B is A) and two. (Bands of per-block
        // statistics are core's `the_statistics_of_a_coarse_pass_read_per_block_…` test.)
        let (scene, renderer) = checker_on_one_thread();
        let mut settings =
            RenderSettings::new(64, 2 * STATS_BAND_ROWS + 13, scene.camera(0, 1.5).unwrap());
        settings.tile_blocks = 4;
        let one_pass = |fbs: &[Framebuffer]| {
            [
                metrics::frame_stat_means(&fbs[0]),
                metrics::frame_stat_means(fbs.get(1).unwrap_or(&fbs[0])),
            ]
        };
        for filters in [
            vec![FilterKind::Quadtree.build()],
            vec![FilterKind::Quadtree.build(), FilterKind::Ewa.build()],
        ] {
            let n = filters.len();
            renderer.start_filters(settings.clone(), filters);
            assert!(renderer.wait().finished);
            let (ids, means) = frame_stats(&renderer, None);
            let (want_ids, want) = renderer.with_framebuffers(|fbs| {
                (
                    [0, 1].map(|i| fbs.get(i).unwrap_or(&fbs[0]).stats_id()),
                    one_pass(fbs),
                )
            });
            assert_eq!(ids, want_ids, "{n} filters");
            assert_eq!(*means, want, "{n} filters");
            assert!(means[0].hit_pixels > 0 && means[1].cells_read > 0.0);
        }
    }

    #[test]
    fn a_kept_sides_image_is_not_encoded_again() {
        // A k switch re-filters A; bilinear B does not read k, so the job keeps B's image:
        // the presenter copies and encodes only A's rows, and B's image is the last one.
        let (scene, renderer) = checker_on_one_thread();
        let mut settings = RenderSettings::new(96, 64, scene.camera(0, 1.5).unwrap());
        settings.tile_blocks = 4;
        let quadtree = |lod| {
            FilterKind::Quadtree.build_with(&footprint_core::filter::FilterOptions {
                lod,
                ..Default::default()
            })
        };
        let b = FilterKind::Bilinear.build();
        renderer.start_filters(
            settings.clone(),
            vec![quadtree(LodChoice::default()), b.clone()],
        );
        assert!(renderer.wait().finished);
        let before = encode_frame(&renderer, None);
        renderer.start_filters(settings, vec![quadtree(LodChoice::Fixed(2)), b]);
        assert!(renderer.wait().finished);
        let after = encode_frame(&renderer, Some(&before));
        assert!(Arc::ptr_eq(&after.b, &before.b), "B was encoded again");
        assert!(!Arc::ptr_eq(&after.a, &before.a));
        assert_eq!(after.changed_rows, Some(0..64));
        // Both equal a whole encode of the framebuffers.
        let whole = encode_frame(&renderer, None);
        assert_eq!(after.a.pixels, whole.a.pixels);
        assert_eq!(after.b.pixels, whole.b.pixels);
        assert_ne!(after.a.pixels, before.a.pixels, "A was re-filtered");
    }

    #[test]
    fn the_means_of_a_side_whose_statistics_stayed_are_reused() {
        let fbs = [
            Framebuffer::new(8, 4, Vec4::ZERO),
            Framebuffer::new(8, 4, Vec4::ZERO),
        ];
        let fresh = [
            metrics::frame_stat_means(&fbs[0]),
            metrics::frame_stat_means(&fbs[1]),
        ];
        let marked = metrics::FrameStatMeans {
            cells_read: 7.0,
            ..Default::default()
        };
        // A's id is the one the known means were computed for, B's is not.
        let known = Some((
            [fbs[0].stats_id(), fbs[1].stats_id() + 1_000_000],
            Arc::new([marked.clone(), marked.clone()]),
        ));
        let (ids, means) = stats_of(&fbs, known);
        assert_eq!(ids, [fbs[0].stats_id(), fbs[1].stats_id()]);
        let means = means();
        assert_eq!(means[0], marked, "A's means were kept");
        assert_eq!(means[1], fresh[1], "B's were computed");
        // Nothing known: both computed.
        let (_, means) = stats_of(&fbs, None);
        assert_eq!(*means(), fresh);
    }

    #[test]
    fn the_presenter_brings_a_finished_jobs_statistics_after_its_image() {
        // The presenter hands each pass's image over first and computes the statistics
        // means after (they hold the renderer's lock): once the job is done the UI must
        // still end with the means of the finished framebuffers, whether it took the last
        // image before or after they were computed.
        let (scene, renderer) = checker_on_one_thread();
        let renderer = Arc::new(renderer);
        // One sample per pixel: the last pass (the centre pass) changes the statistics, so
        // its frame goes out with the means from before it. The frames are taken as soon
        // as they are handed over. (The job's end is news of its own, which here mostly
        // brings a frame after the means; when nothing follows, the presenter sends them
        // with the same images.)
        let mut settings = RenderSettings::new(96, 64, scene.camera(0, 1.5).unwrap());
        settings.samples_per_pixel = 1;
        let generation = renderer.start(settings, FilterKind::Quadtree.build());
        let presenter = Presenter::start(Arc::clone(&renderer), Arc::new(|| {}));
        let waited = Instant::now();
        let mut shown: Option<DisplayFrame> = None;
        loop {
            if let Some(f) = presenter.take() {
                shown = Some(f);
            }
            if let Some(f) = &shown
                && f.generation == generation
                && renderer.progress().finished
            {
                let (ids, means) = frame_stats(&renderer, None);
                if f.stats_ids == ids {
                    assert_eq!(f.stats.as_deref(), Some(&*means));
                    assert!(means[0].cells_read > 0.0);
                    break;
                }
            }
            assert!(
                waited.elapsed() < Duration::from_secs(20),
                "the finished job's statistics never came"
            );
            std::thread::yield_now();
        }
    }

    #[test]
    fn the_presenter_hands_over_a_coarse_pass_once_it_is_done_and_wakes_the_ui() {
        let (scene, renderer) = checker_on_one_thread();
        let renderer = Arc::new(renderer);
        // The 1/8 pass of 100 × 60: 13 × 8 blocks in tiles of 2 × 2 blocks, 28 tiles; two
        // of them (8 samples) are written before the gate holds the pass.
        let mut settings = RenderSettings::new(100, 60, scene.camera(0, 1.5).unwrap());
        settings.coarse_blocks_px = vec![8];
        settings.tile_blocks = 2;
        let staged = Arc::new(Staged {
            free: 8,
            coarse_calls: Default::default(),
            coarse: Gate::new(),
            fine: Gate::new(),
        });
        let version = renderer.version();
        let generation = renderer.start(settings, staged.clone());
        let wakes = Arc::new(std::sync::atomic::AtomicUsize::new(0));
        let counter = Arc::clone(&wakes);
        let presenter = Presenter::start(
            Arc::clone(&renderer),
            Arc::new(move || {
                counter.fetch_add(1, Ordering::SeqCst);
            }),
        );
        let waited = Instant::now();
        while staged.coarse_calls.load(Ordering::SeqCst) <= 8 || renderer.version() <= version {
            assert!(
                waited.elapsed() < Duration::from_secs(20),
                "the pass never started"
            );
            std::thread::sleep(Duration::from_millis(1));
        }
        // Tiles of the coarse pass are in, but the pass is not done: nothing is handed over
        // (the old image stays) and the UI is not woken to paint.
        std::thread::sleep(Duration::from_millis(150));
        assert!(presenter.take().is_none());
        assert_eq!(wakes.load(Ordering::SeqCst), 0);
        staged.coarse.open();
        let waited = Instant::now();
        let frame = loop {
            if let Some(f) = presenter.take() {
                break f;
            }
            assert!(
                waited.elapsed() < Duration::from_secs(20),
                "no frame after the pass"
            );
            std::thread::sleep(Duration::from_millis(1));
        };
        // The finished pass, and the UI woken for it. (At its block resolution unless a
        // full-resolution tile of background, which asks the filter nothing and so passes
        // the gate, came in first: `a_finished_coarse_pass_is_encoded_at_its_block_resolution`
        // checks the resolution.)
        assert_eq!(frame.generation, generation);
        assert_eq!(frame.passes_done, 1);
        assert!(
            [(8, [13, 8]), (1, [100, 60])].contains(&(frame.block_px, frame.a.size)),
            "{:?}",
            (frame.block_px, frame.a.size)
        );
        // And it holds the pass's pixels, not the background (the coarse passes once wrote
        // no tile: `coarse_passes_and_the_refilter_preview_write_their_blocks_before_the_centre_pass`).
        let green = footprint_core::texture::encode_srgb8(Vec4::new(0.0, 0.5, 0.0, 1.0))[1];
        let shaded = frame.a.pixels.iter().filter(|c| c.g() == green).count();
        assert!(
            shaded * 4 > frame.a.pixels.len(),
            "{shaded} of {} pixels are the filter's",
            frame.a.pixels.len()
        );
        while wakes.load(Ordering::SeqCst) == 0 {
            assert!(
                waited.elapsed() < Duration::from_secs(20),
                "the UI was not woken"
            );
            std::thread::sleep(Duration::from_millis(1));
        }
        staged.fine.open();
        renderer.wait();
    }

    /// A filter that answers its first `free` calls and then waits for its gate.
    struct Counted {
        free: usize,
        calls: std::sync::atomic::AtomicUsize,
        gate: Gate,
    }

    impl footprint_core::filter::TextureFilter for Counted {
        fn name(&self) -> &str {
            "counted"
        }

        fn sample(
            &self,
            r: &footprint_core::filter::SampleRequest<'_>,
        ) -> footprint_core::filter::FilterSample {
            if self.calls.fetch_add(1, Ordering::SeqCst) >= self.free {
                self.gate.wait();
            }
            footprint_core::filter::FilterSample::point(Vec4::new(r.uv.x as f32, 0.5, 0.0, 1.0), 1)
        }
    }

    #[test]
    fn the_presenter_hands_over_a_refilters_parts_only_when_each_is_done() {
        let (scene, renderer) = checker_on_one_thread();
        let renderer = Arc::new(renderer);
        let (w, h) = (100u32, 60u32);
        let mut settings = RenderSettings::new(w, h, scene.camera(0, 1.5).unwrap());
        settings.coarse_blocks_px = vec![8];
        settings.tile_blocks = 2;
        renderer.start(settings.clone(), FilterKind::Bilinear.build());
        renderer.wait();
        let gbuffer = renderer.gbuffer().expect("a traced job keeps its hits");
        // The preview asks the filter once per block whose centre pixel hit; then two tiles
        // (2 × 2 pixels each) of the shown part pass before the gate holds it.
        let b = footprint_core::render::REFILTER_PREVIEW_BLOCK_PX;
        let preview_calls = (0..h.div_ceil(b))
            .flat_map(|by| (0..w.div_ceil(b)).map(move |bx| (bx, by)))
            .filter(|&(bx, by)| {
                let (px, py) = ((bx * b + b / 2).min(w - 1), (by * b + b / 2).min(h - 1));
                gbuffer.hits[(py * w + px) as usize].is_some()
            })
            .count();
        drop(gbuffer);
        let counted = Arc::new(Counted {
            free: preview_calls + 8,
            calls: Default::default(),
            gate: Gate::new(),
        });
        let shown = [PixelRect {
            x1: 50,
            ..PixelRect::whole(w, h)
        }];
        let generation = renderer.start_filters_showing(settings, vec![counted.clone()], &shown);
        let presenter = Presenter::start(Arc::clone(&renderer), Arc::new(|| {}));
        let next_frame = |what: &str| {
            let waited = Instant::now();
            loop {
                if let Some(f) = presenter.take() {
                    break f;
                }
                assert!(
                    waited.elapsed() < Duration::from_secs(20),
                    "no frame: {what}"
                );
                std::thread::sleep(Duration::from_millis(1));
            }
        };
        // The preview, finished.
        let preview = next_frame("the preview");
        assert_eq!((preview.generation, preview.passes_done), (generation, 1));
        // The shown part has tiles in but is not done: longer than the presenter's pause
        // between tile frames passes with nothing handed over.
        let waited = Instant::now();
        while counted.calls.load(Ordering::SeqCst) <= preview_calls + 8 {
            assert!(
                waited.elapsed() < Duration::from_secs(20),
                "the shown part never began"
            );
            std::thread::sleep(Duration::from_millis(1));
        }
        std::thread::sleep(TILE_FRAME_INTERVAL * 2);
        assert!(
            presenter.take().is_none(),
            "a tile frame of the shown part went out"
        );
        counted.gate.open();
        let frame = next_frame("the shown part");
        assert_eq!(frame.generation, generation);
        assert!(frame.passes_done >= 2, "{}", frame.passes_done);
        renderer.wait();
    }

    #[test]
    fn a_finished_coarse_pass_is_encoded_at_its_block_resolution() {
        let scene = Arc::new(Scene::load("builtin:checker").unwrap());
        let bvh = Arc::new(Bvh::build(&scene));
        let renderer = Renderer::new(scene.clone(), bvh);
        let mut settings = RenderSettings::new(100, 60, scene.camera(0, 1.5).unwrap());
        settings.coarse_blocks_px = vec![8];
        let gate = Arc::new(Gate(
            std::sync::Mutex::new(false),
            std::sync::Condvar::new(),
        ));
        renderer.start(settings, gate.clone());
        while renderer.progress().passes_done < 1 {
            std::thread::sleep(Duration::from_millis(1));
        }
        let frame = encode_frame(&renderer, None);
        // ⌈100 / 8⌉ × ⌈60 / 8⌉ blocks, each the colour of its top-left pixel.
        assert_eq!((frame.block_px, frame.a.size), (8, [13, 8]));
        let fb = renderer.with_framebuffer(Clone::clone);
        for by in 0..8 {
            for bx in 0..13 {
                let [r, g, b, a] =
                    footprint_core::texture::encode_srgb8_fast(fb.color(bx * 8, by * 8));
                assert_eq!(
                    frame.a.pixels[(by * 13 + bx) as usize],
                    egui::Color32::from_rgba_unmultiplied(r, g, b, a)
                );
            }
        }
        *gate.0.lock().unwrap() = true;
        gate.1.notify_all();
        renderer.wait();
        let frame = encode_frame(&renderer, Some(&frame));
        assert_eq!((frame.block_px, frame.a.size), (1, [100, 60]));
        assert_eq!(frame.changed_rows, None);
    }
}
