//! The viewer's logic: [`Viewer`] owns the loaded scene, the renderer and the presenting
//! thread, and [`Viewer::apply`] is the only place its state changes. It knows no widget, so
//! tests drive it directly; the window (`super::ui`) reads it and sends [`Command`]s.
//!
//! This file holds the state and its vocabulary (what a heat map, a reference, a shimmer
//! recording and a pending save are), the loading of a scene and the main job. What the
//! viewer does with the inspection, the heat map, the reference, the shimmer recording and
//! the saves stands in a file of each (`inspection.rs`, `heat_map.rs`, `reference.rs`,
//! `shimmer.rs`, `saving.rs`), each an `impl Viewer` that this file does not import.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, TryRecvError};
use std::sync::{Arc, Mutex};
use std::time::Instant;

use footprint_core::camera::{self, Camera};
use footprint_core::filter::{ANISO_MAX_ANISOTROPY_CHOICES, FilterKind, FilterStats, PixelFilter};
use footprint_core::glam::{Vec2, Vec4};
use footprint_core::inspect::view::MAX_EXPORT_PX_PER_CELL;
use footprint_core::inspect::{InspectorOverlay, PixelInspection};
use footprint_core::metrics;
use footprint_core::render::{JobReport, PassPart, PixelHit, PixelRect, Progress, RenderSettings};

use super::command::Command;
use super::dialogs::FileDialogs;
use super::file_browser::{DialogRequest, FileBrowser};
use super::image_view::{ImageView, MAX_ZOOM, MIN_ZOOM};
use super::presenter::{DisplayFrame, Presenter, encode_frame};
use super::scene_loading::{LoadedScene, Loading, drop_elsewhere, load_scene, new_renderer};
use super::settings::{CompareMode, ViewerSettings};

/// What the current main job was started for; a different key starts a new job (the
/// renderer itself decides whether it re-filters its G-buffer or traces).
#[derive(Clone, Debug, PartialEq)]
pub(super) struct JobKey {
    render: RenderSettings,
    filters: [FilterKind; 2],
    options: footprint_core::filter::FilterOptions,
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

/// What the reference was rendered for.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct ReferenceKey {
    pub(super) render: RenderSettings,
    pub(super) pixel_filter: PixelFilter,
    pub(super) samples: u32,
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

/// A save that waits for the user's "overwrite?" answer.
#[derive(Clone, Debug, PartialEq)]
pub struct PendingOverwrite {
    /// The file that exists.
    pub path: PathBuf,
    /// What was to be written there.
    pub request: DialogRequest,
}

/// What an inspection was made for; a different key makes a new one.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct InspectionKey {
    pub(super) pixel: [u32; 2],
    pub(super) render: RenderSettings,
    pub(super) filter: FilterKind,
    pub(super) options: footprint_core::filter::FilterOptions,
    pub(super) level: Option<u32>,
    pub(super) scene: String,
    pub(super) neighbours: bool,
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

/// How the viewer was started.
#[derive(Clone, Debug, Default)]
pub struct ViewOptions {
    /// Overrides the stored scene.
    pub scene: Option<String>,
    /// Overrides filter A.
    pub filter: Option<FilterKind>,
    /// Overrides the aniso filter's maximum anisotropy.
    pub max_anisotropy: Option<u32>,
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

/// The viewer's logic and state. Its fields are private to `viewer` (the window under `ui/`
/// reads them to draw); from outside, the state is read through the named accessors
/// ([`Viewer::settings()`], [`Viewer::error()`], [`Viewer::inspection()`], …) and changed only
/// by [`Viewer::apply`].
pub struct Viewer {
    /// What persists.
    pub(super) settings: ViewerSettings,
    /// The scene shown (kept while another one loads, and when a load fails).
    pub(super) scene: Option<LoadedScene>,
    pub(super) loading: Option<Loading>,
    /// The current view.
    pub(super) camera: Option<Camera>,
    /// The last error, shown until dismissed.
    pub(super) error: Option<String>,
    /// A short message (a file saved), shown in the status bar.
    pub(super) notice: Option<String>,
    /// The panel size in physical pixels, from the last frame.
    pub(super) panel_px: [f32; 2],
    /// The rendered pixels the viewport showed in the last frame (`None`: all of them, or no
    /// image yet): a re-filter renders what is on screen first.
    pub(super) visible_px: Option<PixelRect>,
    pub(super) job: Option<JobKey>,
    /// When the current job started.
    pub(super) job_started: Option<Instant>,
    /// The current job's generation.
    pub(super) job_generation: u64,
    /// Latency of the last job's first image (seconds from start to the first new version).
    pub(super) first_image_secs: Option<f64>,
    /// Seconds from the start of the current job to its full-resolution centre pass taken
    /// for display (the traced or re-filtered image at one sample per pixel), once it was.
    pub(super) centre_image_secs: Option<f64>,
    /// Seconds from the start of the current job to the pixels on screen at full resolution
    /// taken for display: the centre pass, or of a re-filter told what is shown its
    /// [`PassPart::Shown`](footprint_core::render::PassPart::Shown) part.
    pub(super) shown_image_secs: Option<f64>,
    /// The current job's first image: the presenter's times of its frame (read, encoded,
    /// handed over) and when the UI took it.
    pub(super) first_image_times: Option<(Option<[Instant; 4]>, Instant)>,
    /// The same for the frame that set [`Viewer::shown_image_secs`].
    pub(super) shown_image_times: Option<(Option<[Instant; 4]>, Instant)>,
    pub(super) presenter: Option<Presenter>,
    /// The last frame taken from the presenter (or encoded synchronously).
    pub(super) frame: Option<DisplayFrame>,
    /// Set when `frame` changed and the textures need an upload.
    pub(super) frame_dirty: bool,
    pub(super) reference_key: Option<ReferenceKey>,
    pub(super) reference_image: Option<(u64, image::RgbaImage)>,
    /// PSNR and FLIP against the reference, once both are ready.
    pub(super) metrics: Option<ReferenceMetrics>,
    pub(super) metrics_for: Option<(u64, u64)>,
    /// Wakes the UI from other threads.
    pub(super) wake: Arc<dyn Fn() + Send + Sync>,
    /// Render to completion before returning from [`Viewer::update`] (tests, no races).
    pub(super) blocking: bool,
    pub(super) dialogs: Box<dyn FileDialogs>,
    /// Zoom and pan of the image.
    pub(super) view: ImageView,
    /// Show B while the key is held.
    pub(super) peek_b: bool,
    /// A save waiting for confirmation.
    pub(super) pending_overwrite: Option<PendingOverwrite>,
    /// The in-window file dialog, while one is open (where the native one cannot open).
    pub(super) file_browser: Option<FileBrowser>,
    /// Set by [`Command::Quit`].
    pub(super) quit_requested: bool,
    /// Forces the next job to trace (drops the G-buffer match by a new renderer).
    pub(super) force_retrace: bool,
    /// The pixel the inspector shows.
    pub(super) inspected: Option<[u32; 2]>,
    /// A what-if k for the inspected pixel alone.
    pub(super) inspect_k: Option<u32>,
    /// The pyramid level the texture view shows (`None`: the pixel's k).
    pub(super) inspect_level: Option<u32>,
    /// The inspection of [`Viewer::inspected()`] with filter A (core's `inspect_pixel`).
    pub(super) inspection: Option<PixelInspection>,
    /// What the texture view draws over the texture.
    pub(super) overlay: Option<InspectorOverlay>,
    /// The texture view's image: a window of one pyramid level, the uv rectangle it covers,
    /// its level, and a change counter for the upload.
    pub(super) level_view: Option<(image::RgbaImage, [f64; 4], u32, u64)>,
    /// Milliseconds the last inspection took (click to data).
    pub(super) inspection_ms: f64,
    /// Show the eight neighbouring pixels' footprints in the texture view.
    pub(super) show_neighbours: bool,
    /// Those footprints, placed next to the inspected one (uv corners).
    pub(super) neighbour_quads: Vec<[[f64; 2]; 4]>,
    /// Output pixels per texture cell in the inspector's saved view (`None`: about 512
    /// pixels on a side).
    pub(super) inspect_export_px_per_cell: Option<u32>,
    /// The inspected hit's uv → pixel map (draws the cells inside the pixel when zoomed).
    pub(super) pixel_map: Option<footprint_core::inspect::UvToPixel>,
    pub(super) inspection_key: Option<InspectionKey>,
    /// The heat map of filter A's statistic: image, value range (raw units), histogram, and
    /// the (statistic, framebuffer version) it was made for.
    pub(super) heat: Option<HeatMap>,
    pub(super) heat_pass: (u64, usize),
    /// A heat map being computed off the UI thread: its statistic, the pass it is for, and
    /// where it arrives.
    pub(super) heat_job: Option<(metrics::Aov, (u64, usize), Receiver<HeatMap>)>,
    /// The shimmer recording (shared with its thread).
    pub(super) shimmer: Option<Arc<Mutex<Shimmer>>>,
    pub(super) shimmer_stop: Arc<AtomicBool>,
    /// Frames the next shimmer recording takes.
    pub(super) shimmer_frames: usize,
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
            file_browser: None,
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

    /// What persists: the filters, the compare mode, the scene, the panels.
    pub fn settings(&self) -> &ViewerSettings {
        &self.settings
    }

    /// The scene shown (kept while another one loads, and when a load fails).
    pub fn scene(&self) -> Option<&LoadedScene> {
        self.scene.as_ref()
    }

    /// The last error, shown until dismissed ([`Command::DismissError`]).
    pub fn error(&self) -> Option<&str> {
        self.error.as_deref()
    }

    /// The short message the status bar shows (a file saved, a filter refused).
    pub fn notice(&self) -> Option<&str> {
        self.notice.as_deref()
    }

    /// The rendered pixels the viewport showed in the last frame (`None`: all of them, or
    /// no image yet), as the window reported them ([`Command::SetVisiblePixels`]).
    pub fn visible_px(&self) -> Option<PixelRect> {
        self.visible_px
    }

    /// The current main job's generation (a new job, a new number).
    pub fn job_generation(&self) -> u64 {
        self.job_generation
    }

    /// The last frame taken from the presenter (or encoded synchronously).
    pub fn frame(&self) -> Option<&DisplayFrame> {
        self.frame.as_ref()
    }

    /// PSNR and FLIP of A and B against the reference, once both are ready.
    pub fn metrics(&self) -> Option<ReferenceMetrics> {
        self.metrics
    }

    /// Whether B is shown in place of the compare (its key held, [`Command::PeekB`]).
    pub fn peek_b(&self) -> bool {
        self.peek_b
    }

    /// The save waiting for the "overwrite?" answer ([`Command::ConfirmOverwrite`]).
    pub fn pending_overwrite(&self) -> Option<&PendingOverwrite> {
        self.pending_overwrite.as_ref()
    }

    /// The in-window file dialog, while one is open.
    pub fn file_browser(&self) -> Option<&FileBrowser> {
        self.file_browser.as_ref()
    }

    /// The pixel the inspector shows (render pixels from the top-left).
    pub fn inspected(&self) -> Option<[u32; 2]> {
        self.inspected
    }

    /// The inspection of [`Viewer::inspected()`] with filter A (core's `inspect_pixel`).
    pub fn inspection(&self) -> Option<&PixelInspection> {
        self.inspection.as_ref()
    }

    /// What the inspector's texture view draws over the texture.
    pub fn overlay(&self) -> Option<&InspectorOverlay> {
        self.overlay.as_ref()
    }

    /// The eight neighbouring pixels' footprints placed next to the inspected one (uv
    /// corners), while [`Command::ToggleNeighbours`] has them shown.
    pub fn neighbour_quads(&self) -> &[[[f64; 2]; 4]] {
        &self.neighbour_quads
    }

    /// Output pixels per texture cell in the inspector's saved view (`None`: about 512
    /// pixels on a side).
    pub fn inspect_export_px_per_cell(&self) -> Option<u32> {
        self.inspect_export_px_per_cell
    }

    /// The inspected hit's uv → pixel map (the cells inside the pixel when zoomed).
    pub fn pixel_map(&self) -> Option<&footprint_core::inspect::UvToPixel> {
        self.pixel_map.as_ref()
    }

    /// The heat map of filter A's statistic, once made for the current frame's statistic.
    pub fn heat(&self) -> Option<&HeatMap> {
        self.heat.as_ref()
    }

    /// The shimmer recording (shared with the thread that records it).
    pub fn shimmer(&self) -> Option<&Arc<Mutex<Shimmer>>> {
        self.shimmer.as_ref()
    }

    pub(super) fn begin_load(&mut self, spec: &str) {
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

    pub(super) fn finish_load(&mut self, spec: &str, result: Result<LoadedScene, String>) {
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

    pub(super) fn aspect(&self) -> f32 {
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
            Command::OpenFile => match self.dialogs.open_gltf() {
                Some(path) => self.begin_load(&path.to_string_lossy()),
                None => self.fall_back(DialogRequest::Open, ""),
            },
            Command::BrowserOpenFolder(folder) => {
                if let Some(b) = &mut self.file_browser {
                    b.open_folder(&folder);
                }
            }
            Command::BrowserUp => {
                if let Some(b) = &mut self.file_browser {
                    b.up();
                }
            }
            Command::BrowserSetName(name) => {
                if let Some(b) = &mut self.file_browser {
                    b.name = name;
                }
            }
            Command::BrowserChoose => self.browser_choose(),
            Command::BrowserCancel => self.file_browser = None,
            Command::OpenScene(spec) => self.begin_load(&spec),
            Command::ReloadScene => {
                let spec = self.settings.scene.clone();
                self.begin_load(&spec);
            }
            Command::SaveImage => self.save(false, None),
            Command::SaveView => self.save(true, None),
            Command::ExportValues => self.export_values(None),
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
            Command::SetFilterA(f) if self.filter_available(f) => self.settings.filter_a = f,
            Command::SetFilterB(f) if self.filter_available(f) => self.settings.filter_b = f,
            // Refused, with the reason in the notice (`filter_available`).
            Command::SetFilterA(_) | Command::SetFilterB(_) => {}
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
            Command::SetMaxAnisotropy(n) => {
                // Only the rates the sampler offers; the controls send nothing else.
                if ANISO_MAX_ANISOTROPY_CHOICES.contains(&n) {
                    self.settings.max_anisotropy = n;
                }
            }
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
            Command::SetImageView(view) => {
                if view.is_reachable() {
                    self.view = view;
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
                    self.write_chosen(p.request, p.path);
                }
            }
            Command::DismissError => self.error = None,
            Command::ShowError(message) => self.error = Some(message),
            // `RenderSize::resolve` keeps any size, even a non-finite one, within limits.
            Command::SetPanelSize(px) => self.panel_px = px,
            Command::SetVisiblePixels(rect) => self.visible_px = rect,
            Command::PeekB(held) => self.peek_b = held,
            Command::FrameUploaded => self.frame_dirty = false,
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
            Command::SaveInspection => self.save_inspection(None),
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

    pub(super) fn move_camera(&mut self, f: impl FnOnce(&Camera) -> Camera) {
        if let Some(c) = &self.camera {
            let moved = f(c);
            if moved.position.is_finite() && moved.target.is_finite() {
                self.camera = Some(moved);
            }
        }
    }

    pub(super) fn zoom_by(&mut self, factor: f32, cursor_from_centre: Vec2) {
        if !(factor.is_finite() && factor > 0.0) {
            return;
        }
        let old = self.view.zoom.unwrap_or(1.0);
        let new = (old * factor).clamp(MIN_ZOOM, MAX_ZOOM);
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

    pub(super) fn take_frame(&mut self, frame: DisplayFrame) {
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

    pub(super) fn ensure_job(&mut self) {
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

    /// The window's title: "Footprint — NAME" for the scene shown, NAME the built-in's name
    /// or the file's name (a glTF file, or the image of a texture test scene); "Footprint"
    /// before a scene has loaded. A scene that fails to load leaves the title of the one
    /// still shown.
    pub fn window_title(&self) -> String {
        match &self.scene {
            Some(s) => format!("Footprint — {}", scene_title(&s.spec)),
            None => "Footprint".to_owned(),
        }
    }

    /// The name of each side's filter with its options, for labels and metadata.
    pub fn describe_filter(&self, kind: FilterKind) -> String {
        let s = &self.settings;
        if kind == FilterKind::Gpu {
            // The sampler reads none of the options; what decides its image is the adapter.
            let adapter = footprint_core::filter::gpu::adapter_name().unwrap_or_else(|e| e.0);
            return format!("{} ({adapter})", kind.name());
        }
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
        if kind.reads_max_anisotropy() {
            d += &format!(", max anisotropy {}", s.max_anisotropy);
        }
        d + ")"
    }

    /// Whether filter `kind` runs here; if not (`gpu` without an adapter), the notice says
    /// why.
    fn filter_available(&mut self, kind: FilterKind) -> bool {
        match kind.unavailable_reason() {
            Some(reason) => {
                self.notice = Some(format!("{}: unavailable here: {reason}", kind.name()));
                false
            }
            None => true,
        }
    }

    /// Whether `path` names a file the viewer opens (a dropped file).
    pub fn is_scene_file(path: &Path) -> bool {
        path.extension().and_then(|e| e.to_str()).is_some_and(|e| {
            super::dialogs::SCENE_FILE_EXTENSIONS
                .iter()
                .any(|known| e.eq_ignore_ascii_case(known))
        })
    }

    /// Both sides' framebuffers as exact sRGB images (A, B; B is A for a one-filter job).
    pub(super) fn srgb_sides(scene: &LoadedScene) -> (image::RgbaImage, image::RgbaImage) {
        scene
            .renderer
            .with_framebuffers(|f| (f[0].to_srgb8(), f.get(1).unwrap_or(&f[0]).to_srgb8()))
    }
}

/// The scene's name in the title: a built-in's name without its prefix, else the name of
/// the file the spec reads (the image of `image:WRAP:PATH`), else the spec itself.
pub(super) fn scene_title(spec: &str) -> String {
    if let Some(name) = spec.strip_prefix(footprint_core::scene::BUILTIN_PREFIX) {
        return name.to_owned();
    }
    footprint_core::scene::scene_file(spec)
        .and_then(|p| p.file_name())
        .map_or_else(|| spec.to_owned(), |n| n.to_string_lossy().into_owned())
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_title_names_the_builtin_or_the_file() {
        use super::scene_title;
        assert_eq!(scene_title("builtin:checker"), "checker");
        assert_eq!(scene_title("/data/models/Lantern.glb"), "Lantern.glb");
        assert_eq!(scene_title("room.gltf"), "room.gltf");
        assert_eq!(
            scene_title("image:mirror:/tmp/photos/uv grid.png"),
            "uv grid.png"
        );
        assert_eq!(scene_title("image:clamp:C.exr"), "C.exr");
    }

    #[test]
    fn an_image_view_is_taken_only_within_the_zoom_range_and_with_a_finite_offset() {
        use super::{Command, ImageView, MAX_ZOOM, Viewer};
        use crate::viewer::dialogs::FixedDialogs;
        use crate::viewer::settings::ViewerSettings;
        use footprint_core::glam::Vec2;
        let mut viewer = Viewer::new(
            ViewerSettings::default(),
            std::sync::Arc::new(|| {}),
            Box::new(FixedDialogs::default()),
            true,
        );
        let view = |zoom, x| ImageView {
            zoom,
            offset: Vec2::new(x, -120.0),
        };
        for taken in [
            view(Some(MAX_ZOOM), 300.0),
            view(None, 0.0),
            view(Some(1.0 / 16.0), 5.0),
        ] {
            viewer.apply(Command::SetImageView(taken));
            assert_eq!(viewer.view, taken);
        }
        for refused in [
            view(Some(MAX_ZOOM * 2.0), 0.0),
            view(Some(0.0), 0.0),
            view(Some(f32::NAN), 0.0),
            view(Some(2.0), f32::INFINITY),
        ] {
            viewer.apply(Command::SetImageView(refused));
            assert_eq!(viewer.view, view(Some(1.0 / 16.0), 5.0), "{refused:?}");
        }
    }

    /// The lines of the window's sources (`ui/`) that change the viewer's state other than
    /// through `apply` and `update`: an assignment to `viewer.FIELD` (or a field of it), a
    /// mutating call on one, or a `&mut` borrow of one.
    fn writes_around_commands(source: &str) -> Vec<String> {
        let mut found = Vec::new();
        for (n, line) in source.lines().enumerate() {
            let code = line.split("//").next().unwrap_or("");
            let mut rest = code;
            while let Some(at) = rest.find("viewer.") {
                let after = &rest[at + "viewer.".len()..];
                let path: String = after
                    .chars()
                    .take_while(|c| c.is_ascii_alphanumeric() || *c == '_' || *c == '.')
                    .collect();
                let tail = after[path.len()..].trim_start();
                let method = path.rsplit('.').next().unwrap_or("");
                let assigns = tail.starts_with('=') && !tail.starts_with("==");
                let compound = ["+=", "-=", "*=", "/=", "|=", "&="]
                    .iter()
                    .any(|op| tail.starts_with(op));
                let mutating_call = tail.starts_with('(')
                    && path.contains('.')
                    && [
                        "push", "clear", "take", "insert", "retain", "drain", "as_mut", "get_mut",
                        "replace", "truncate", "extend",
                    ]
                    .contains(&method);
                let borrowed = rest[..at].trim_end().ends_with("&mut self.")
                    || rest[..at].trim_end().ends_with("&mut");
                if assigns || compound || mutating_call || borrowed {
                    found.push(format!("{}: {}", n + 1, line.trim()));
                }
                rest = &after[path.len()..];
            }
        }
        found
    }

    #[test]
    fn the_window_changes_the_viewer_only_through_commands() {
        let folder = concat!(env!("CARGO_MANIFEST_DIR"), "/src/viewer/ui");
        let mut files = 0;
        for entry in std::fs::read_dir(folder).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_none_or(|e| e != "rs") {
                continue;
            }
            files += 1;
            let found = writes_around_commands(&std::fs::read_to_string(&path).unwrap());
            assert!(
                found.is_empty(),
                "{} writes the viewer's state around a Command:\n{}",
                path.display(),
                found.join("\n")
            );
        }
        assert!(files >= 10, "only {files} files read in {folder}");
    }

    #[test]
    fn writes_around_commands_are_found() {
        let planted = "self.viewer.peek_b = true;\n\
                       app.viewer.error = Some(e);\n\
                       self.viewer.settings.split += 0.1;\n\
                       self.viewer.neighbour_quads.clear();\n\
                       let v = &mut self.viewer.view;\n";
        assert_eq!(writes_around_commands(planted).len(), 5);
        let fine = "self.viewer.apply(Command::PeekB(true));\n\
                    if self.viewer.peek_b == held {}\n\
                    let s = &self.viewer.settings; // self.viewer.error = None\n\
                    self.viewer.update();\n";
        assert_eq!(writes_around_commands(fine), Vec::<String>::new());
    }
}
