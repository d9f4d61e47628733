//! The eframe glue: [`ViewerApp`] holds the [`Viewer`] and the window's own state (its
//! textures, the hover, the replay), runs one frame as `logic` then `ui`, and
//! [`run_native`] opens the window. The panels and windows it draws are the files beside it.

use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use egui::{Color32, Key, Rect, TextureHandle};

use crate::viewer::command::Command;
use crate::viewer::dialogs::{FileDialogs, FixedDialogs, NativeDialogs};
use crate::viewer::logic::{ViewOptions, Viewer};
use crate::viewer::settings::{CompareMode, RenderSize, ViewerSettings, settings_path};

use super::image_paint;
use super::image_paint::VIEWPORT_BACKGROUND;
use super::measure::{FirstImageUi, Measure, ShimmerMeasure};
use super::screenshot::ScreenshotJob;
use super::shortcuts::{self};

/// The window icon, made by `scripts/make_icon.py`.
const ICON_PNG: &[u8] = include_bytes!("../../../../assets/icon.png");

/// The viewer window.
pub struct ViewerApp {
    /// The logic and state.
    pub viewer: Viewer,
    pub(super) tex_a: Option<TextureHandle>,
    pub(super) tex_b: Option<TextureHandle>,
    pub(super) tex_diff: Option<TextureHandle>,
    /// The wgpu device egui paints with, when the viewport image is drawn by
    /// [`image_paint`] (`None`: by egui's image mesh, as without wgpu).
    pub(super) render_state: Option<eframe::egui_wgpu::RenderState>,
    /// Per [`ImageSlot`]: its egui texture was allocated in this frame, so egui creates the
    /// wgpu texture only when it paints the frame, and this frame draws it with egui's mesh.
    pub(super) allocated_now: [bool; 3],
    /// How many of the last frame's image draws went through the image pipeline (tests
    /// check that it, not egui's mesh, drew what they compare).
    pub image_draws_by_pipeline: usize,
    pub(super) diff_for: Option<(u64, u32)>,
    pub(super) uploaded_version: u64,
    pub(super) shown_frames: u64,
    pub(super) screenshot: Option<ScreenshotJob>,
    pub(super) measure: Option<Measure>,
    pub(super) frame_start: Option<Instant>,
    /// Where the settings are saved (`None`: not saved, as in tests and `--screenshot`).
    pub(super) settings_file: Option<PathBuf>,
    /// The settings as last saved, so an unchanged frame writes nothing.
    pub(super) saved_settings: Option<ViewerSettings>,
    /// When the settings were last saved: changes are saved at most once a second (and on
    /// exit), each save a temporary file renamed into place.
    pub(super) settings_saved_at: Instant,
    /// The pixel under the cursor (render pixels) and whether it is on B's side.
    pub hovered: Option<(u32, u32, bool)>,
    /// Seconds each of the last UI frames took on the CPU (for the frame-time figures).
    pub frame_secs: Vec<f64>,
    /// Where the viewport was drawn last frame (tests aim their drags with it).
    pub viewport_rect: Option<Rect>,
    /// The window title last sent to the window ([`Viewer::window_title`]), so that it is
    /// sent again only when the scene changes.
    pub title: Option<String>,
    /// Where the status bar was drawn last frame (tests mask it in snapshots).
    pub status_rect: Option<Rect>,
    /// The current primary drag began on the split line (it moves the line, not the camera).
    pub(super) dragging_split: bool,
    pub(super) tex_level: Option<(TextureHandle, u64)>,
    pub(super) tex_heat: Option<(TextureHandle, u64, footprint_core::metrics::Aov)>,
    /// The shimmer window's textures: the two sides' current frames and their maps, and
    /// which frame they show.
    pub(super) tex_shimmer: Option<([TextureHandle; 2], [TextureHandle; 2], usize)>,
    pub(super) shimmer_started: Instant,
    /// Which recording the textures show (its shared state's address).
    pub(super) shimmer_for: usize,
    /// The texture view's pan and zoom (egui::Scene), kept between frames.
    pub(super) level_scene_rect: Rect,
    /// The walk replay: levels up to this one are drawn (`None`: all).
    pub replay_level: Option<u32>,
    pub(super) replay_playing: Option<Instant>,
    /// The fragment the pointer is over, in the texture view or the table.
    pub(super) hovered_fragment: Option<usize>,
    /// The drawn cell (index into the overlay's cells) the pointer was over last frame, in
    /// the texture view or the boundary-cell table, and the one it is over this frame.
    pub(super) hovered_cell: Option<usize>,
    pub(super) hovered_cell_now: Option<usize>,
    /// Where the inspector's texture view was drawn last frame (tests snapshot it alone).
    pub texture_view_rect: Option<Rect>,
    /// The UI frame that uploaded the last job's first image (`--measure`'s stages).
    pub(super) first_image_ui: Option<FirstImageUi>,
    /// When the current UI frame began (`logic`).
    pub(super) frame_began: Option<Instant>,
}

impl ViewerApp {
    /// A viewer app. `blocking` renders every job to completion before the frame is drawn
    /// (tests: no race with the tracer).
    pub fn new(
        ctx: &egui::Context,
        settings: ViewerSettings,
        dialogs: Box<dyn FileDialogs>,
        blocking: bool,
    ) -> Self {
        let wake_ctx = ctx.clone();
        let wake: Arc<dyn Fn() + Send + Sync> = Arc::new(move || wake_ctx.request_repaint());
        Self {
            viewer: Viewer::new(settings, wake, dialogs, blocking),
            tex_a: None,
            tex_b: None,
            tex_diff: None,
            render_state: None,
            allocated_now: [false; 3],
            image_draws_by_pipeline: 0,
            diff_for: None,
            uploaded_version: 0,
            shown_frames: 0,
            screenshot: None,
            measure: None,
            frame_start: None,
            settings_file: None,
            saved_settings: None,
            settings_saved_at: Instant::now(),
            hovered: None,
            frame_secs: Vec::new(),
            viewport_rect: None,
            status_rect: None,
            dragging_split: false,
            tex_level: None,
            tex_heat: None,
            tex_shimmer: None,
            shimmer_started: Instant::now(),
            shimmer_for: 0,
            level_scene_rect: Rect::ZERO,
            replay_level: None,
            replay_playing: None,
            first_image_ui: None,
            frame_began: None,
            hovered_fragment: None,
            hovered_cell: None,
            hovered_cell_now: None,
            texture_view_rect: None,
            title: None,
        }
    }

    /// The app as `footprint view` starts it, from eframe's creation context.
    fn from_creation(
        cc: &eframe::CreationContext<'_>,
        options: &ViewOptions,
        outcome: Arc<Mutex<Option<Result<(), String>>>>,
    ) -> Self {
        let settings_file = if options.ignore_stored_settings {
            None
        } else {
            settings_path()
        };
        let mut load_error = None;
        let stored = settings_file.as_deref().and_then(|path| {
            ViewerSettings::load(path).unwrap_or_else(|e| {
                load_error = Some(format!("{e:#}; starting from the defaults"));
                None
            })
        });
        let mut settings = stored.clone().unwrap_or_default();
        if let Some(scene) = &options.scene {
            settings.scene = scene.clone();
            settings.camera = 0;
        }
        if let Some(f) = options.filter {
            settings.filter_a = f;
        }
        if let Some(n) = options.max_anisotropy {
            settings.max_anisotropy = n;
        }
        if let Some([w, h]) = options.size {
            settings.size = RenderSize::Fixed {
                width_px: w,
                height_px: h,
            };
        }
        let dialogs: Box<dyn FileDialogs> =
            if options.screenshot.is_some() || options.measure.is_some() {
                Box::new(FixedDialogs::default())
            } else {
                Box::new(NativeDialogs::default())
            };
        // `FOOTPRINT_IMAGE_BY_MESH=1` draws the image and the panels' background with
        // egui's meshes, as before the pipeline: for measuring the one against the other in
        // the same build.
        let by_mesh = std::env::var_os("FOOTPRINT_IMAGE_BY_MESH").is_some_and(|v| v == "1");
        let mut app =
            Self::new(&cc.egui_ctx, settings, dialogs, false).with_image_pipeline(if by_mesh {
                None
            } else {
                cc.wgpu_render_state.as_ref()
            });
        if let Some(p) = options.inspect {
            app.viewer.apply(Command::Inspect(p));
        }
        if let Some(e) = load_error {
            app.viewer.apply(Command::ShowError(e));
        }
        app.saved_settings = stored;
        app.settings_file = settings_file;
        if let Some(path) = &options.measure {
            app.settings_file = None;
            app.measure = Some(Measure {
                path: path.clone(),
                launched: options.launched.unwrap_or_else(Instant::now),
                step: 0,
                step_started: None,
                launch_to_full_secs: None,
                move_to_first_image_secs: Vec::new(),
                move_to_full_image_secs: Vec::new(),
                refilter_secs: Vec::new(),
                refilter_first_secs: Vec::new(),
                first_pass_render_secs: Vec::new(),
                refilter_pass_render_secs: Vec::new(),
                move_to_centre_image_secs: Vec::new(),
                refilter_centre_image_secs: Vec::new(),
                refilter_shown_image_secs: Vec::new(),
                refilter_shown_pass_render_secs: Vec::new(),
                refilter_centre_pass_render_secs: Vec::new(),
                tracing_frame_secs: Vec::new(),
                step_command: None,
                latency: Vec::new(),
                shown_latency: Vec::new(),
                inspector_secs: None,
                shimmer: ShimmerMeasure::default(),
                outcome: Arc::clone(&outcome),
            });
        }
        if let Some(path) = &options.screenshot {
            app.screenshot = Some(ScreenshotJob {
                path: path.clone(),
                after_passes: options.after_passes,
                requested: false,
                started: Instant::now(),
                image: Arc::new(Mutex::new(None)),
                outcome,
            });
        }
        app
    }

    /// Draws the viewport's image with [`image_paint`]'s pipeline on `render_state` (the
    /// device egui paints with) instead of egui's image mesh: the same pixels, without a
    /// blended layer over the viewport (see that module). `None` keeps egui's mesh.
    pub fn with_image_pipeline(
        mut self,
        render_state: Option<&eframe::egui_wgpu::RenderState>,
    ) -> Self {
        if let Some(rs) = render_state {
            image_paint::install(rs);
        }
        self.render_state = render_state.cloned();
        self
    }

    /// Whether the viewport's image is drawn by [`image_paint`]'s pipeline.
    pub fn draws_image_by_pipeline(&self) -> bool {
        self.render_state.is_some()
    }

    /// The texture of side A, once an image arrived.
    pub fn texture_a(&self) -> Option<&TextureHandle> {
        self.tex_a.as_ref()
    }

    /// Saves changed settings to the settings file: at most once a second unless `now`
    /// (on exit). A failed save is shown in the status bar and tried again on the next change.
    fn save_settings(&mut self, now: bool) {
        let Some(path) = &self.settings_file else {
            return;
        };
        // The clock first: comparing the settings every frame would be wasted work.
        if (!now && self.settings_saved_at.elapsed().as_secs_f64() < 1.0)
            || self.saved_settings.as_ref() == Some(&self.viewer.settings)
        {
            return;
        }
        self.settings_saved_at = Instant::now();
        match self.viewer.settings.store(path) {
            Ok(()) => self.saved_settings = Some(self.viewer.settings.clone()),
            Err(e) => self
                .viewer
                .apply(Command::ShowError(format!("settings not saved: {e:#}"))),
        }
    }
}

impl eframe::App for ViewerApp {
    fn clear_color(&self, _visuals: &egui::Visuals) -> [f32; 4] {
        VIEWPORT_BACKGROUND.to_normalized_gamma_f32()
    }

    fn logic(&mut self, ctx: &egui::Context, frame: &mut eframe::Frame) {
        let start = Instant::now();
        self.frame_start = Some(start);
        self.frame_began = Some(start);
        if let Some(u) = &mut self.first_image_ui
            && u.time_paint
            && u.painted.is_none()
            && u.frame_ended.is_some()
        {
            u.painted = Some(start);
            u.eframe_frame_secs = frame.info().cpu_usage;
        }
        // What the window reports comes before the keys' commands, as it is their context: B
        // held (a save of the view then saves B) and a dropped file that is no scene.
        let mut commands = vec![Command::PeekB(
            !ctx.egui_wants_keyboard_input() && ctx.input(|i| i.key_down(Key::B)),
        )];
        let mut opened = Vec::new();
        let dropped: Vec<PathBuf> = ctx.input(|i| {
            i.raw
                .dropped_files
                .iter()
                .map(|f| f.path().to_owned())
                .filter(|p| !p.as_os_str().is_empty())
                .collect()
        });
        for p in dropped {
            if Viewer::is_scene_file(&p) {
                opened.push(Command::OpenScene(p.to_string_lossy().into_owned()));
            } else {
                commands.push(Command::ShowError(format!(
                    "{}: not a glTF file or an image (.gltf, .glb, .png, .jpg, .webp, .tga, .exr, .hdr)",
                    p.display()
                )));
            }
        }
        commands.extend(shortcuts::commands_from_input(ctx));
        commands.extend(opened);
        for c in commands {
            self.viewer.apply(c);
        }
        self.viewer.update();
        self.upload(ctx);
        if self.viewer.settings.compare == CompareMode::Difference {
            self.upload_difference(ctx);
        }
        if self.viewer.quit_requested {
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
        }
        let title = self.viewer.window_title();
        if self.title.as_ref() != Some(&title) {
            ctx.send_viewport_cmd(egui::ViewportCommand::Title(title.clone()));
            self.title = Some(title);
        }
        if let Some(job) = &mut self.screenshot {
            job.follow(ctx, &self.viewer, self.uploaded_version, self.shown_frames);
        }
        if let Some(m) = &mut self.measure {
            let shimmer_shown = self.tex_shimmer.as_ref().map(|t| t.2);
            if m.follow(
                ctx,
                &mut self.viewer,
                &self.frame_secs,
                self.first_image_ui,
                shimmer_shown,
            ) {
                self.measure = None;
            }
        }
        // While a scene loads, the spinner needs frames.
        if self.viewer.loading().is_some() {
            ctx.request_repaint_after(Duration::from_millis(50));
        }
    }

    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        // The frame's CPU time counts from the start of `logic`, which runs just before.
        let start = self.frame_start.take().unwrap_or_else(Instant::now);
        let mut out = Vec::new();
        // With the image pipeline, the panels' background is one draw of it under
        // everything (no blend), and the panels leave their own fills out: each is a
        // blended layer of egui's, which on lavapipe costs ~40 ns a pixel per paint.
        let background = self
            .render_state
            .as_ref()
            .and_then(|rs| image_paint::background(rs, ui.max_rect(), ui.visuals().panel_fill));
        let panel_frame = if let Some(draw) = background {
            ui.painter()
                .add(eframe::egui_wgpu::Callback::new_paint_callback(
                    ui.max_rect(),
                    draw,
                ));
            egui::Frame::side_top_panel(ui.style()).fill(Color32::TRANSPARENT)
        } else {
            egui::Frame::side_top_panel(ui.style())
        };
        egui::Panel::top("menu")
            .frame(panel_frame)
            .show(ui, |ui| self.menu_bar(ui, &mut out));
        let status = egui::Panel::bottom("status")
            .frame(panel_frame)
            .show(ui, |ui| self.status_bar(ui));
        self.status_rect = Some(status.response.rect);
        if self.viewer.settings.panels.controls {
            egui::Panel::left("controls")
                .frame(panel_frame)
                .resizable(true)
                .default_size(260.0)
                .show(ui, |ui| {
                    // The scroll area fades its edges into the colour of the frames around
                    // it, read from the ui stack: name the panel's colour there, since the
                    // panel's frame itself paints none.
                    let fill = ui.visuals().panel_fill;
                    let stack = egui::UiStackInfo::new(egui::UiKind::Frame)
                        .with_frame(egui::Frame::NONE.fill(fill));
                    ui.scope_builder(egui::UiBuilder::new().ui_stack_info(stack), |ui| {
                        egui::ScrollArea::vertical().show(ui, |ui| self.controls(ui, &mut out));
                    });
                });
        }
        egui::CentralPanel::default()
            .frame(egui::Frame::NONE)
            .show(ui, |ui| self.viewport(ui, &mut out));
        let ctx = ui.ctx().clone();
        self.windows(&ctx, &mut out);
        self.inspector(&ctx, &mut out);
        self.shimmer_window(&ctx, &mut out);
        for c in out {
            self.viewer.apply(c);
        }
        // Commands from this frame (a new filter, a camera move) start their job now, so
        // the next frame already shows its first image.
        self.viewer.update();
        self.upload(&ctx);
        self.save_settings(false);
        self.shown_frames += 1;
        if let Some(u) = &mut self.first_image_ui
            && u.frame_ended.is_none()
        {
            u.frame_ended = Some(Instant::now());
        }
        self.frame_secs.push(start.elapsed().as_secs_f64());
        if self.frame_secs.len() > 4096 {
            self.frame_secs.drain(..2048);
        }
    }

    fn on_exit(&mut self) {
        self.save_settings(true);
    }
}

fn icon() -> Option<egui::IconData> {
    let img = image::load_from_memory(ICON_PNG).ok()?.to_rgba8();
    Some(egui::IconData {
        width: img.width(),
        height: img.height(),
        rgba: img.into_raw(),
    })
}

/// Opens the window and runs until it closes. With `--screenshot`, returns the outcome of
/// the screenshot (an error exits 2).
pub fn run_native(options: ViewOptions) -> anyhow::Result<()> {
    let mut viewport = egui::ViewportBuilder::default()
        .with_title("Footprint")
        .with_inner_size([1280.0, 800.0])
        .with_drag_and_drop(true);
    if let Some(i) = icon() {
        viewport = viewport.with_icon(Arc::new(i));
    }
    let native = eframe::NativeOptions {
        viewport,
        renderer: eframe::Renderer::Wgpu,
        // eframe's persistence would write its own file non-atomically; the settings file
        // (`settings_path`) is the one the viewer keeps.
        persist_window: false,
        ..Default::default()
    };
    let outcome: Arc<Mutex<Option<Result<(), String>>>> = Arc::new(Mutex::new(None));
    let for_app = Arc::clone(&outcome);
    let wants_shot = options.screenshot.is_some() || options.measure.is_some();
    eframe::run_native(
        "footprint",
        native,
        Box::new(move |cc| Ok(Box::new(ViewerApp::from_creation(cc, &options, for_app)))),
    )
    .map_err(|e| anyhow::anyhow!("the viewer window failed: {e}"))?;
    if wants_shot {
        match outcome.lock().unwrap_or_else(|e| e.into_inner()).take() {
            Some(Ok(())) => Ok(()),
            Some(Err(e)) => Err(anyhow::anyhow!("screenshot: {e}")),
            None => Err(anyhow::anyhow!(
                "the window closed before the screenshot or the measurement was done"
            )),
        }
    } else {
        Ok(())
    }
}
