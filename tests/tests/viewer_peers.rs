//! The viewer with the peers of the exact filter (`aniso`, the hardware sampler's model, and
//! `stf`, stochastic texture filtering), driven headless on lavapipe through egui_kittest:
//! their controls, what the status bar says about them, and the title and exports around
//! them. Where no wgpu adapter exists every test is skipped with a visible line (`support`),
//! and fails instead under CI.

use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use exr::prelude::traits::*;
use footprint_app::viewer::app::ViewerApp;
use footprint_app::viewer::{FixedDialogs, RenderSize, ViewerSettings};
use footprint_core::filter::FilterKind;

mod support;

fn settings(filter_a: FilterKind, filter_b: FilterKind) -> ViewerSettings {
    ViewerSettings {
        size: RenderSize::Fixed {
            width_px: 160,
            height_px: 90,
        },
        sample_budget: 1,
        filter_a,
        filter_b,
        ..Default::default()
    }
}

fn harness(settings: ViewerSettings, dialogs: FixedDialogs) -> Harness<'static, ViewerApp> {
    let mut h = Harness::builder()
        .with_size(egui::vec2(1100.0, 720.0))
        .wgpu()
        .build_eframe(move |cc| {
            ViewerApp::new(&cc.egui_ctx, settings, Box::new(dialogs), true)
                .with_image_pipeline(cc.wgpu_render_state.as_ref())
        });
    h.run_steps(3);
    h
}

/// The max-anisotropy control shows only while a side runs `aniso`, and a click on a rate
/// re-filters with it (the job's options follow).
#[test]
fn the_max_anisotropy_control_shows_for_aniso_and_sets_the_option() {
    if !support::wgpu_adapter("the_max_anisotropy_control_shows_for_aniso_and_sets_the_option") {
        return;
    }
    let h = harness(
        settings(FilterKind::Quadtree, FilterKind::Bilinear),
        FixedDialogs::default(),
    );
    assert!(
        h.query_by_label("Max anisotropy (aniso)").is_none(),
        "shown without aniso"
    );
    drop(h);
    let mut h = harness(
        settings(FilterKind::Quadtree, FilterKind::Aniso),
        FixedDialogs::default(),
    );
    h.get_by_label("Max anisotropy (aniso)");
    assert_eq!(h.state().viewer.settings().max_anisotropy, 16);
    h.get_by_label("4×").click();
    h.run_steps(3);
    let viewer = &h.state().viewer;
    assert_eq!(viewer.settings().max_anisotropy, 4);
    assert_eq!(viewer.settings().filter_options().max_anisotropy, 4);
    assert!(
        viewer
            .describe_filter(FilterKind::Aniso)
            .contains("max anisotropy 4"),
        "{}",
        viewer.describe_filter(FilterKind::Aniso)
    );
}

/// The text of the status bar's stf label, found by its words.
fn stf_label(h: &Harness<'static, ViewerApp>) -> Option<String> {
    use egui_kittest::kittest::NodeT;
    h.query_by_label_contains("samples/px accumulated")
        .map(|n| {
            let n = n.accesskit_node();
            n.value().or_else(|| n.label()).unwrap_or_default()
        })
}

/// While a side runs `stf` the status bar says how many of its samples per pixel the
/// renderer has accumulated; the number follows the finished passes (one, then four), and
/// without stf the label is absent.
#[test]
fn the_status_bar_shows_stf_s_samples_per_pixel() {
    if !support::wgpu_adapter("the_status_bar_shows_stf_s_samples_per_pixel") {
        return;
    }
    let h = harness(
        settings(FilterKind::Quadtree, FilterKind::Bilinear),
        FixedDialogs::default(),
    );
    assert_eq!(stf_label(&h), None);
    drop(h);
    let mut h = harness(
        settings(FilterKind::Stf, FilterKind::Bilinear),
        FixedDialogs::default(),
    );
    assert_eq!(
        stf_label(&h).as_deref(),
        Some("stf A: 1 of 1 samples/px accumulated")
    );
    h.state_mut()
        .viewer
        .apply(footprint_app::viewer::Command::SetSampleBudget(4));
    h.state_mut()
        .viewer
        .apply(footprint_app::viewer::Command::SetFilterB(FilterKind::Stf));
    h.run_steps(4);
    let done = h
        .state()
        .viewer
        .progress()
        .map(|(_, r)| r.samples_per_pixel_done());
    assert_eq!(done, Some(4));
    assert_eq!(
        stf_label(&h).as_deref(),
        Some("stf A, B: 4 of 4 samples/px accumulated")
    );
}

/// The inspector on a ground pixel with `filter` as A, its texture view laid out.
fn inspecting(filter: FilterKind) -> Harness<'static, ViewerApp> {
    let mut h = harness(
        settings(filter, FilterKind::Bilinear),
        FixedDialogs::default(),
    );
    // Low on the checker ground, where the plane is seen at a grazing angle.
    h.state_mut()
        .viewer
        .apply(footprint_app::viewer::Command::Inspect([60, 70]));
    h.run_steps(4);
    h
}

/// With aniso as A the inspector's texture view draws its probes (core's shapes, placed in
/// the view where the uv lies) and names their count and level; with stf its sample.
#[test]
fn the_inspector_shows_aniso_s_probes_and_stf_s_sample() {
    if !support::wgpu_adapter("the_inspector_shows_aniso_s_probes_and_stf_s_sample") {
        return;
    }
    let h = inspecting(FilterKind::Aniso);
    let app = h.state();
    let overlay = app.viewer.overlay().cloned().expect("an overlay");
    let probes = overlay.probes.expect("aniso's probes");
    assert!(probes.centres.len() > 1, "{probes:?}");
    assert!(overlay.stf_sample.is_none());
    let view = app.texture_view_rect.expect("the texture view was drawn");
    for c in &probes.centres {
        let at = app.texture_view_pos(*c).expect("placed");
        assert!(view.contains(at), "probe {c:?} at {at:?} outside {view:?}");
    }
    let legend = format!(
        "aniso's {} trilinear probes along the major axis",
        probes.centres.len()
    );
    h.get_by_label_contains(&legend);
    drop(h);

    let h = inspecting(FilterKind::Stf);
    let app = h.state();
    let overlay = app.viewer.overlay().cloned().expect("an overlay");
    let sample = overlay.stf_sample.expect("stf's sample");
    assert!(overlay.probes.is_none());
    let view = app.texture_view_rect.expect("the texture view was drawn");
    let at = app.texture_view_pos(sample.point).expect("placed");
    assert!(view.contains(at), "{at:?} outside {view:?}");
    h.get_by_label_contains("stf's sample, the point drawn from the kernel");
}

/// Every channel of a values file by name, and its text attributes.
fn read_exr(
    file: &std::path::Path,
) -> exr::prelude::Layer<exr::prelude::AnyChannels<exr::prelude::FlatSamples>> {
    let image = exr::prelude::read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .all_layers()
        .all_attributes()
        .from_file(file)
        .expect("a readable OpenEXR");
    assert_eq!(image.layer_data.len(), 1, "one part");
    image.layer_data.into_iter().next().unwrap()
}

fn channel_names(
    layer: &exr::prelude::Layer<exr::prelude::AnyChannels<exr::prelude::FlatSamples>>,
) -> Vec<String> {
    layer
        .channel_data
        .list
        .iter()
        .map(|c| c.name.to_string())
        .collect()
}

/// File → Export values… writes, through the dialogs, the OpenEXR `render --values` writes:
/// A's colours as the framebuffer holds them, B's, the settings in the header; once the
/// reference is rendered, |A − reference| too, after asking before it replaces the file.
#[test]
fn export_values_writes_the_exr_render_values_writes() {
    if !support::wgpu_adapter("export_values_writes_the_exr_render_values_writes") {
        return;
    }
    use footprint_app::viewer::Command;
    let dir = footprint_tests::scratch_dir("viewer-export-values");
    let path = dir.join("values.exr");
    let mut h = harness(
        settings(FilterKind::Quadtree, FilterKind::Bilinear),
        FixedDialogs {
            open: None,
            save: Some(path.clone()),
            ..Default::default()
        },
    );
    h.get_by_label("File").click();
    h.run_steps(2);
    h.get_by_label_contains("Export values…").click();
    h.run_steps(2);
    assert_eq!(
        h.state().viewer.notice(),
        Some(format!("exported {}", path.display()).as_str())
    );
    let layer = read_exr(&path);
    let names = channel_names(&layer);
    for want in [
        "A.R",
        "A.A",
        "B.R",
        "k",
        "fragments",
        "cells",
        "uv.U",
        "hit",
    ] {
        assert!(names.iter().any(|n| n == want), "{want} in {names:?}");
    }
    assert!(!names.iter().any(|n| n.starts_with("diff.")), "{names:?}");
    assert_eq!(layer.size.width(), 160);
    assert_eq!(layer.size.height(), 90);
    let red: Vec<f32> = layer
        .channel_data
        .list
        .iter()
        .find(|c| c.name.to_string() == "A.R")
        .unwrap()
        .sample_data
        .values_as_f32()
        .collect();
    let fb = h
        .state()
        .viewer
        .scene()
        .unwrap()
        .renderer
        .with_framebuffer(Clone::clone);
    let fb_red: Vec<f32> = (0..90)
        .flat_map(|y| (0..160).map(move |x| (x, y)))
        .map(|(x, y)| fb.color(x, y).x)
        .collect();
    assert_eq!(red, fb_red, "A.R is filter A's framebuffer");
    match layer
        .attributes
        .other
        .get(&exr::prelude::Text::from("footprint:filter_a"))
    {
        Some(exr::prelude::AttributeValue::Text(t)) => {
            assert!(t.to_string().starts_with("quadtree"), "{t}")
        }
        other => panic!("footprint:filter_a: {other:?}"),
    }

    // With the reference rendered, the difference layer; the file exists, so it asks.
    h.state_mut().viewer.apply(Command::RenderReference);
    h.run_steps(4);
    h.state_mut().viewer.apply(Command::ExportValues);
    h.run_steps(1);
    assert!(
        h.state().viewer.pending_overwrite().is_some(),
        "asked first"
    );
    h.state_mut().viewer.apply(Command::ConfirmOverwrite(true));
    h.run_steps(1);
    let names = channel_names(&read_exr(&path));
    assert!(names.iter().any(|n| n == "diff.R"), "{names:?}");
}

/// The window title names the scene shown and follows a newly loaded one.
#[test]
fn the_title_names_the_open_scene_and_follows_a_load() {
    if !support::wgpu_adapter("the_title_names_the_open_scene_and_follows_a_load") {
        return;
    }
    let mut h = harness(
        settings(FilterKind::Quadtree, FilterKind::Bilinear),
        FixedDialogs::default(),
    );
    assert_eq!(h.state().title.as_deref(), Some("Footprint — checker"));
    h.state_mut()
        .viewer
        .apply(footprint_app::viewer::Command::OpenScene(
            "builtin:room".into(),
        ));
    for _ in 0..200 {
        h.run_steps(1);
        if h.state().viewer.loading().is_none()
            && h.state().title.as_deref() != Some("Footprint — checker")
        {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    assert_eq!(h.state().viewer.settings().scene, "builtin:room");
    assert_eq!(h.state().title.as_deref(), Some("Footprint — room"));
}

/// Where the desktop's dialog shows nothing (rfd without a portal), File → Open and
/// Ctrl+S open the in-window dialog: a folder is entered by a click, a file picked by a
/// click and opened, and a save written under a typed name, asking before it replaces one.
#[test]
fn the_in_window_dialog_opens_and_saves_where_no_native_one_opens() {
    if !support::wgpu_adapter("the_in_window_dialog_opens_and_saves_where_no_native_one_opens") {
        return;
    }
    use egui::{Key, Modifiers};
    use footprint_app::viewer::{Command, DialogRequest};
    let dir = footprint_tests::scratch_dir("viewer-in-window-dialog");
    let textures = dir.join("textures");
    std::fs::create_dir_all(&textures).unwrap();
    let texture = footprint_tests::checker_png(&textures, 16);
    let mut h = harness(
        settings(FilterKind::Quadtree, FilterKind::Bilinear),
        FixedDialogs {
            unavailable: true,
            ..Default::default()
        },
    );
    h.get_by_label("File").click();
    h.run_steps(2);
    h.get_by_label_contains("Open glTF…").click();
    // A new window's first frame only measures it.
    h.run_steps(4);
    let b = h
        .state()
        .viewer
        .file_browser()
        .cloned()
        .expect("the in-window dialog");
    assert_eq!(b.request, DialogRequest::Open);
    h.get_by_label("Open a glTF file or an image");
    // Typing a folder's path is a command like any other; then a click enters a folder.
    h.state_mut()
        .viewer
        .apply(Command::BrowserOpenFolder(dir.clone()));
    h.run_steps(2);
    h.get_by_label("textures/").click();
    h.run_steps(2);
    h.get_by_label("checker.png").click();
    h.run_steps(2);
    h.get_by_label("Open").click();
    for _ in 0..200 {
        h.run_steps(1);
        if h.state().viewer.loading().is_none()
            && h.state().viewer.settings().scene.ends_with("checker.png")
        {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    h.run_steps(2);
    assert!(
        h.state().viewer.file_browser().is_none(),
        "closed by the answer"
    );
    assert_eq!(
        std::fs::canonicalize(&h.state().viewer.settings().scene).unwrap(),
        std::fs::canonicalize(&texture).unwrap()
    );
    assert_eq!(h.state().title.as_deref(), Some("Footprint — checker.png"));

    // Ctrl+S: the dialog opens on the scene's folder; a typed name gets ".png".
    h.key_press_modifiers(Modifiers::COMMAND, Key::S);
    h.run_steps(2);
    let b = h
        .state()
        .viewer
        .file_browser()
        .cloned()
        .expect("the in-window dialog");
    assert_eq!(b.request, DialogRequest::SaveImage { view: false });
    assert_eq!(b.folder, std::fs::canonicalize(&textures).unwrap());
    h.state_mut()
        .viewer
        .apply(Command::BrowserSetName("shot".into()));
    h.run_steps(1);
    h.get_by_label("Save").click();
    h.run_steps(2);
    let shot = textures.join("shot.png");
    let saved = image::open(&shot).expect("saved as PNG").to_rgba8();
    assert_eq!(saved.dimensions(), (160, 90));
    // Again: the file exists, so it asks first.
    h.key_press_modifiers(Modifiers::COMMAND, Key::S);
    h.run_steps(2);
    h.state_mut()
        .viewer
        .apply(Command::BrowserSetName("shot.png".into()));
    h.state_mut().viewer.apply(Command::BrowserChoose);
    h.run_steps(1);
    let pending = h
        .state()
        .viewer
        .pending_overwrite()
        .cloned()
        .expect("asked");
    assert_eq!(pending.request, DialogRequest::SaveImage { view: false });
    // Cancel leaves nothing open.
    h.state_mut().viewer.apply(Command::ConfirmOverwrite(false));
    h.state_mut().viewer.apply(Command::SaveView);
    h.state_mut().viewer.apply(Command::BrowserCancel);
    h.run_steps(1);
    assert!(h.state().viewer.file_browser().is_none());
}
