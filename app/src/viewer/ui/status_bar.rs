//! The status bar: loading, the job's progress, the pixel under the cursor, the notice.

use super::app::ViewerApp;

impl ViewerApp {
    pub(super) fn status_bar(&self, ui: &mut egui::Ui) {
        ui.horizontal(|ui| {
            if let Some((spec, secs)) = self.viewer.loading() {
                ui.spinner();
                ui.label(format!("loading {spec} ({secs:.1} s)"));
                ui.separator();
            }
            if let Some((p, report)) = self.viewer.progress() {
                let spp = report.samples_per_pixel_done();
                let rays: u64 = report.passes.iter().map(|x| x.rays).sum();
                let secs: f64 = report.passes.iter().map(|x| x.elapsed_secs).sum();
                let rate = if secs > 0.0 {
                    rays as f64 / secs / 1e6
                } else {
                    0.0
                };
                let text = if p.finished {
                    format!("done: {spp} samples/px, {rate:.2} M rays/s")
                } else if let Some(e) = &report.error {
                    format!("stopped: {e}")
                } else {
                    format!(
                        "pass {}/{} (1/{}), {spp} samples/px, {rate:.2} M rays/s{}",
                        p.pass_index + 1,
                        p.pass_count,
                        p.block_px,
                        if p.refiltered { ", re-filtered" } else { "" }
                    )
                };
                ui.add(
                    egui::ProgressBar::new(p.fraction_done)
                        .desired_width(180.0)
                        .text(format!("{:.0} %", p.fraction_done * 100.0)),
                );
                ui.label(text);
                ui.separator();
                if let Some(t) = stochastic_text(&self.viewer.settings, spp) {
                    ui.label(t);
                    ui.separator();
                }
            }
            if let Some((x, y, b)) = self.hovered
                && let Some((c, hit, st)) = self.viewer.pixel(x, y, b)
            {
                let srgb = footprint_core::texture::encode_srgb8(c);
                let side = if b { "B" } else { "A" };
                let mut t = format!(
                    "{side} ({x}, {y})  sRGB {} {} {}  linear {:.4} {:.4} {:.4}",
                    srgb[0], srgb[1], srgb[2], c.x, c.y, c.z
                );
                if hit.is_hit() {
                    t += &format!(
                        "  k {}  fragments {}  cells {}  uv {:.4}, {:.4}",
                        level_text(&st),
                        st.fragments,
                        st.cells_read,
                        hit.uv.x,
                        hit.uv.y
                    );
                    if let Some(footprint_core::metrics::Aov::CellsOnLevel(l)) =
                        self.viewer.settings.overlay
                    {
                        t += &format!("  cells on L{l} {}", st.cells_by_level.on(l as u32));
                    }
                } else {
                    t += "  (background)";
                }
                ui.monospace(t);
            }
            let s = &self.viewer.settings;
            if [s.filter_a, s.filter_b].contains(&footprint_core::filter::FilterKind::Gpu)
                && let Ok(adapter) = footprint_core::filter::gpu::adapter_name()
            {
                ui.separator();
                ui.label(format!("gpu: {adapter}"));
            }
            if let Some(n) = &self.viewer.notice {
                ui.separator();
                ui.label(n);
            }
        });
    }
}

/// A pixel's final level k as the status bar and the inspector print it: "–" for a filter
/// that read no pyramid level (a point filter, the reference), which `k` = 0 would pass off
/// as the 1 × 1 root.
pub(super) fn level_text(stats: &footprint_core::filter::FilterStats) -> String {
    stats
        .level_read()
        .map_or_else(|| "–".to_owned(), |k| format!("{k:.2}"))
}

/// What the status bar says while a side runs a stochastic filter (`stf`): its samples per
/// pixel so far, the full-resolution passes accumulated, one random cell each, so the noise
/// falls as 1/√n with the passes (docs/viewer.md, "The filters and their options"). `None`
/// when neither side is stochastic.
pub(super) fn stochastic_text(
    settings: &crate::viewer::settings::ViewerSettings,
    samples_per_pixel: usize,
) -> Option<String> {
    let sides: Vec<(&str, footprint_core::filter::FilterKind)> =
        [("A", settings.filter_a), ("B", settings.filter_b)]
            .into_iter()
            .filter(|(_, f)| f.is_stochastic())
            .collect();
    let (_, kind) = sides.first()?;
    let names: Vec<&str> = sides.iter().map(|(side, _)| *side).collect();
    Some(format!(
        "{} {}: {samples_per_pixel} of {} samples/px accumulated",
        kind.name(),
        names.join(", "),
        settings.sample_budget
    ))
}
