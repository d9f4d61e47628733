//! The viewer driven as a user drives it, headless on lavapipe through egui_kittest: it
//! opens on builtin:checker and reaches the full pass, filter and k switches re-filter
//! without tracing, the split line drags, A/B flips, an export equals the framebuffer, and a
//! bad file keeps the previous scene. The viewer runs in its deterministic mode (every job
//! renders to completion before the frame is drawn), so no test races the tracer. Where no
//! wgpu adapter exists every test that draws is skipped with a visible line (`support`),
//! and fails instead under CI.

use std::path::PathBuf;
use std::sync::Arc;

use egui::{Key, Modifiers, Pos2};
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use footprint_app::viewer::app::ViewerApp;
use footprint_app::viewer::{Command, CompareMode, FixedDialogs, RenderSize, ViewerSettings};
use footprint_core::bvh::Bvh;
use footprint_core::filter::FilterKind;
use footprint_core::footprint::lod::LodChoice;
use footprint_core::render::{PassPart, PixelRect, RenderSettings, render_blocking};
use footprint_core::scene::Scene;

mod support;

const RENDER: [u32; 2] = [320, 180];

fn settings() -> ViewerSettings {
    ViewerSettings {
        size: RenderSize::Fixed {
            width_px: RENDER[0],
            height_px: RENDER[1],
        },
        // One sample per pixel: the image is the G-buffer's, so re-filtering is exact.
        sample_budget: 1,
        ..Default::default()
    }
}

fn harness_with(settings: ViewerSettings, dialogs: FixedDialogs) -> Harness<'static, ViewerApp> {
    harness_drawing(settings, dialogs, true)
}

/// The viewer as `footprint view` runs it: its image drawn by the image pipeline on the
/// harness's wgpu device (`pipeline`), or by egui's image mesh.
fn harness_drawing(
    settings: ViewerSettings,
    dialogs: FixedDialogs,
    pipeline: bool,
) -> Harness<'static, ViewerApp> {
    let mut h = Harness::builder()
        .with_size(egui::vec2(1100.0, 720.0))
        .wgpu()
        .build_eframe(move |cc| {
            ViewerApp::new(&cc.egui_ctx, settings, Box::new(dialogs), true).with_image_pipeline(
                if pipeline {
                    cc.wgpu_render_state.as_ref()
                } else {
                    None
                },
            )
        });
    h.run_steps(3);
    h
}

fn harness() -> Harness<'static, ViewerApp> {
    harness_with(settings(), FixedDialogs::default())
}

/// The same view rendered by core alone, for comparison with what the viewer shows.
fn fresh_render(
    app: &ViewerApp,
    filter: Arc<dyn footprint_core::filter::TextureFilter>,
) -> footprint_core::render::Framebuffer {
    let scene = Arc::clone(&app.viewer.scene().unwrap().scene);
    let bvh = Arc::new(Bvh::build(&scene));
    let settings: RenderSettings = app.viewer.render_settings().unwrap();
    render_blocking(scene, bvh, settings, filter).0
}

fn side_a(app: &ViewerApp) -> footprint_core::render::Framebuffer {
    app.viewer
        .scene()
        .unwrap()
        .renderer
        .with_framebuffer(Clone::clone)
}

#[test]
fn opens_on_builtin_checker_and_reaches_the_full_pass() {
    if !support::wgpu_adapter("opens_on_builtin_checker_and_reaches_the_full_pass") {
        return;
    }
    let h = harness();
    let app = h.state();
    assert_eq!(app.viewer.settings().scene, "builtin:checker");
    let (progress, report) = app.viewer.progress().unwrap();
    assert!(progress.finished, "{progress:?}");
    // Three coarse passes and the full-resolution one.
    assert_eq!(report.passes.len(), 4);
    let frame = app.viewer.frame().unwrap();
    assert_eq!(frame.size, RENDER);
    let tex = app.texture_a().expect("the image was uploaded");
    assert_eq!(tex.size(), [RENDER[0] as usize, RENDER[1] as usize]);
    // The compare opens with quadtree left and bilinear right.
    assert_eq!(app.viewer.settings().filter_a, FilterKind::Quadtree);
    assert_eq!(app.viewer.settings().filter_b, FilterKind::Bilinear);
    assert_eq!(app.viewer.settings().compare, CompareMode::Split);
    // What is shown is what core renders for that view.
    let fresh = fresh_render(app, FilterKind::Quadtree.build());
    assert_eq!(side_a(app).colors(), fresh.colors());
}

#[test]
fn choosing_a_filter_in_the_menu_refilters_without_tracing() {
    if !support::wgpu_adapter("choosing_a_filter_in_the_menu_refilters_without_tracing") {
        return;
    }
    let mut h = harness();
    h.get_by_label("Filter A (left)").click();
    h.run_steps(2);
    h.get_by_label("ewa").click();
    h.run_steps(3);
    let app = h.state();
    assert_eq!(app.viewer.settings().filter_a, FilterKind::Ewa);
    let (progress, report) = app.viewer.progress().unwrap();
    assert!(progress.finished);
    assert!(report.refiltered, "a filter change must not trace again");
    // A coarse preview and the centre pass, both read from the G-buffer; the centre pass in
    // two parts, the pixels on screen (A left of the split, B right of it) first.
    let parts: Vec<_> = report.passes.iter().map(|p| p.pass.part).collect();
    assert_eq!(parts, [PassPart::Whole, PassPart::Shown, PassPart::Rest]);
    let fresh = fresh_render(app, FilterKind::Ewa.build());
    assert_eq!(side_a(app).colors(), fresh.colors());
}

#[test]
fn a_refilter_renders_the_pixels_on_screen_first() {
    if !support::wgpu_adapter("a_refilter_renders_the_pixels_on_screen_first") {
        return;
    }
    let mut h = harness();
    let (w, h_px) = (RENDER[0], RENDER[1]);
    let whole = PixelRect::whole(w, h_px);
    let columns = |x0, x1| PixelRect { x0, x1, ..whole };
    // Fitted, split in the middle: A's left half and B's right half.
    let app = h.state();
    assert_eq!(app.viewer.visible_px(), Some(whole));
    assert_eq!(
        app.viewer.shown_regions(w, h_px),
        [columns(0, 160), columns(160, w)]
    );
    // The split at a quarter, then A alone, B alone, the difference.
    let cases = [
        (CompareMode::Split, [columns(0, 80), columns(80, w)]),
        (CompareMode::OnlyA, [whole, PixelRect::default()]),
        (CompareMode::OnlyB, [PixelRect::default(), whole]),
        (CompareMode::Difference, [whole, whole]),
    ];
    for (mode, want) in cases {
        h.state_mut().viewer.apply(Command::SetSplit(0.25));
        h.state_mut().viewer.apply(Command::SetCompare(mode));
        h.run_steps(2);
        assert_eq!(h.state().viewer.shown_regions(w, h_px), want, "{mode:?}");
    }
    // Zoomed in far (A alone), only the middle of the image is on screen, and a k switch
    // re-filters it before the rest.
    h.state_mut()
        .viewer
        .apply(Command::SetCompare(CompareMode::OnlyA));
    for _ in 0..4 {
        h.state_mut().viewer.apply(Command::ZoomIn);
    }
    h.run_steps(3);
    let visible = h.state().viewer.visible_px().expect("the image is drawn");
    assert!(visible.area() * 4 < whole.area(), "{visible:?}");
    assert!(visible.contains(w / 2, h_px / 2) && !visible.contains(0, 0));
    h.state_mut()
        .viewer
        .apply(Command::SetK(LodChoice::Fixed(4)));
    h.run_steps(3);
    let app = h.state();
    let (progress, report) = app.viewer.progress().unwrap();
    assert!(progress.finished && report.refiltered);
    let shown = &report.passes[1];
    assert_eq!(shown.pass.part, PassPart::Shown);
    // A's visible pixels, B none: the shown part is half of the visible area in samples per
    // filter.
    assert_eq!(shown.rays, visible.area().div_ceil(2));
    let fresh = fresh_render(
        app,
        FilterKind::Quadtree.build_with(&app.viewer.settings().filter_options()),
    );
    assert_eq!(side_a(app).colors(), fresh.colors());
}

#[test]
fn a_fixed_k_changes_the_cells_read_and_refilters() {
    if !support::wgpu_adapter("a_fixed_k_changes_the_cells_read_and_refilters") {
        return;
    }
    let mut h = harness();
    let before = footprint_core::metrics::frame_stat_means(&side_a(h.state()));
    h.get_by_label("fixed").click();
    h.run_steps(3);
    let app = h.state();
    let LodChoice::Fixed(k) = app.viewer.settings().k else {
        panic!("k is {:?}", app.viewer.settings().k);
    };
    assert!(app.viewer.progress().unwrap().1.refiltered);
    let fb = side_a(app);
    let after = footprint_core::metrics::frame_stat_means(&fb);
    // Every textured pixel integrates on k, or on its texture's finest level if that is
    // coarser.
    let loaded = app.viewer.scene().unwrap();
    let mut checked = 0;
    for (h, st) in fb.hits().iter().zip(fb.stats()) {
        if !h.is_hit() || st.fragments == 0 {
            continue;
        }
        let material = loaded.scene.material_of(h.mesh);
        let texture = &loaded.scene.textures[material.base_color_texture.as_ref().unwrap().texture];
        let finest = loaded.cache.get(texture).pyramid().finest_level();
        assert_eq!(st.level, Some(k.min(finest) as f32));
        checked += 1;
    }
    assert!(checked > 1000, "only {checked} textured pixels");
    assert_ne!(before.cells_read, after.cells_read);
    assert!(app.viewer.progress().unwrap().1.error.is_none());
}

#[test]
fn dragging_the_split_line_moves_it() {
    if !support::wgpu_adapter("dragging_the_split_line_moves_it") {
        return;
    }
    let mut h = harness();
    assert_eq!(h.state().viewer.settings().split, 0.5);
    // The viewport is right of the controls panel; find the line from the panel geometry:
    // the image is fitted and centred, so the line is at the viewport's centre.
    let viewport = h.state().viewport_rect.expect("the viewport was laid out");
    let line = Pos2::new(viewport.center().x, viewport.center().y);
    h.drag_at(line);
    h.run_steps(1);
    h.hover_at(Pos2::new(line.x + viewport.width() * 0.2, line.y));
    h.run_steps(1);
    h.drop_at(Pos2::new(line.x + viewport.width() * 0.2, line.y));
    h.run_steps(2);
    let split = h.state().viewer.settings().split;
    assert!(split > 0.6 && split < 0.8, "split {split}");
}

#[test]
fn t_flips_between_a_and_b_and_holding_b_peeks() {
    if !support::wgpu_adapter("t_flips_between_a_and_b_and_holding_b_peeks") {
        return;
    }
    let mut h = harness();
    h.key_press(Key::T);
    h.run_steps(1);
    assert_eq!(h.state().viewer.settings().compare, CompareMode::OnlyA);
    h.key_press(Key::T);
    h.run_steps(1);
    assert_eq!(h.state().viewer.settings().compare, CompareMode::OnlyB);
    h.key_down(Key::B);
    h.run_steps(1);
    assert!(h.state().viewer.peek_b());
    h.key_up(Key::B);
    h.run_steps(1);
    assert!(!h.state().viewer.peek_b());
}

fn scratch(name: &str) -> PathBuf {
    footprint_tests::scratch_dir(name)
}

#[test]
fn ctrl_s_saves_the_framebuffer_and_asks_before_overwriting() {
    if !support::wgpu_adapter("ctrl_s_saves_the_framebuffer_and_asks_before_overwriting") {
        return;
    }
    let dir = scratch("viewer-export");
    let path = dir.join("shot.png");
    let dialogs = FixedDialogs {
        open: None,
        save: Some(path.clone()),
        ..Default::default()
    };
    let mut h = harness_with(settings(), dialogs);
    h.key_press_modifiers(Modifiers::COMMAND, Key::S);
    h.run_steps(2);
    let saved = image::open(&path).expect("saved").to_rgba8();
    assert_eq!(
        saved,
        side_a(h.state()).to_srgb8(),
        "the PNG is the framebuffer"
    );
    let text = footprint_app::viewer::export::read_png_text(&path).unwrap();
    let get = |k: &str| text.iter().find(|(a, _)| a == k).map(|(_, v)| v.clone());
    assert_eq!(get("footprint:scene").as_deref(), Some("builtin:checker"));
    assert!(get("footprint:filter_a").unwrap().starts_with("quadtree"));
    assert_eq!(get("footprint:samples_per_pixel").as_deref(), Some("1"));
    assert!(get("Software").unwrap().starts_with("footprint "));
    // A second save finds the file and asks first.
    let before = std::fs::metadata(&path).unwrap().modified().unwrap();
    h.key_press_modifiers(Modifiers::COMMAND, Key::S);
    h.run_steps(2);
    assert!(h.state().viewer.pending_overwrite().is_some());
    assert_eq!(
        std::fs::metadata(&path).unwrap().modified().unwrap(),
        before
    );
    h.get_by_label("Cancel").click();
    h.run_steps(2);
    assert!(h.state().viewer.pending_overwrite().is_none());
    // The view as shown (split) is saved too.
    let view = dir.join("view.png");
    h.state_mut()
        .viewer
        .apply(Command::SetCompare(CompareMode::Difference));
    let img = h.state().viewer.image_to_save(true).unwrap();
    footprint_app::viewer::export::write_png(&view, &img, &[]).unwrap();
    assert_eq!(
        image::open(&view).unwrap().to_rgba8().dimensions(),
        (RENDER[0], RENDER[1])
    );
}

#[test]
fn a_broken_file_shows_an_error_naming_it_and_keeps_the_scene() {
    if !support::wgpu_adapter("a_broken_file_shows_an_error_naming_it_and_keeps_the_scene") {
        return;
    }
    let dir = scratch("viewer-broken");
    let broken = dir.join("broken.gltf");
    std::fs::write(&broken, b"{ this is not json").unwrap();
    let dialogs = FixedDialogs {
        open: Some(broken.clone()),
        save: None,
        ..Default::default()
    };
    let mut h = harness_with(settings(), dialogs);
    let version_before = h.state().viewer.frame().unwrap().version;
    h.key_press_modifiers(Modifiers::COMMAND, Key::O);
    h.run_steps(3);
    let app = h.state();
    let error = app
        .viewer
        .error()
        .map(str::to_owned)
        .expect("an error is shown");
    assert!(error.contains("broken.gltf"), "{error}");
    assert_eq!(app.viewer.settings().scene, "builtin:checker");
    assert!(app.viewer.scene().is_some());
    assert!(app.viewer.frame().unwrap().version >= version_before);
    // The error window names the file and closes with OK.
    h.get_by_label_contains("broken.gltf");
    h.get_by_label("OK").click();
    h.run_steps(2);
    assert!(h.state().viewer.error().is_none());
}

#[test]
fn every_hostile_file_shows_its_error_and_the_scene_stays() {
    if !support::wgpu_adapter("every_hostile_file_shows_its_error_and_the_scene_stays") {
        return;
    }
    let dir = scratch("viewer-hostile");
    let mut h = harness();
    for case in footprint_tests::hostile::cases() {
        let folder = dir.join(case.name);
        std::fs::create_dir_all(&folder).unwrap();
        for (name, bytes) in &case.files {
            std::fs::write(folder.join(name), bytes).unwrap();
        }
        let main = folder.join(&case.files[0].0);
        h.state_mut()
            .viewer
            .apply(Command::OpenScene(main.display().to_string()));
        h.run_steps(2);
        let app = h.state();
        let error = app
            .viewer
            .error()
            .map(str::to_owned)
            .unwrap_or_else(|| panic!("{}: no error shown", case.name));
        assert!(error.contains(&case.files[0].0), "{}: {error}", case.name);
        assert!(
            !error.to_lowercase().contains("panic"),
            "{}: {error}",
            case.name
        );
        assert_eq!(
            app.viewer.settings().scene,
            "builtin:checker",
            "{}",
            case.name
        );
        assert!(
            app.viewer.scene().is_some(),
            "{}: the scene was dropped",
            case.name
        );
        h.state_mut().viewer.apply(Command::DismissError);
    }
    // The kept scene still renders after all of them.
    h.state_mut().viewer.apply(Command::Rerender);
    h.run_steps(3);
    assert!(h.state().viewer.frame().is_some());
}

#[test]
fn the_help_window_lists_every_shortcut_from_the_commands() {
    if !support::wgpu_adapter("the_help_window_lists_every_shortcut_from_the_commands") {
        return;
    }
    let mut h = harness();
    let count = |h: &Harness<'static, ViewerApp>, name: &str| h.query_all_by_label(name).count();
    let closed: Vec<usize> = Command::listed()
        .iter()
        .map(|c| count(&h, &c.name()))
        .collect();
    h.key_press(Key::F1);
    h.run_steps(2);
    assert!(h.state().viewer.settings().panels.help);
    for (c, before) in Command::listed().iter().zip(closed) {
        assert!(
            count(&h, &c.name()) > before,
            "the help window does not list {}",
            c.name()
        );
    }
}

#[test]
fn the_image_pipeline_shows_the_same_pixels_as_egui_s_image_mesh() {
    if !support::wgpu_adapter("the_image_pipeline_shows_the_same_pixels_as_egui_s_image_mesh") {
        return;
    }
    // Each view, whether it maps texels to whole screen pixels (then no edge can round
    // either way and the images must be equal), and how to get there.
    type View = fn(&mut ViewerApp);
    let views: [(&str, bool, View); 5] = [
        ("fitted, split at 0.3", false, |app| {
            app.viewer.apply(Command::SetSplit(0.3))
        }),
        ("A alone, zoomed 8x past the viewport", true, |app| {
            app.viewer.apply(Command::SetCompare(CompareMode::OnlyA));
            app.viewer
                .apply(Command::SetImageView(footprint_app::viewer::ImageView {
                    zoom: Some(8.0),
                    offset: footprint_core::glam::Vec2::new(300.0, -120.0),
                }));
        }),
        ("split, zoomed 3x, panned left", true, |app| {
            app.viewer
                .apply(Command::SetImageView(footprint_app::viewer::ImageView {
                    zoom: Some(3.0),
                    offset: footprint_core::glam::Vec2::new(-250.0, 40.0),
                }));
        }),
        ("B alone, 1:1", true, |app| {
            app.viewer.apply(Command::SetCompare(CompareMode::OnlyB));
            app.viewer.apply(Command::ZoomOneToOne);
        }),
        ("the difference", false, |app| {
            app.viewer
                .apply(Command::SetCompare(CompareMode::Difference))
        }),
    ];
    for (name, whole_pixels, view) in views {
        let mut shots = Vec::new();
        for pipeline in [true, false] {
            let mut h = harness_drawing(settings(), FixedDialogs::default(), pipeline);
            view(h.state_mut());
            h.run_steps(3);
            let app = h.state();
            // The pipeline drew this frame's image, or the comparison would be of egui's
            // mesh with itself.
            assert_eq!(
                app.image_draws_by_pipeline > 0,
                pipeline,
                "{name}: pipeline {pipeline}"
            );
            let viewport = app.viewport_rect.expect("laid out");
            let ppp = h.ctx.pixels_per_point();
            shots.push((h.render().expect("rendered"), viewport, ppp));
        }
        let (a, viewport, ppp) = &shots[0];
        let b = &shots[1].0;
        // The viewport only: the status bar shows rays per second.
        let (x0, y0) = (
            (viewport.left() * ppp) as u32,
            (viewport.top() * ppp) as u32,
        );
        let (x1, y1) = (
            ((viewport.right() * ppp) as u32).min(a.width()),
            ((viewport.bottom() * ppp) as u32).min(a.height()),
        );
        // Where a pixel centre lies within rounding of a texel edge, the two paths may pick
        // either texel (egui's mesh interpolates its own uv): such an edge moves by one
        // screen pixel (both edges at a texel's corner). So every pixel must equal the other
        // image's pixel there or at one of its 8 neighbours, and only edge pixels may differ.
        let (mut differ, mut moved_more) = (0, 0);
        let mut first = None;
        for y in y0..y1 {
            for x in x0..x1 {
                let p = a.get_pixel(x, y);
                if p == b.get_pixel(x, y) {
                    continue;
                }
                differ += 1;
                let around = [
                    (-1, -1),
                    (0, -1),
                    (1, -1),
                    (-1, 0),
                    (1, 0),
                    (-1, 1),
                    (0, 1),
                    (1, 1),
                ];
                let near = around.iter().any(|(dx, dy)| {
                    let (nx, ny) = (x as i64 + dx, y as i64 + dy);
                    nx >= x0 as i64
                        && ny >= y0 as i64
                        && nx < x1 as i64
                        && ny < y1 as i64
                        && b.get_pixel(nx as u32, ny as u32) == p
                });
                if !near {
                    moved_more += 1;
                    first.get_or_insert((x, y, *p, *b.get_pixel(x, y)));
                }
            }
        }
        let total = (x1 - x0) * (y1 - y0);
        println!("{name}: {differ} of {total} viewport pixels differ, {moved_more} not at an edge");
        if moved_more > 0 || differ * 100 > total || (whole_pixels && differ > 0) {
            let dir = scratch("viewer-image-pipeline");
            a.save(dir.join("pipeline.png")).unwrap();
            b.save(dir.join("mesh.png")).unwrap();
            panic!(
                "{name}: {differ} of {total} viewport pixels differ, {moved_more} by more than \
                 a texel edge moved one pixel, the first (x, y, pipeline, mesh) {first:?}; \
                 both images in {}",
                dir.display()
            );
        }
    }
}

#[test]
fn snapshot_of_the_viewer_on_builtin_checker() {
    if !support::wgpu_adapter("snapshot_of_the_viewer_on_builtin_checker") {
        return;
    }
    let mut s = settings();
    // The statistics panel shows load times, which vary between runs.
    s.panels.stats = false;
    let mut h = harness_with(s, FixedDialogs::default());
    // The status bar shows rays per second: mask it.
    let status = h.state().status_rect.expect("laid out");
    h.mask(status);
    h.snapshot("viewer_checker");
}

#[test]
fn scene_menu_loads_a_builtin_and_the_scene_changes() {
    if !support::wgpu_adapter("scene_menu_loads_a_builtin_and_the_scene_changes") {
        return;
    }
    let mut h = harness();
    h.state_mut()
        .viewer
        .apply(Command::OpenScene("builtin:room".into()));
    h.run_steps(3);
    let app = h.state();
    assert_eq!(app.viewer.settings().scene, "builtin:room");
    assert!(app.viewer.progress().unwrap().0.finished);
    let scene = Scene::load("builtin:room").unwrap();
    assert_eq!(
        app.viewer.scene().unwrap().scene.triangle_count(),
        scene.triangle_count()
    );
}

#[test]
fn clicking_a_pixel_inspects_what_footprint_inspect_reports() {
    if !support::wgpu_adapter("clicking_a_pixel_inspects_what_footprint_inspect_reports") {
        return;
    }
    let mut h = harness();
    let viewport = h.state().viewport_rect.expect("laid out");
    // The image is fitted and centred: the viewport's centre is the render's centre pixel;
    // a little below it is the grazing checker plane.
    let at = Pos2::new(
        viewport.center().x,
        viewport.center().y + viewport.height() * 0.2,
    );
    h.hover_at(at);
    h.run_steps(1);
    h.get_by_label("Filter A (left)"); // the UI is up
    h.drag_at(at);
    h.drop_at(at);
    h.run_steps(3);
    let app = h.state();
    let [x, y] = app
        .viewer
        .inspected()
        .expect("the click opened the inspector");
    let inspection = app.viewer.inspection().cloned().expect("inspected");
    assert!(inspection.stats.is_some(), "pixel ({x}, {y}) is textured");
    // The same pixel through the real binary, with the same (default) settings.
    let out = footprint_tests::run(&[
        "inspect",
        "builtin:checker",
        "--pixel",
        &format!("{x},{y}"),
        "--size",
        &format!("{}x{}", RENDER[0], RENDER[1]),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let cli: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let ours = serde_json::to_value(&inspection).unwrap();
    assert_eq!(ours["k"], cli["k"]);
    assert_eq!(ours["stats"], cli["stats"]);
    // The fragments: the same count, cases and cells, and the same numbers to the last few
    // ulps (the binary is built with the dev profile and this test with the test profile's
    // optimisation level; last-ulp differences in the corner coordinates were seen).
    let (a, b) = (
        ours["fragments"].as_array().unwrap(),
        cli["fragments"].as_array().unwrap(),
    );
    assert_eq!(a.len(), b.len());
    for (fa, fb) in a.iter().zip(b) {
        assert_eq!(fa["case"], fb["case"]);
        assert_eq!(fa["cells_read"], fb["cells_read"]);
        let close = |x: &serde_json::Value, y: &serde_json::Value| {
            let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
            (x - y).abs() <= 1e-12 * x.abs().max(y.abs()).max(1e-300)
        };
        assert!(close(&fa["area"], &fb["area"]));
        for c in 0..4 {
            assert!(
                close(&fa["rect"][c], &fb["rect"][c]),
                "{} vs {}",
                fa["rect"],
                fb["rect"]
            );
            assert!(close(&fa["weighted_rgba"][c], &fb["weighted_rgba"][c]));
        }
    }
    assert_eq!(ours["footprint"]["kind"], cli["footprint"]["kind"]);
    // The overlay draws, level by level, the cells the walk read.
    let overlay = app.viewer.overlay().cloned().unwrap();
    let by_level = &inspection.stats.as_ref().unwrap().cells_by_level.0;
    for (level, &n) in by_level.iter().enumerate() {
        assert_eq!(
            overlay.whole_by_level[level] + overlay.partial_by_level[level],
            n as u64,
            "level {level}"
        );
    }
    let drawn = overlay.cells.len() as u64;
    assert_eq!(drawn, inspection.stats.as_ref().unwrap().cells_read as u64);
    // The inspector window shows its title and the marked pixel follows the arrow keys.
    h.get_by_label_contains("Pixel inspector");
    h.key_press(Key::ArrowRight);
    h.run_steps(2);
    assert_eq!(h.state().viewer.inspected(), Some([x + 1, y]));
    // A what-if k for this pixel alone changes its cells, not the global setting.
    let k = h.state().viewer.inspection().unwrap().k.unwrap();
    let cells_before = h
        .state()
        .viewer
        .inspection()
        .unwrap()
        .stats
        .unwrap()
        .cells_read;
    h.state_mut()
        .viewer
        .apply(Command::SetInspectK(Some(k.saturating_sub(2))));
    h.run_steps(2);
    let app = h.state();
    let what_if = app.viewer.inspection().unwrap();
    assert_eq!(what_if.k, Some(k.saturating_sub(2)));
    assert_ne!(what_if.stats.unwrap().cells_read, cells_before);
    assert_eq!(app.viewer.settings().k, LodChoice::default());
}

#[test]
fn the_reference_gives_psnr_and_flip_for_both_sides() {
    if !support::wgpu_adapter("the_reference_gives_psnr_and_flip_for_both_sides") {
        return;
    }
    let mut s = settings();
    s.reference_samples = 4;
    let mut h = harness_with(s, FixedDialogs::default());
    h.key_press(Key::R);
    h.run_steps(3);
    let m = h
        .state()
        .viewer
        .metrics()
        .expect("metrics after the reference");
    assert!(m.psnr_a_db.is_finite() && m.psnr_b_db.is_finite(), "{m:?}");
    // The exact filter is closer to the supersampled box than bilinear is.
    assert!(m.psnr_a_db > m.psnr_b_db, "{m:?}");
    assert!(m.flip_a < m.flip_b, "{m:?}");
    // A camera move makes the reference stale.
    h.state_mut().viewer.apply(Command::Orbit {
        yaw_rad: 0.1,
        pitch_rad: 0.0,
    });
    h.run_steps(2);
    assert!(h.state().viewer.metrics().is_none());
}

#[test]
fn a_heat_map_overlay_shows_its_legend_without_tracing_again() {
    if !support::wgpu_adapter("a_heat_map_overlay_shows_its_legend_without_tracing_again") {
        return;
    }
    use footprint_core::metrics::Aov;
    let mut h = harness();
    let generation = h.state().viewer.job_generation();
    h.get_by_label("overlay").click();
    h.run_steps(2);
    h.get_by_label("k").click();
    h.run_steps(3);
    let app = h.state();
    assert_eq!(app.viewer.settings().overlay, Some(Aov::K));
    let heat = app.viewer.heat().cloned().expect("a heat map");
    assert_eq!(heat.image.dimensions(), (RENDER[0], RENDER[1]));
    // The histogram counts every textured-or-not hit pixel once.
    let hits = side_a(app).hits().iter().filter(|p| p.is_hit()).count() as u64;
    assert_eq!(heat.histogram.iter().map(|b| b.1).sum::<u64>(), hits);
    // No new job: the overlay comes from the framebuffer's statistics.
    assert_eq!(app.viewer.job_generation(), generation);
    h.get_by_label_contains("(misses black)");
    let status = h.state().status_rect.expect("laid out");
    h.mask(status);
    h.snapshot("viewer_heat_k");
    // Cells on one level, with the level in the status bar's statistic.
    h.state_mut()
        .viewer
        .apply(Command::SetOverlay(Some(Aov::CellsOnLevel(6))));
    h.run_steps(2);
    assert_eq!(h.state().viewer.heat().unwrap().aov, Aov::CellsOnLevel(6));
    assert_eq!(h.state().viewer.job_generation(), generation);
}

#[test]
fn heat_maps_are_made_off_the_ui_thread_and_never_stand_for_another_statistic() {
    use footprint_core::metrics::{Aov, heat_map};
    use std::time::{Duration, Instant};
    // The viewer as the window runs it (not the tests' blocking mode).
    let mut viewer = footprint_app::viewer::Viewer::new(
        settings(),
        Arc::new(|| {}),
        Box::new(FixedDialogs::default()),
        false,
    );
    let until = |viewer: &mut footprint_app::viewer::Viewer,
                 what: &str,
                 done: &dyn Fn(&footprint_app::viewer::Viewer) -> bool| {
        let start = Instant::now();
        while !done(viewer) {
            assert!(
                start.elapsed() < Duration::from_secs(60),
                "timed out waiting for {what}"
            );
            viewer.update();
            std::thread::sleep(Duration::from_millis(5));
        }
    };
    until(&mut viewer, "the full pass", &|v| {
        v.progress().is_some_and(|(p, _)| p.finished) && v.frame().is_some()
    });
    viewer.apply(Command::SetOverlay(Some(Aov::K)));
    viewer.update();
    until(&mut viewer, "the k map", &|v| v.heat().is_some());
    let renderer = viewer.scene().unwrap().renderer.clone();
    let heat = viewer.heat().cloned().unwrap();
    assert_eq!(heat.aov, Aov::K);
    assert_eq!(
        heat.image,
        renderer.with_framebuffer(|fb| heat_map(fb, Aov::K).0)
    );
    // Switching the statistic drops the old map at once; the new one follows.
    viewer.apply(Command::SetOverlay(Some(Aov::Cells)));
    viewer.update();
    assert!(viewer.heat().is_none_or(|h| h.aov == Aov::Cells));
    until(&mut viewer, "the cells map", &|v| v.heat().is_some());
    assert_eq!(
        viewer.heat().unwrap().image,
        renderer.with_framebuffer(|fb| heat_map(fb, Aov::Cells).0)
    );
}

#[test]
fn saving_the_view_keeps_the_heat_map_as_shown() {
    if !support::wgpu_adapter("saving_the_view_keeps_the_heat_map_as_shown") {
        return;
    }
    use footprint_core::metrics::{Aov, blend_over};
    let dir = scratch("viewer-heat-export");
    let path = dir.join("heat-view.png");
    let dialogs = FixedDialogs {
        open: None,
        save: Some(path.clone()),
        ..Default::default()
    };
    let mut h = harness_with(settings(), dialogs);
    let plain = h.state().viewer.image_to_save(true).expect("an image");
    h.state_mut()
        .viewer
        .apply(Command::SetOverlay(Some(Aov::Cells)));
    h.state_mut().viewer.apply(Command::SetOverlayOpacity(0.6));
    h.run_steps(2);
    let heat = h.state().viewer.heat().cloned().expect("a heat map");
    h.state_mut().viewer.apply(Command::SaveView);
    h.run_steps(2);
    assert!(
        h.state().viewer.error().is_none(),
        "{:?}",
        h.state().viewer.error()
    );
    let saved = image::open(&path).unwrap().to_rgba8();
    assert_eq!(saved, blend_over(&plain, &heat.image, 0.6).unwrap());
    assert_ne!(saved, plain, "the overlay is in the file");
    // The metadata says what was blended.
    let meta = h.state().viewer.metadata(true);
    let image = &meta.iter().find(|(k, _)| k == "footprint:image").unwrap().1;
    assert!(image.contains("heat map of cells"), "{image}");
}

#[test]
fn the_inspector_saves_its_view_and_data_and_shows_the_neighbours() {
    if !support::wgpu_adapter("the_inspector_saves_its_view_and_data_and_shows_the_neighbours") {
        return;
    }
    let dir = scratch("viewer-inspector-export");
    let path = dir.join("pixel.png");
    let dialogs = FixedDialogs {
        open: None,
        save: Some(path.clone()),
        ..Default::default()
    };
    let mut h = harness_with(settings(), dialogs);
    // A ground pixel well inside the image: its eight neighbours are on the same texture.
    h.state_mut().viewer.apply(Command::Inspect([160, 150]));
    h.state_mut().viewer.apply(Command::ToggleNeighbours);
    h.run_steps(2);
    assert_eq!(h.state().viewer.neighbour_quads().len(), 8);
    h.get_by_label("Save view and data…").click();
    h.run_steps(2);
    let app = h.state();
    assert!(app.viewer.error().is_none(), "{:?}", app.viewer.error());
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(path.with_extension("json")).unwrap()).unwrap();
    // Compared as the same text parsed back (the file is written through a JSON value, as
    // `footprint inspect` prints it; serde_json's parser is not exact to the last ulp).
    let value = serde_json::to_value(app.viewer.inspection().unwrap()).unwrap();
    let ours = serde_json::to_string_pretty(&value).unwrap();
    assert_eq!(
        json,
        serde_json::from_str::<serde_json::Value>(&ours).unwrap()
    );
    let png = image::open(&path).unwrap().to_rgba8();
    // About 512 pixels on a side, framing the footprint: its yellow outline is in it.
    assert!(
        png.width() >= 256 && png.width() <= 1024,
        "{:?}",
        png.dimensions()
    );
    let yellow = png.pixels().filter(|p| p.0[..3] == [255, 200, 0]).count();
    assert!(yellow > 20, "{yellow} outline pixels");
}

#[test]
fn shimmer_mode_measures_what_flickers_on_a_dolly() {
    if !support::wgpu_adapter("shimmer_mode_measures_what_flickers_on_a_dolly") {
        return;
    }
    let mut s = settings();
    s.reference_samples = 4;
    let mut h = harness_with(s, FixedDialogs::default());
    h.state_mut().viewer.apply(Command::RecordShimmer(4));
    h.run_steps(3);
    let shimmer = h.state().viewer.shimmer().cloned().expect("recording");
    let st = shimmer.lock().unwrap().clone();
    assert!(st.error.is_none(), "{:?}", st.error);
    assert_eq!((st.done, st.sides[0].len(), st.sides[1].len()), (4, 4, 4));
    let [a, b] = st.flicker.expect("measured");
    // The exact box filter shimmers less than bilinear on the grazing checkerboard.
    assert!(a < b, "quadtree {a} against bilinear {b}");
    let maps = st.maps.as_ref().unwrap();
    assert_eq!(maps[0].dimensions(), (RENDER[0] / 2, RENDER[1] / 2));
    // The window names both sides with their flicker.
    assert!(h.query_all_by_label_contains("flicker").count() >= 2);
    let status = h.state().status_rect.expect("laid out");
    h.mask(status);
    h.snapshot("viewer_shimmer");
}

#[test]
fn zoomed_in_the_inspected_pixel_shows_its_cells_inside_it() {
    if !support::wgpu_adapter("zoomed_in_the_inspected_pixel_shows_its_cells_inside_it") {
        return;
    }
    let mut h = harness();
    let (x, y) = (160u32, 150u32);
    h.state_mut().viewer.apply(Command::Inspect([x, y]));
    // 128 screen pixels per rendered pixel, the inspected one left of the inspector window.
    let zoom = 128.0f32;
    h.state_mut()
        .viewer
        .apply(Command::SetImageView(footprint_app::viewer::ImageView {
            zoom: Some(zoom),
            offset: footprint_core::glam::Vec2::new(
                -((x as f32 + 0.5) - RENDER[0] as f32 / 2.0) * zoom - 260.0,
                -((y as f32 + 0.5) - RENDER[1] as f32 / 2.0) * zoom,
            ),
        }));
    h.state_mut().viewer.apply(Command::CloseShimmer);
    h.run_steps(3);
    let app = h.state();
    let map = app.viewer.pixel_map().expect("the hit's uv → pixel map");
    // The quad maps onto the inspected pixel's square.
    let quad = app
        .viewer
        .inspection()
        .unwrap()
        .footprint
        .as_ref()
        .unwrap()
        .uv;
    let tl = map.map(quad[0]).unwrap();
    assert!(
        (tl[0] - x as f64).abs() < 1e-3 && (tl[1] - y as f64).abs() < 1e-3,
        "{tl:?}"
    );
    let status = h.state().status_rect.expect("laid out");
    h.mask(status);
    h.snapshot("viewer_pixel_inside");
}

#[test]
fn the_inspector_saves_its_view_at_the_chosen_scale() {
    if !support::wgpu_adapter("the_inspector_saves_its_view_at_the_chosen_scale") {
        return;
    }
    let dir = scratch("viewer-inspector-scale");
    let path = dir.join("pixel.png");
    let dialogs = FixedDialogs {
        open: None,
        save: Some(path.clone()),
        ..Default::default()
    };
    let mut h = harness_with(settings(), dialogs);
    h.state_mut().viewer.apply(Command::Inspect([160, 150]));
    h.run_steps(2);
    let auto = h.state().viewer.inspection_picture().expect("a picture");
    for px in [1u32, 3, 8] {
        h.state_mut()
            .viewer
            .apply(Command::SetInspectExportScale(Some(px)));
        h.run_steps(1);
        let picture = h.state().viewer.inspection_picture().unwrap();
        assert_eq!(picture.px_per_cell, px);
        // The window framing the footprint does not change with the scale; the picture is
        // that many pixels per cell.
        assert_eq!(picture.side_cells, auto.side_cells);
        let side = auto.side_cells * px;
        assert_eq!(picture.image.dimensions(), (side, side));
        h.state_mut().viewer.apply(Command::SaveInspection);
        h.run_steps(1);
        assert!(
            h.state().viewer.error().is_none(),
            "{:?}",
            h.state().viewer.error()
        );
        let png = image::open(&path).unwrap().to_rgba8();
        assert_eq!(png, picture.image, "{px} px per cell");
    }
    // Out-of-range scales are kept to what the drawing supports.
    h.state_mut()
        .viewer
        .apply(Command::SetInspectExportScale(Some(1000)));
    let max = footprint_app::viewer::MAX_EXPORT_PX_PER_CELL;
    assert_eq!(h.state().viewer.inspect_export_px_per_cell(), Some(max));
}

#[test]
fn a_heat_map_alone_is_saved_as_core_makes_it() {
    if !support::wgpu_adapter("a_heat_map_alone_is_saved_as_core_makes_it") {
        return;
    }
    use footprint_core::metrics::{Aov, heat_map};
    let dir = scratch("viewer-heat-alone");
    let path = dir.join("heat.png");
    let dialogs = FixedDialogs {
        open: None,
        save: Some(path.clone()),
        ..Default::default()
    };
    let mut h = harness_with(settings(), dialogs);
    // Without a heat map there is nothing to save, and the user is told so.
    h.state_mut().viewer.apply(Command::SaveHeatMap);
    assert!(h.state().viewer.error().is_some());
    assert!(!path.exists());
    h.state_mut().viewer.apply(Command::DismissError);
    h.state_mut()
        .viewer
        .apply(Command::SetOverlay(Some(Aov::Fragments)));
    h.run_steps(2);
    // The File menu offers the save.
    h.get_by_label("File").click();
    h.run_steps(2);
    h.get_by_label_contains("Save heat map").click();
    h.run_steps(2);
    assert!(
        h.state().viewer.error().is_none(),
        "{:?}",
        h.state().viewer.error()
    );
    let saved = image::open(&path).unwrap().to_rgba8();
    let (expected, _) = heat_map(&side_a(h.state()), Aov::Fragments);
    assert_eq!(saved, expected);
    let text = footprint_app::viewer::export::read_png_text(&path).unwrap();
    let image = &text.iter().find(|(k, _)| k == "footprint:image").unwrap().1;
    assert!(image.starts_with("heat map of fragments"), "{image}");
    // A second save asks before replacing the file.
    h.state_mut().viewer.apply(Command::SaveHeatMap);
    let pending = h
        .state()
        .viewer
        .pending_overwrite()
        .cloned()
        .expect("asked");
    assert_eq!(
        pending.request,
        footprint_app::viewer::DialogRequest::SaveHeatMap
    );
    h.state_mut().viewer.apply(Command::ConfirmOverwrite(true));
    assert!(h.state().viewer.error().is_none());
    assert_eq!(image::open(&path).unwrap().to_rgba8(), expected);
}

#[test]
fn snapshot_of_the_texture_view_alone() {
    if !support::wgpu_adapter("snapshot_of_the_texture_view_alone") {
        return;
    }
    // The Gaussian kernel under the exact mode: the quad, its three squares with their
    // weights, and (k = N, bilinear) the texels read with their weights written in them.
    let mut s = settings();
    s.pixel_filter = footprint_core::filter::PixelFilter::Gauss;
    // A tall window, so that the inspector shows its texture view without scrolling.
    let mut h = Harness::builder()
        .with_size(egui::vec2(1100.0, 1500.0))
        .wgpu()
        .build_eframe(move |cc| {
            ViewerApp::new(&cc.egui_ctx, s, Box::new(FixedDialogs::default()), true)
        });
    h.run_steps(3);
    h.state_mut().viewer.apply(Command::Inspect([160, 150]));
    h.state_mut().viewer.apply(Command::CloseShimmer);
    h.run_steps(3);
    let app = h.state();
    let o = app.viewer.overlay().cloned().expect("inspected");
    assert_eq!(o.gauss_parts.len(), 3);
    assert!(o.cells.iter().any(|(_, c)| !c.whole), "boundary cells");
    // The kernel's table lists each square's weight.
    let parts = app
        .viewer
        .inspection()
        .unwrap()
        .gauss_parts
        .clone()
        .unwrap();
    for g in &parts {
        let weight = format!("{:.3}", g.weight);
        assert!(h.query_all_by_label(&weight).count() >= 1, "{weight}");
    }
    let rect = h.state().texture_view_rect.expect("laid out");
    let ppp = h.ctx.pixels_per_point();
    let full = h.render().expect("rendered");
    let crop = image::imageops::crop_imm(
        &full,
        (rect.min.x * ppp) as u32,
        (rect.min.y * ppp) as u32,
        (rect.width() * ppp) as u32,
        (rect.height() * ppp) as u32,
    )
    .to_image();
    egui_kittest::image_snapshot(&crop, "viewer_texture_view");
}

#[test]
fn hovering_a_boundary_cell_marks_its_table_row_and_the_reverse() {
    if !support::wgpu_adapter("hovering_a_boundary_cell_marks_its_table_row_and_the_reverse") {
        return;
    }
    use footprint_core::footprint::fragments::FragmentMode;
    // Cell slabs under the bilinear reconstruction: widened fragments with partial level-k
    // cells; a fixed coarse k makes the cells large in the view.
    let mut s = settings();
    s.fragments = FragmentMode::CellSlabs;
    let mut h = Harness::builder()
        .with_size(egui::vec2(1100.0, 1500.0))
        .wgpu()
        .build_eframe(move |cc| {
            ViewerApp::new(&cc.egui_ctx, s, Box::new(FixedDialogs::default()), true)
        });
    h.run_steps(3);
    h.state_mut().viewer.apply(Command::Inspect([160, 150]));
    h.state_mut().viewer.apply(Command::SetInspectK(Some(5)));
    h.state_mut().viewer.apply(Command::CloseShimmer);
    h.run_steps(3);
    let o = h.state().viewer.overlay().cloned().expect("inspected");
    assert!(o.widened, "bilinear widens the cut");
    let (index, cell) = o
        .cells
        .iter()
        .enumerate()
        .map(|(i, (_, c))| (i, c.clone()))
        .find(|(_, c)| !c.whole)
        .expect("a partial cell");
    // The pointer over the cell in the view marks it.
    let centre = [
        (cell.rect[0] + cell.rect[2]) * 0.5,
        (cell.rect[1] + cell.rect[3]) * 0.5,
    ];
    let at = h.state().texture_view_pos(centre).expect("drawn");
    assert!(h.state().texture_view_rect.unwrap().contains(at));
    h.hover_at(at);
    h.run_steps(2);
    assert_eq!(h.state().hovered_cell(), Some(index));
    // Away from the view, nothing is marked; over the cell's weight in the table, it is.
    h.hover_at(Pos2::new(5.0, 1400.0));
    h.run_steps(2);
    assert_eq!(h.state().hovered_cell(), None);
    let weight = format!("{:.4}", cell.weight);
    let row = h
        .query_all_by_label(&weight)
        .next()
        .expect("the table lists the weight");
    let at = row.rect().center();
    h.hover_at(at);
    h.run_steps(2);
    let marked = h.state().hovered_cell().expect("a row is hovered");
    assert_eq!(o.cells[marked].1.weight, cell.weight);
}

/// A label's text as accesskit holds it (its value, else its label).
fn node_text(node: &egui_kittest::Node<'_>) -> String {
    use egui_kittest::kittest::NodeT;
    let n = node.accesskit_node();
    n.value()
        .or_else(|| n.label())
        .unwrap_or_else(|| panic!("no text: {node:?}"))
}

/// The status bar over B (bilinear, which reads the texture itself) prints its k as "–",
/// not as 0.00 (level 0 is the 1 × 1 root); over A (quadtree) it prints the level read.
#[test]
fn the_status_bar_prints_no_level_for_a_point_filter() {
    if !support::wgpu_adapter("the_status_bar_prints_no_level_for_a_point_filter") {
        return;
    }
    let mut h = harness();
    let viewport = h.state().viewport_rect.expect("laid out");
    // The grazing checker plane, a quarter of the viewport right (B) and left (A) of the
    // centre, where the split line is.
    let below = viewport.center().y + viewport.height() * 0.2;
    h.hover_at(Pos2::new(
        viewport.center().x + viewport.width() * 0.25,
        below,
    ));
    h.run_steps(2);
    let b = h.get_by_label_contains("  sRGB ");
    let text = node_text(&b);
    assert!(text.starts_with("B ("), "{text}");
    assert!(text.contains("  k –  "), "{text}");
    h.hover_at(Pos2::new(
        viewport.center().x - viewport.width() * 0.25,
        below,
    ));
    h.run_steps(2);
    let a = h.get_by_label_contains("  sRGB ");
    let text = node_text(&a);
    assert!(text.starts_with("A ("), "{text}");
    let k = text.split("  k ").nth(1).and_then(|t| t.split("  ").next());
    let level: f32 = k
        .and_then(|k| k.parse().ok())
        .unwrap_or_else(|| panic!("{text}"));
    assert!(level > 0.0, "{text}");
}

/// With bilinear as A, the k heat map has no value (bilinear reads no pyramid level): the
/// legend says so instead of a range of 0 … 0, and the map is black.
#[test]
fn a_k_heat_map_of_a_point_filter_says_it_has_no_value() {
    if !support::wgpu_adapter("a_k_heat_map_of_a_point_filter_says_it_has_no_value") {
        return;
    }
    use footprint_core::metrics::Aov;
    let mut h = harness_with(
        ViewerSettings {
            filter_a: footprint_core::filter::FilterKind::Bilinear,
            ..settings()
        },
        FixedDialogs::default(),
    );
    h.state_mut()
        .viewer
        .apply(Command::SetOverlay(Some(Aov::K)));
    h.run_steps(3);
    let heat = h.state().viewer.heat().cloned().expect("a heat map");
    assert_eq!(heat.range, None);
    assert!(heat.histogram.is_empty());
    assert!(heat.image.pixels().all(|p| p.0 == [0, 0, 0, 255]));
    h.get_by_label_contains("no pixel of A has a value");
}
