//! The controls panel on the left: filters, kernel, k, fragments, reconstruction,
//! shading, compare, heat map, render size, reference and frame statistics.

use egui::{Color32, Pos2, Rect, Sense, Vec2};
use footprint_core::filter::FilterKind;
use footprint_core::filter::{ANISO_MAX_ANISOTROPY_CHOICES, PixelFilter, Reconstruction};
use footprint_core::footprint::fragments::FragmentMode;
use footprint_core::footprint::lod::{DEFAULT_LOD_BIAS, LodChoice};
use footprint_core::render::Shading;
use footprint_core::texture::levels::MAX_LEVEL;

use crate::viewer::command::Command;
use crate::viewer::settings::{CompareMode, RenderSize};

use super::app::ViewerApp;

impl ViewerApp {
    pub(super) fn controls(&self, ui: &mut egui::Ui, out: &mut Vec<Command>) {
        let s = &self.viewer.settings;
        let filter_combo = |ui: &mut egui::Ui, label: &str, current: FilterKind| {
            let mut chosen = current;
            egui::ComboBox::from_label(label)
                .selected_text(current.name())
                .show_ui(ui, |ui| {
                    for &f in FilterKind::ALL {
                        // A filter that cannot run here (`gpu` without an adapter) is shown
                        // disabled, with the reason.
                        match f.unavailable_reason() {
                            Some(reason) => {
                                ui.add_enabled(false, egui::Button::selectable(false, f.name()))
                                    .on_disabled_hover_text(format!("unavailable here: {reason}"));
                            }
                            None => {
                                let r = ui.selectable_value(&mut chosen, f, f.name());
                                if f == FilterKind::Gpu
                                    && let Ok(adapter) = footprint_core::filter::gpu::adapter_name()
                                {
                                    r.on_hover_text(format!("sampled by {adapter}"));
                                }
                            }
                        }
                    }
                });
            (chosen != current).then_some(chosen)
        };
        ui.heading("Filters");
        if let Some(f) = filter_combo(ui, "Filter A (left)", s.filter_a) {
            out.push(Command::SetFilterA(f));
        }
        if let Some(f) = filter_combo(ui, "Filter B (right)", s.filter_b) {
            out.push(Command::SetFilterB(f));
        }
        ui.horizontal(|ui| {
            if ui.button("Swap A and B").clicked() {
                out.push(Command::SwapFilters);
            }
        });
        ui.separator();
        ui.label("Pixel kernel");
        ui.horizontal(|ui| {
            for p in PixelFilter::ALL {
                if ui.radio(s.pixel_filter == *p, p.name()).clicked() {
                    out.push(Command::SetPixelFilter(*p));
                }
            }
        });
        ui.label("Final level k");
        let finest = self.viewer.scene.as_ref().map_or(MAX_LEVEL, |s| {
            footprint_core::texture::finest_level_of(&s.scene.textures)
        });
        ui.horizontal(|ui| {
            let auto = matches!(s.k, LodChoice::Auto { bias } if bias == DEFAULT_LOD_BIAS);
            let bias = matches!(s.k, LodChoice::Auto { .. }) && !auto;
            let fixed = matches!(s.k, LodChoice::Fixed(_));
            if ui.radio(auto, "auto").clicked() {
                out.push(Command::SetK(LodChoice::default()));
            }
            if ui.radio(fixed, "fixed").clicked() && !fixed {
                out.push(Command::SetK(LodChoice::Fixed(finest.min(8))));
            }
            if ui.radio(bias, "bias").clicked() && !bias {
                out.push(Command::SetK(LodChoice::Auto { bias: 2.0 }));
            }
        });
        match s.k {
            LodChoice::Fixed(k) => {
                let mut v = k;
                if ui
                    .add(egui::Slider::new(&mut v, 0..=finest.max(1)).text("k"))
                    .changed()
                {
                    out.push(Command::SetK(LodChoice::Fixed(v)));
                }
            }
            LodChoice::Auto { bias } => {
                let mut v = bias;
                if ui
                    .add(
                        egui::Slider::new(&mut v, -4.0..=4.0)
                            .step_by(0.25)
                            .text("bias"),
                    )
                    .changed()
                {
                    out.push(Command::SetK(LodChoice::Auto { bias: v }));
                }
            }
        }
        ui.label("Fragments");
        ui.horizontal(|ui| {
            let f = s.fragments;
            if ui
                .radio(f == FragmentMode::Exact, "exact")
                .on_hover_text("the integral over the quad itself (no cover)")
                .clicked()
            {
                out.push(Command::SetFragments(FragmentMode::Exact));
            }
            if ui.radio(f == FragmentMode::BoundingBox, "bbox").clicked() {
                out.push(Command::SetFragments(FragmentMode::BoundingBox));
            }
            if ui
                .radio(matches!(f, FragmentMode::Slabs(_)), "slabs")
                .clicked()
                && !matches!(f, FragmentMode::Slabs(_))
            {
                out.push(Command::SetFragments(FragmentMode::Slabs(4)));
            }
            if ui.radio(f == FragmentMode::CellSlabs, "cells").clicked() {
                out.push(Command::SetFragments(FragmentMode::CellSlabs));
            }
        });
        if let FragmentMode::Slabs(n) = s.fragments {
            let mut v = n;
            if ui
                .add(
                    egui::Slider::new(&mut v, 1..=footprint_core::footprint::fragments::MAX_SLABS)
                        .text("N"),
                )
                .changed()
            {
                out.push(Command::SetFragments(FragmentMode::Slabs(v)));
            }
        }
        ui.label("Texel reconstruction");
        ui.horizontal(|ui| {
            for r in Reconstruction::ALL {
                if ui.radio(s.reconstruction == *r, r.name()).clicked() {
                    out.push(Command::SetReconstruction(*r));
                }
            }
        });
        if s.filter_a.reads_max_anisotropy() || s.filter_b.reads_max_anisotropy() {
            // Shown only while a side runs the sampler model, as the k slider follows its
            // choice: the other filters ignore the option.
            ui.label("Max anisotropy (aniso)");
            ui.horizontal(|ui| {
                for n in ANISO_MAX_ANISOTROPY_CHOICES {
                    if ui
                        .radio(s.max_anisotropy == n, format!("{n}×"))
                        .on_hover_text(
                            "the most trilinear probes along the major axis; 1× is trilinear",
                        )
                        .clicked()
                    {
                        out.push(Command::SetMaxAnisotropy(n));
                    }
                }
            });
        }
        ui.label("Shading");
        ui.horizontal(|ui| {
            for sh in [Shading::Unlit, Shading::Lambert] {
                let name = Command::SetShading(sh).name();
                if ui.radio(s.shading == sh, name).clicked() {
                    out.push(Command::SetShading(sh));
                }
            }
        });
        ui.separator();
        ui.heading("Compare");
        for m in CompareMode::ALL {
            if ui.radio(s.compare == m, m.label()).clicked() {
                out.push(Command::SetCompare(m));
            }
        }
        let mut split = s.split;
        if ui
            .add(egui::Slider::new(&mut split, 0.0..=1.0).text("split"))
            .changed()
        {
            out.push(Command::SetSplit(split));
        }
        if s.compare == CompareMode::Difference {
            let mut gain = s.difference_gain;
            if ui
                .add(
                    egui::Slider::new(&mut gain, 1.0..=256.0)
                        .logarithmic(true)
                        .text("gain"),
                )
                .changed()
            {
                out.push(Command::SetDifferenceGain(gain));
            }
            difference_legend(ui, gain);
        }
        ui.separator();
        self.overlay_controls(ui, out);
        ui.separator();
        ui.heading("Render");
        let mut follow = matches!(s.size, RenderSize::FollowPanel { .. });
        if ui.checkbox(&mut follow, "Size follows the panel").changed() {
            out.push(Command::SetSize(if follow {
                RenderSize::FollowPanel { scale: 1.0 }
            } else {
                let [w, h] = self.viewer.render_size();
                RenderSize::Fixed {
                    width_px: w,
                    height_px: h,
                }
            }));
        }
        match s.size {
            RenderSize::FollowPanel { scale } => {
                let mut v = scale;
                if ui
                    .add(egui::Slider::new(&mut v, 0.1..=2.0).text("resolution scale"))
                    .changed()
                {
                    out.push(Command::SetSize(RenderSize::FollowPanel { scale: v }));
                }
            }
            RenderSize::Fixed {
                width_px,
                height_px,
            } => {
                ui.horizontal(|ui| {
                    let (mut w, mut h) = (width_px, height_px);
                    let a = ui.add(egui::DragValue::new(&mut w).range(16..=8192).suffix(" px"));
                    ui.label("×");
                    let b = ui.add(egui::DragValue::new(&mut h).range(16..=8192).suffix(" px"));
                    if a.changed() || b.changed() {
                        out.push(Command::SetSize(RenderSize::Fixed {
                            width_px: w,
                            height_px: h,
                        }));
                    }
                });
                ui.horizontal(|ui| {
                    for (w, h) in [(640, 360), (1280, 720), (1920, 1080)] {
                        if ui.button(format!("{w}×{h}")).clicked() {
                            out.push(Command::SetSize(RenderSize::Fixed {
                                width_px: w,
                                height_px: h,
                            }));
                        }
                    }
                });
            }
        }
        let [w, h] = self.viewer.render_size();
        ui.label(format!("render size {w} × {h}"));
        let mut budget = s.sample_budget;
        if ui
            .add(egui::Slider::new(&mut budget, 1..=64).text("samples / pixel"))
            .changed()
        {
            out.push(Command::SetSampleBudget(budget));
        }
        ui.separator();
        ui.heading("Reference");
        let mut n = s.reference_samples;
        if ui
            .add(egui::Slider::new(&mut n, 2..=32).text("rays per axis"))
            .changed()
        {
            out.push(Command::SetReferenceSamples(n));
        }
        if ui
            .button("Render reference")
            .on_hover_text(Command::RenderReference.help())
            .clicked()
        {
            out.push(Command::RenderReference);
        }
        if let Some(p) = self.viewer.reference_progress() {
            if p.finished {
                ui.label(format!(
                    "reference done ({n}×{n} rays per pixel, {})",
                    s.pixel_filter.name()
                ));
            } else if !p.cancelled {
                ui.add(egui::ProgressBar::new(p.fraction_done).text("reference"));
            }
        }
        if let Some(m) = &self.viewer.metrics {
            egui::Grid::new("metrics").striped(true).show(ui, |ui| {
                ui.label("");
                ui.label("PSNR dB");
                ui.label("FLIP");
                ui.end_row();
                ui.label(format!("A {}", s.filter_a.name()));
                ui.label(format!("{:.2}", m.psnr_a_db));
                ui.label(format!("{:.4}", m.flip_a));
                ui.end_row();
                ui.label(format!("B {}", s.filter_b.name()));
                ui.label(format!("{:.2}", m.psnr_b_db));
                ui.label(format!("{:.4}", m.flip_b));
                ui.end_row();
            });
        }
        if s.panels.stats {
            ui.separator();
            ui.heading("Frame statistics");
            if let Some(stats) = self.viewer.frame_stats() {
                let [a, b] = &*stats;
                egui::Grid::new("stats").striped(true).show(ui, |ui| {
                    ui.label("");
                    ui.label("A");
                    ui.label("B");
                    ui.end_row();
                    ui.label("mean k");
                    for side in [a, b] {
                        // A point filter's or the reference's k is no level: say so.
                        ui.label(if side.level_pixels > 0 {
                            format!("{:.2}", side.k)
                        } else {
                            "–".to_owned()
                        });
                    }
                    ui.end_row();
                    ui.label("fragments / px");
                    ui.label(format!("{:.2}", a.fragments));
                    ui.label(format!("{:.2}", b.fragments));
                    ui.end_row();
                    ui.label("cells read / px");
                    ui.label(format!("{:.1}", a.cells_read));
                    ui.label(format!("{:.1}", b.cells_read));
                    ui.end_row();
                });
            }
            if let Some(scene) = &self.viewer.scene {
                ui.label(format!(
                    "{} triangles, {} textures, loaded in {:.2} s",
                    scene.scene.triangle_count(),
                    scene.scene.textures.len(),
                    scene.load_secs
                ));
                ui.label(format!(
                    "G-buffer: {} bytes per pixel",
                    footprint_core::render::GBuffer::BYTES_PER_PIXEL
                ));
            }
        }
    }

    pub(super) fn overlay_controls(&self, ui: &mut egui::Ui, out: &mut Vec<Command>) {
        use footprint_core::metrics::Aov;
        let s = &self.viewer.settings;
        ui.heading("Heat map of A");
        let name = |o: Option<Aov>| match o {
            None => "off".to_owned(),
            Some(Aov::K) => "k".to_owned(),
            Some(Aov::Fragments) => "fragments".to_owned(),
            Some(Aov::Cells) => "cells read".to_owned(),
            Some(Aov::CellsOnLevel(l)) => format!("cells on level {l}"),
        };
        let mut chosen = s.overlay;
        egui::ComboBox::from_label("overlay")
            .selected_text(name(s.overlay))
            .show_ui(ui, |ui| {
                for o in [
                    None,
                    Some(Aov::K),
                    Some(Aov::Fragments),
                    Some(Aov::Cells),
                    Some(Aov::CellsOnLevel(7)),
                ] {
                    let label = match o {
                        Some(Aov::CellsOnLevel(_)) => "cells on level L".to_owned(),
                        _ => name(o),
                    };
                    let same = match (o, s.overlay) {
                        (Some(Aov::CellsOnLevel(_)), Some(Aov::CellsOnLevel(_))) => true,
                        (a, b) => a == b,
                    };
                    if ui.selectable_label(same, label).clicked() && !same {
                        chosen = o;
                    }
                }
            });
        if chosen != s.overlay {
            out.push(Command::SetOverlay(chosen));
        }
        if let Some(Aov::CellsOnLevel(l)) = s.overlay {
            let mut v = l as u32;
            if ui
                .add(
                    egui::Slider::new(&mut v, 0..=footprint_core::texture::pyramid::MAX_LEVEL)
                        .text("level L"),
                )
                .changed()
            {
                out.push(Command::SetOverlay(Some(Aov::CellsOnLevel(v as u8))));
            }
        }
        if s.overlay.is_some() {
            let mut a = s.overlay_opacity;
            if ui
                .add(egui::Slider::new(&mut a, 0.0..=1.0).text("opacity"))
                .changed()
            {
                out.push(Command::SetOverlayOpacity(a));
            }
        }
        let Some(h) = &self.viewer.heat else { return };
        // Legend: the ramp from the smallest to the largest value.
        let (rect, _) = ui.allocate_exact_size(
            Vec2::new(ui.available_width().min(220.0), 14.0),
            Sense::hover(),
        );
        let steps = 32;
        for i in 0..steps {
            let c = footprint_core::metrics::heat_ramp(i as f32 / (steps - 1) as f32);
            let x0 = rect.left() + rect.width() * i as f32 / steps as f32;
            let x1 = rect.left() + rect.width() * (i + 1) as f32 / steps as f32;
            ui.painter().rect_filled(
                Rect::from_min_max(Pos2::new(x0, rect.top()), Pos2::new(x1, rect.bottom())),
                0.0,
                Color32::from_rgb(c[0], c[1], c[2]),
            );
        }
        let log = matches!(h.aov, Aov::Cells | Aov::CellsOnLevel(_));
        ui.label(match h.range {
            Some((lo, hi)) => format!(
                "{lo:.2} … {hi:.2}{} (misses black)",
                if log { ", log scale" } else { "" }
            ),
            // A point filter or the reference as A: its pixels have no level, so no k.
            None => "no pixel of A has a value: all black (a filter that reads no pyramid \
                     level has no k)"
                .to_owned(),
        });
        let bars: Vec<egui_plot::Bar> = h
            .histogram
            .iter()
            .map(|&(x, n)| egui_plot::Bar::new(x, n as f64))
            .collect();
        let width = if h.histogram.len() > 1 {
            (h.histogram[1].0 - h.histogram[0].0).abs().max(1e-9)
        } else {
            1.0
        };
        egui_plot::Plot::new("heat-histogram")
            .height(90.0)
            .allow_zoom(false)
            .allow_drag(false)
            .allow_scroll(false)
            .show(ui, |p| {
                p.bar_chart(egui_plot::BarChart::new("pixels", bars).width(width * 0.9));
            });
    }
}

pub(super) fn difference_legend(ui: &mut egui::Ui, gain: f32) {
    let (rect, _) = ui.allocate_exact_size(
        Vec2::new(ui.available_width().min(220.0), 14.0),
        Sense::hover(),
    );
    let steps = 32;
    for i in 0..steps {
        let t = i as f32 / (steps - 1) as f32;
        let c = footprint_core::metrics::difference_ramp(t);
        let x0 = rect.left() + rect.width() * i as f32 / steps as f32;
        let x1 = rect.left() + rect.width() * (i + 1) as f32 / steps as f32;
        ui.painter().rect_filled(
            Rect::from_min_max(Pos2::new(x0, rect.top()), Pos2::new(x1, rect.bottom())),
            0.0,
            Color32::from_rgb(c[0], c[1], c[2]),
        );
    }
    ui.horizontal(|ui| {
        ui.label("0");
        ui.label(format!(
            "… {:.1} of 255 (8-bit sRGB, largest channel)",
            255.0 / gain
        ));
    });
}
