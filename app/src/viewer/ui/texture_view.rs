//! The inspector's texture view: one pyramid level around the footprint in an
//! `egui::Scene`, with the quad, the fragments, the cells read (weights written in them when
//! zoomed in), the neighbours' footprints and the Gaussian squares; the walk replay.

use std::time::{Duration, Instant};

use egui::{Align2, Color32, ColorImage, Pos2, Rect, Sense, Stroke, TextureOptions, Vec2};

use crate::viewer::command::Command;

use super::app::ViewerApp;

/// The texture view's side, in points (and the side of its scene's content).
pub(super) const TEXTURE_VIEW_SIDE: f32 = 360.0;

impl ViewerApp {
    pub(super) fn texture_view(
        &mut self,
        ui: &mut egui::Ui,
        out: &mut Vec<Command>,
        finest: u32,
        k: u32,
    ) {
        let Some((img, uv_rect, level, counter)) = &self.viewer.level_view else {
            return;
        };
        let (level, counter, uv_rect) = (*level, *counter, *uv_rect);
        if self.tex_level.as_ref().is_none_or(|(_, c)| *c != counter) {
            // A new pixel or level: frame the footprint (with room for its neighbourhood)
            // rather than the whole window of cells.
            if let Some(o) = &self.viewer.overlay {
                let side = TEXTURE_VIEW_SIDE;
                let w = (uv_rect[2] - uv_rect[0]).max(1e-12);
                let h = (uv_rect[3] - uv_rect[1]).max(1e-12);
                let to = |u: f64, v: f64| {
                    Pos2::new(
                        ((u - uv_rect[0]) / w) as f32 * side,
                        ((v - uv_rect[1]) / h) as f32 * side,
                    )
                };
                let pts: Vec<Pos2> = o.quad.iter().map(|q| to(q[0], q[1])).collect();
                let r = Rect::from_points(&pts);
                let cell = side / img.width().max(1) as f32;
                let extent = (r.width().max(r.height()) * 1.4).max(cell * 6.0).min(side);
                self.level_scene_rect = Rect::from_center_size(r.center(), Vec2::splat(extent));
            }
            let ci = ColorImage::from_rgba_unmultiplied(
                [img.width() as usize, img.height() as usize],
                img.as_raw(),
            );
            match &mut self.tex_level {
                Some((t, c)) => {
                    t.set(ci, TextureOptions::NEAREST);
                    *c = counter;
                }
                None => {
                    self.tex_level = Some((
                        ui.ctx()
                            .load_texture("footprint-level", ci, TextureOptions::NEAREST),
                        counter,
                    ))
                }
            }
        }
        ui.horizontal(|ui| {
            let mut l = level;
            if ui
                .add(egui::Slider::new(&mut l, 0..=finest).text("texture level"))
                .changed()
            {
                out.push(Command::SetInspectLevel(Some(l)));
            }
            if ui.button("k").on_hover_text("show level k").clicked() {
                out.push(Command::SetInspectLevel(None));
            }
        });
        let Some(o) = self.viewer.overlay.clone() else {
            return;
        };
        ui.horizontal(|ui| {
            let mut upto = self.replay_level.unwrap_or(k);
            let r = ui.add(egui::Slider::new(&mut upto, 0..=k).text("walk up to level"));
            if r.changed() {
                self.replay_level = Some(upto);
                self.replay_playing = None;
            }
            if ui
                .button(if self.replay_playing.is_some() {
                    "Stop"
                } else {
                    "Replay"
                })
                .on_hover_text("Replay the walk coarse to fine, half a second per level")
                .clicked()
            {
                self.replay_playing = if self.replay_playing.is_some() {
                    None
                } else {
                    Some(Instant::now())
                };
            }
        });
        if let Some(t0) = self.replay_playing {
            // Coarse to fine, half a second per level.
            let l = (t0.elapsed().as_secs_f32() / 0.5) as u32;
            if l > k {
                self.replay_playing = None;
                self.replay_level = None;
            } else {
                self.replay_level = Some(l);
                ui.ctx().request_repaint_after(Duration::from_millis(30));
            }
        }
        let upto = self.replay_level.unwrap_or(k);
        let counts: Vec<String> = (0..=upto as usize)
            .filter(|&l| o.whole_by_level[l] + o.partial_by_level[l] > 0)
            .map(|l| format!("L{l}: {}", o.whole_by_level[l] + o.partial_by_level[l]))
            .collect();
        ui.label(format!(
            "cells read up to level {upto}: {}",
            counts.join(", ")
        ));
        let Some((tex, _)) = &self.tex_level else {
            return;
        };
        let tex_id = tex.id();
        let neighbours = self.viewer.neighbour_quads.clone();
        let side = TEXTURE_VIEW_SIDE;
        let (frame_rect, _) = ui.allocate_exact_size(Vec2::splat(side), Sense::hover());
        self.texture_view_rect = Some(frame_rect);
        let mut child = ui.new_child(egui::UiBuilder::new().max_rect(frame_rect));
        let mut scene_rect = self.level_scene_rect;
        let mut hovered = None;
        let mut hovered_cell = None;
        let mut scene_layer = None;
        // Screen points per scene unit (the scene is square and fitted to the frame): dashes
        // and label sizes are chosen on screen, not in the zoomed scene.
        let zoom = frame_rect.width() / scene_rect.width().max(1e-6);
        let previous_cell = self.hovered_cell;
        // Labels drawn after the scene on the frame's own painter, crisp at any zoom:
        // (scene position, screen offset, text, colour, anchor).
        let mut labels: Vec<(Pos2, Vec2, String, Color32, Align2)> = Vec::new();
        // How many weights are already written in a cell: the exact bilinear integral reads
        // a texel once for each square between texel centres it touches, and each read's
        // weight is listed under the previous one.
        let mut written: std::collections::HashMap<(u32, u32, u32), f32> = Default::default();
        egui::Scene::new()
            .zoom_range(0.05..=256.0)
            .show(&mut child, &mut scene_rect, |ui| {
                scene_layer = Some(ui.layer_id());
                let content = Rect::from_min_size(Pos2::ZERO, Vec2::splat(side));
                // The response's hover position is in the scene's coordinates (the raw
                // pointer is on the screen): shapes are hit-tested with it.
                let scene_pointer = ui.allocate_rect(content, Sense::hover()).hover_pos();
                let p = ui.painter();
                // A window that holds the whole level is drawn 3 × 3 times: the quad may
                // cross a wrap boundary, and its cells are drawn next to it.
                // (The window lies in the footprint's own period, so "whole" is its size.)
                let whole = uv_rect[2] - uv_rect[0] >= 1.0 && uv_rect[3] - uv_rect[1] >= 1.0;
                let tiles: &[(f32, f32)] = if whole {
                    &[
                        (-1.0, -1.0),
                        (0.0, -1.0),
                        (1.0, -1.0),
                        (-1.0, 0.0),
                        (0.0, 0.0),
                        (1.0, 0.0),
                        (-1.0, 1.0),
                        (0.0, 1.0),
                        (1.0, 1.0),
                    ]
                } else {
                    &[(0.0, 0.0)]
                };
                for &(dx, dy) in tiles {
                    p.image(
                        tex_id,
                        content.translate(Vec2::new(dx, dy) * side),
                        Rect::from_min_max(Pos2::ZERO, Pos2::new(1.0, 1.0)),
                        if (dx, dy) == (0.0, 0.0) {
                            Color32::WHITE
                        } else {
                            Color32::from_gray(170)
                        },
                    );
                }
                // uv → scene points.
                let w = (uv_rect[2] - uv_rect[0]).max(1e-12);
                let h = (uv_rect[3] - uv_rect[1]).max(1e-12);
                let to = |u: f64, v: f64| {
                    Pos2::new(
                        ((u - uv_rect[0]) / w) as f32 * side,
                        ((v - uv_rect[1]) / h) as f32 * side,
                    )
                };
                // Boundary cells get their exact weight written in them once a cell is
                // large enough on screen to hold the number.
                let cell_points = (side / img.width().max(1) as f32) * zoom;
                for (index, (_, c)) in o
                    .cells
                    .iter()
                    .enumerate()
                    .filter(|(_, (_, c))| c.level <= upto)
                {
                    let r = Rect::from_min_max(to(c.rect[0], c.rect[1]), to(c.rect[2], c.rect[3]));
                    let col = level_color(c.level);
                    if c.whole {
                        p.rect_filled(r, 0.0, col.gamma_multiply(0.35));
                        p.rect_stroke(
                            r,
                            0.0,
                            Stroke::new(0.5 / zoom, col),
                            egui::StrokeKind::Inside,
                        );
                    } else {
                        let hl = previous_cell == Some(index);
                        let stroke = if hl {
                            Stroke::new(3.0 / zoom, Color32::YELLOW)
                        } else {
                            Stroke::new(1.0 / zoom, col)
                        };
                        p.rect_stroke(r, 0.0, stroke, egui::StrokeKind::Inside);
                        if scene_pointer.is_some_and(|q| r.contains(q)) {
                            hovered_cell = Some(index);
                        }
                        let on_screen = r.width() * zoom;
                        if on_screen >= 36.0 && cell_points >= 36.0 {
                            let below = written.entry((c.level, c.row, c.col)).or_default();
                            let offset = Vec2::new(0.0, *below);
                            *below += 11.0;
                            labels.push((
                                r.center(),
                                offset,
                                format!("{:.3}", c.weight),
                                if hl { Color32::YELLOW } else { Color32::WHITE },
                                Align2::CENTER_CENTER,
                            ));
                        }
                    }
                }
                let dashed = |p: &egui::Painter, pts: &[Pos2], color: Color32| {
                    let mut closed = pts.to_vec();
                    closed.push(pts[0]);
                    p.extend(egui::Shape::dashed_line(
                        &closed,
                        Stroke::new(1.2 / zoom, color),
                        5.0 / zoom,
                        3.0 / zoom,
                    ));
                };
                let rgb = |c: [u8; 3]| Color32::from_rgb(c[0], c[1], c[2]);
                // Under the bilinear reconstruction: each fragment as the cut made it
                // (dashed), inside the widened rectangle that was integrated.
                if o.widened {
                    for c in &o.cut_fragments {
                        let r = Rect::from_min_max(to(c[0], c[1]), to(c[2], c[3]));
                        dashed(
                            p,
                            &[
                                r.left_top(),
                                r.right_top(),
                                r.right_bottom(),
                                r.left_bottom(),
                            ],
                            rgb(footprint_core::inspect::CUT_FRAGMENT_COLOR),
                        );
                    }
                }
                for (n, f) in o.fragments.iter().enumerate() {
                    let r = Rect::from_min_max(to(f[0], f[1]), to(f[2], f[3]));
                    let hl = self.hovered_fragment == Some(n);
                    p.rect_stroke(
                        r,
                        0.0,
                        Stroke::new(
                            if hl { 2.5 } else { 1.0 } / zoom,
                            if hl { Color32::YELLOW } else { Color32::WHITE },
                        ),
                        egui::StrokeKind::Middle,
                    );
                    labels.push((
                        r.center(),
                        Vec2::ZERO,
                        n.to_string(),
                        Color32::WHITE,
                        Align2::CENTER_CENTER,
                    ));
                    if scene_pointer.is_some_and(|q| r.contains(q)) {
                        hovered = Some(n);
                    }
                }
                for n in &neighbours {
                    let pts: Vec<Pos2> = n.iter().map(|q| to(q[0], q[1])).collect();
                    p.add(egui::Shape::closed_line(
                        pts,
                        Stroke::new(1.0 / zoom, Color32::from_rgb(0, 220, 255)),
                    ));
                }
                // The Gaussian kernel's squares, each labelled with its weight at its
                // top-left corner.
                for g in &o.gauss_parts {
                    let pts: Vec<Pos2> = g.quad.iter().map(|q| to(q[0], q[1])).collect();
                    labels.push((
                        pts[0],
                        Vec2::ZERO,
                        format!("w {:.3}", g.weight),
                        rgb(footprint_core::inspect::GAUSS_PART_COLOR),
                        Align2::LEFT_BOTTOM,
                    ));
                    p.add(egui::Shape::closed_line(
                        pts,
                        Stroke::new(1.5 / zoom, rgb(footprint_core::inspect::GAUSS_PART_COLOR)),
                    ));
                }
                if let Some(q) = &o.integrated_quad {
                    let pts: Vec<Pos2> = q.iter().map(|q| to(q[0], q[1])).collect();
                    dashed(p, &pts, rgb(footprint_core::inspect::INTEGRATED_QUAD_COLOR));
                }
                let quad: Vec<Pos2> = o.quad.iter().map(|q| to(q[0], q[1])).collect();
                p.add(egui::Shape::closed_line(
                    quad,
                    Stroke::new(2.0 / zoom, Color32::from_rgb(255, 200, 0)),
                ));
                // aniso's probes on the major axis, numbered along it; stf's sample: the
                // cell it read and the point drawn from the kernel (core's shapes).
                if let Some(probes) = &o.probes {
                    let colour = rgb(footprint_core::inspect::PROBE_COLOR);
                    let [a, b] = probes.axis;
                    p.line_segment(
                        [to(a[0], a[1]), to(b[0], b[1])],
                        Stroke::new(1.0 / zoom, colour),
                    );
                    for (n, c) in probes.centres.iter().enumerate() {
                        let at = to(c[0], c[1]);
                        p.circle_filled(at, 3.0 / zoom, colour);
                        labels.push((
                            at,
                            Vec2::new(0.0, -8.0),
                            (n + 1).to_string(),
                            colour,
                            Align2::CENTER_BOTTOM,
                        ));
                    }
                }
                if let Some(sample) = &o.stf_sample {
                    let colour = rgb(footprint_core::inspect::STF_SAMPLE_COLOR);
                    let c = sample.cell;
                    p.rect_stroke(
                        Rect::from_min_max(to(c[0], c[1]), to(c[2], c[3])),
                        0.0,
                        Stroke::new(2.0 / zoom, colour),
                        egui::StrokeKind::Inside,
                    );
                    let at = to(sample.point[0], sample.point[1]);
                    let r = 5.0 / zoom;
                    let stroke = Stroke::new(1.5 / zoom, colour);
                    p.line_segment([at - Vec2::new(r, 0.0), at + Vec2::new(r, 0.0)], stroke);
                    p.line_segment([at - Vec2::new(0.0, r), at + Vec2::new(0.0, r)], stroke);
                    let j = sample.jittered;
                    p.circle_stroke(to(j[0], j[1]), 2.0 / zoom, stroke);
                }
            });
        self.level_scene_rect = scene_rect;
        if hovered.is_some() {
            self.hovered_fragment = hovered;
        }
        if hovered_cell.is_some() {
            self.hovered_cell_now = hovered_cell;
        }
        // The labels, mapped from the scene (fitted to the frame, centre on centre) to the
        // screen, on a layer of their own above the scene's (both sublayers of the window's,
        // egui nests one level), so that they keep their size at any zoom.
        let scale = frame_rect.width() / scene_rect.width().max(1e-6);
        let labels_layer = egui::LayerId::new(
            ui.layer_id().order,
            ui.scope_id().with("texture-view-labels"),
        );
        if let Some(scene) = scene_layer {
            ui.ctx().set_sublayer(ui.layer_id(), scene);
        }
        ui.ctx().set_sublayer(ui.layer_id(), labels_layer);
        let painter = ui
            .ctx()
            .layer_painter(labels_layer)
            .with_clip_rect(frame_rect.intersect(ui.clip_rect()));
        for (at, offset, text, color, anchor) in labels {
            let screen = frame_rect.center() + (at - scene_rect.center()) * scale + offset;
            painter.text(screen, anchor, text, egui::FontId::monospace(10.0), color);
        }
        ui.horizontal_wrapped(|ui| {
            ui.label("levels:");
            for l in 0..=k {
                let (r, _) = ui.allocate_exact_size(Vec2::splat(10.0), Sense::hover());
                ui.painter().rect_filled(r, 1.0, level_color(l));
                ui.label(l.to_string());
            }
            ui.label("filled: whole cells, outlined: partial level-k cells (their weight written in them when zoomed in); yellow: the quad; white: fragments as integrated");
            if o.widened {
                ui.colored_label(
                    Color32::from_gray(150),
                    "grey dashed: fragments as cut, before the bilinear widening",
                );
            }
            if o.integrated_quad.is_some() {
                let c = footprint_core::inspect::INTEGRATED_QUAD_COLOR;
                ui.colored_label(
                    Color32::from_rgb(c[0], c[1], c[2]),
                    "orange dashed: the quad widened for the bilinear reconstruction, as integrated",
                );
            }
            if let Some(probes) = &o.probes {
                let c = footprint_core::inspect::PROBE_COLOR;
                let level = probes
                    .level
                    .map_or_else(|| "–".to_owned(), |k| format!("{k:.2}"));
                ui.colored_label(
                    Color32::from_rgb(c[0], c[1], c[2]),
                    format!(
                        "green dots: aniso's {} trilinear probes along the major axis, on level {level}",
                        probes.centres.len()
                    ),
                );
            }
            if let Some(sample) = &o.stf_sample {
                let c = footprint_core::inspect::STF_SAMPLE_COLOR;
                ui.colored_label(
                    Color32::from_rgb(c[0], c[1], c[2]),
                    format!(
                        "red: stf's sample, the point drawn from the kernel (cross), after the bilinear jitter (ring), and the level-{} cell it read",
                        sample.level
                    ),
                );
            }
            if !o.gauss_parts.is_empty() {
                let c = footprint_core::inspect::GAUSS_PART_COLOR;
                ui.colored_label(
                    Color32::from_rgb(c[0], c[1], c[2]),
                    "magenta: the Gaussian kernel's squares, with their weights",
                );
            }
        });
    }

    /// Where `uv` (in the overlay's period, as its shapes are given) was drawn on screen in
    /// the texture view last frame.
    pub fn texture_view_pos(&self, uv: [f64; 2]) -> Option<Pos2> {
        let frame = self.texture_view_rect?;
        let (_, uv_rect, _, _) = self.viewer.level_view.as_ref()?;
        let scene = self.level_scene_rect;
        let w = (uv_rect[2] - uv_rect[0]).max(1e-12);
        let h = (uv_rect[3] - uv_rect[1]).max(1e-12);
        let side = TEXTURE_VIEW_SIDE;
        let p = Pos2::new(
            ((uv[0] - uv_rect[0]) / w) as f32 * side,
            ((uv[1] - uv_rect[1]) / h) as f32 * side,
        );
        Some(frame.center() + (p - scene.center()) * (frame.width() / scene.width().max(1e-6)))
    }
}

/// The level's colour, as core's overlay drawing has it.
pub(super) fn level_color(level: u32) -> Color32 {
    let c = footprint_core::inspect::level_color(level);
    Color32::from_rgb(c[0], c[1], c[2])
}
