//! The pixel inspector as it opens in a 1600 × 900 window: its texture view (the level
//! around the footprint, the quad, the fragments and the cells read) is in sight without
//! scrolling, with the data and the tables below it. Headless on lavapipe through
//! egui_kittest, in the viewer's deterministic mode, as `viewer_ui.rs`.

use egui::{Pos2, Rect};
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use footprint_app::viewer::app::ViewerApp;
use footprint_app::viewer::{Command, FixedDialogs, RenderSize, ViewerSettings};

/// The window size of a laptop screen, where the texture view once lay below the fold.
const WINDOW: [f32; 2] = [1600.0, 900.0];

fn inspector_open_at(pixel: [u32; 2]) -> Harness<'static, ViewerApp> {
    let settings = ViewerSettings {
        size: RenderSize::Fixed {
            width_px: 320,
            height_px: 180,
        },
        sample_budget: 1,
        ..Default::default()
    };
    let mut h = Harness::builder()
        .with_size(egui::vec2(WINDOW[0], WINDOW[1]))
        .wgpu()
        .build_eframe(move |cc| {
            ViewerApp::new(
                &cc.egui_ctx,
                settings,
                Box::new(FixedDialogs::default()),
                true,
            )
        });
    h.run_steps(3);
    h.state_mut().viewer.apply(Command::Inspect(pixel));
    h.run_steps(3);
    h
}

#[test]
fn the_inspector_opens_with_its_texture_view_and_quad_in_sight() {
    let mut h = inspector_open_at([160, 150]);
    let screen = Rect::from_min_size(Pos2::ZERO, egui::vec2(WINDOW[0], WINDOW[1]));
    let view = h
        .state()
        .texture_view_rect
        .expect("the texture view was laid out");
    // The whole view is on screen, not below the fold of the window's scroll area.
    assert!(
        screen.contains_rect(view),
        "the texture view {view:?} is not inside the {WINDOW:?} window"
    );
    let overlay = h.state().viewer.overlay().cloned().expect("inspected");
    // Every corner of the footprint quad is drawn inside the view.
    for corner in overlay.quad {
        let at = h
            .state()
            .texture_view_pos(corner)
            .expect("the view was drawn");
        assert!(
            view.contains(at),
            "the quad's corner {corner:?} is drawn at {at:?}, outside the view {view:?}"
        );
    }
    // The tables are still there, below the view (the fragment table's header, at least).
    let fragments = h.get_by_label_contains("Fragments (").rect();
    assert!(
        fragments.top() >= view.bottom(),
        "the fragment table {fragments:?} is not below the view {view:?}"
    );
    // The inspection's time and the status bar's rays per second vary between runs.
    let timing = h.get_by_label_contains("inspected in").rect();
    h.mask(timing);
    let status = h.state().status_rect.expect("laid out");
    h.mask(status);
    h.snapshot("viewer_inspector_layout");
}
