//! The pixel inspector's window: the hit, the texture and footprint, what-if k, the
//! colours, the texture view, and the tables of fragments, Gaussian squares, boundary cells
//! and levels.

use egui::{Color32, Key, Pos2, Sense, Vec2};
use footprint_core::filter::FilterKind;
use footprint_core::inspect::InspectorOverlay;

use crate::viewer::command::Command;

use super::app::ViewerApp;
use super::status_bar::level_text;
use super::texture_view::level_color;

impl ViewerApp {
    pub(super) fn inspector(&mut self, ctx: &egui::Context, out: &mut Vec<Command>) {
        let Some([x, y]) = self.viewer.inspected else {
            return;
        };
        // Arrow keys move the inspected pixel.
        if !ctx.egui_wants_keyboard_input() {
            ctx.input_mut(|i| {
                for (k, d) in [
                    (Key::ArrowLeft, [-1, 0]),
                    (Key::ArrowRight, [1, 0]),
                    (Key::ArrowUp, [0, -1]),
                    (Key::ArrowDown, [0, 1]),
                ] {
                    if i.consume_key(egui::Modifiers::NONE, k) {
                        out.push(Command::MoveInspected(d));
                    }
                }
            });
        }
        let mut open = true;
        egui::Window::new(format!("Pixel inspector ({x}, {y})"))
            .id(egui::Id::unique("inspector"))
            .open(&mut open)
            .default_size([470.0, (ctx.content_rect().height() - 80.0).max(300.0)])
            .default_pos(Pos2::new(ctx.content_rect().right() - 490.0, 40.0))
            .vscroll(true)
            .show(ctx, |ui| self.inspector_contents(ui, out));
        if !open {
            out.push(Command::CloseInspector);
        }
    }

    pub(super) fn inspector_contents(&mut self, ui: &mut egui::Ui, out: &mut Vec<Command>) {
        let Some(i) = self.viewer.inspection.clone() else {
            ui.label("outside the image");
            return;
        };
        let Some(hit) = &i.hit else {
            ui.label("The centre ray hit nothing (background).");
            return;
        };
        let textured = matches!(&i.texture, Some(Some(_)))
            && i.footprint.is_some()
            && i.k.is_some()
            && i.fragments.is_some()
            && i.rgba.is_some();
        if !textured {
            self.hit_grid(ui, hit);
            if !matches!(&i.texture, Some(Some(_))) {
                ui.label("untextured material");
            }
            return;
        }
        let Some(Some(tex)) = &i.texture else {
            return;
        };
        let (Some(fp), Some(k), Some(frags), Some(rgba)) =
            (&i.footprint, i.k, &i.fragments, &i.rgba)
        else {
            return;
        };
        // The texture view first, with what shapes it: the quad, its fragments and cells are
        // in sight when the window opens (in a 1600 × 900 window too), the data and the
        // tables below it.
        // What-if k for this pixel alone.
        ui.horizontal(|ui| {
            let mut what_if = self.viewer.inspect_k.is_some();
            if ui.checkbox(&mut what_if, "what-if k").changed() {
                out.push(Command::SetInspectK(what_if.then_some(k)));
            }
            if let Some(mut wk) = self.viewer.inspect_k
                && ui
                    .add(egui::Slider::new(&mut wk, 0..=tex.finest_level))
                    .changed()
            {
                out.push(Command::SetInspectK(Some(wk)));
            }
        });
        ui.horizontal(|ui| {
            let mut n = self.viewer.show_neighbours;
            if ui.checkbox(&mut n, "neighbours' footprints").changed() {
                out.push(Command::ToggleNeighbours);
            }
            if ui
                .button("Save view and data…")
                .on_hover_text(Command::SaveInspection.help())
                .clicked()
            {
                out.push(Command::SaveInspection);
            }
            let chosen = self.viewer.inspect_export_px_per_cell;
            let mut auto = chosen.is_none();
            if ui
                .checkbox(&mut auto, "auto scale")
                .on_hover_text(
                    "The saved view about 512 pixels on a side; off: a chosen number of pixels per cell",
                )
                .changed()
            {
                out.push(Command::SetInspectExportScale((!auto).then_some(8)));
            }
            if let Some(mut px) = chosen
                && ui
                    .add(
                        egui::DragValue::new(&mut px)
                            .range(1..=footprint_core::inspect::view::MAX_EXPORT_PX_PER_CELL)
                            .suffix(" px per cell"),
                    )
                    .changed()
            {
                out.push(Command::SetInspectExportScale(Some(px)));
            }
        });
        self.texture_view(ui, out, tex.finest_level, k);
        ui.separator();
        egui::CollapsingHeader::new("Hit, texture and footprint")
            .default_open(true)
            .show(ui, |ui| {
                self.hit_grid(ui, hit);
                egui::Grid::new("inspect-tex")
                    .num_columns(2)
                    .show(ui, |ui| {
                        ui.label("texture");
                        ui.label(format!(
                            "{} ({}), {} × {}, N = {}, wrap {} / {}",
                            tex.name,
                            tex.index,
                            tex.width_px,
                            tex.height_px,
                            tex.finest_level,
                            tex.wrap_u,
                            tex.wrap_v
                        ));
                        ui.end_row();
                        if let Some(uv) = hit.uv {
                            ui.label("texel");
                            ui.monospace(format!(
                                "{:.2}, {:.2}",
                                uv[0] * tex.width_px as f64,
                                uv[1] * tex.height_px as f64
                            ));
                            ui.end_row();
                        }
                        ui.label("footprint");
                        ui.label(format!(
                            "{:?}, {:.3} texels² ({:.3e} uv²)",
                            fp.kind, fp.area_texels, fp.area_uv
                        ));
                        ui.end_row();
                        for (name, c) in ["top-left", "top-right", "bottom-right", "bottom-left"]
                            .iter()
                            .zip(fp.uv.iter().zip(&fp.texels))
                        {
                            ui.label(*name);
                            ui.monospace(format!(
                                "uv {:.5}, {:.5}   texels {:.2}, {:.2}",
                                c.0[0], c.0[1], c.1[0], c.1[1]
                            ));
                            ui.end_row();
                        }
                        ui.label("k");
                        ui.label(format!(
                            "{k}{}",
                            if self.viewer.inspect_k.is_some() {
                                " (what-if)"
                            } else {
                                ""
                            }
                        ));
                        ui.end_row();
                    });
            });
        egui::CollapsingHeader::new("Colours")
            .default_open(true)
            .show(ui, |ui| {
                // Colours side by side.
                let reference = rgba.get("reference").copied().unwrap_or([0.0; 4]);
                egui::Grid::new("inspect-rgba")
                    .striped(true)
                    .show(ui, |ui| {
                        ui.label("");
                        ui.label("linear RGBA (premultiplied)");
                        ui.label("− reference");
                        ui.end_row();
                        let mut names: Vec<&String> = rgba.keys().collect();
                        names.sort_by_key(|n| {
                            (
                                n.as_str() != i.filter.as_str(),
                                FilterKind::from_name(n) == Some(FilterKind::Reference),
                            )
                        });
                        for name in names {
                            let c = rgba[name];
                            ui.horizontal(|ui| {
                                let srgb = footprint_core::texture::encode_srgb8(
                                    footprint_core::glam::Vec4::from_array(c),
                                );
                                let (r, _) =
                                    ui.allocate_exact_size(Vec2::splat(12.0), Sense::hover());
                                ui.painter().rect_filled(
                                    r,
                                    2.0,
                                    Color32::from_rgb(srgb[0], srgb[1], srgb[2]),
                                );
                                ui.label(name.as_str());
                            });
                            ui.monospace(format!(
                                "{:.4} {:.4} {:.4} {:.3}",
                                c[0], c[1], c[2], c[3]
                            ));
                            ui.monospace(format!(
                                "{:+.4} {:+.4} {:+.4}",
                                c[0] - reference[0],
                                c[1] - reference[1],
                                c[2] - reference[2]
                            ));
                            ui.end_row();
                        }
                    });
                ui.label(format!("inspected in {:.1} ms", self.viewer.inspection_ms));
            });
        ui.separator();
        // Tables.
        let quad_area = i.quad_area.unwrap_or(0.0);
        let frag_area = i.fragments_area.unwrap_or(0.0);
        ui.label(format!(
            "Σ fragment area {frag_area:.4e} against the quad's {quad_area:.4e}: the cut {} {:.2} %",
            if frag_area >= quad_area { "added" } else { "lost" },
            if quad_area > 0.0 { (frag_area - quad_area).abs() / quad_area * 100.0 } else { 0.0 }
        ));
        let size = [tex.width_px as f64, tex.height_px as f64];
        egui::CollapsingHeader::new(format!("Fragments ({})", frags.len()))
            .default_open(true)
            .show(ui, |ui| {
                egui::Grid::new("inspect-frags")
                    .striped(true)
                    .show(ui, |ui| {
                        for h in ["#", "rect (texels)", "area", "cells", "case"] {
                            ui.strong(h);
                        }
                        ui.end_row();
                        for (n, f) in frags.iter().enumerate() {
                            let hl = self.hovered_fragment == Some(n);
                            let text = |t: String| {
                                let rt = egui::RichText::new(t).monospace();
                                if hl { rt.color(Color32::YELLOW) } else { rt }
                            };
                            let r = ui.label(text(n.to_string()));
                            let r2 = ui.label(text(format!(
                                "[{:.1}, {:.1}] – [{:.1}, {:.1}]",
                                f.rect[0] * size[0],
                                f.rect[1] * size[1],
                                f.rect[2] * size[0],
                                f.rect[3] * size[1]
                            )));
                            ui.label(text(format!("{:.3e}", f.area)));
                            ui.label(text(f.cells_read.to_string()));
                            ui.label(text(f.case.to_owned()));
                            if r.hovered() || r2.hovered() {
                                self.hovered_fragment = Some(n);
                            }
                            ui.end_row();
                        }
                    });
            });
        if let Some(parts) = &i.gauss_parts {
            self.gauss_table(ui, parts, size);
        }
        if let Some(o) = self.viewer.overlay.clone() {
            self.boundary_table(ui, &o, size);
        }
        self.hovered_cell = self.hovered_cell_now.take();
        if let Some(o) = &self.viewer.overlay {
            egui::CollapsingHeader::new("Levels")
                .default_open(true)
                .show(ui, |ui| {
                    egui::Grid::new("inspect-levels")
                        .striped(true)
                        .show(ui, |ui| {
                            for h in ["level", "whole", "partial", "share of colour"] {
                                ui.strong(h);
                            }
                            ui.end_row();
                            let shares = i.alpha_share_by_level();
                            for level in 0..o.whole_by_level.len() {
                                let (w, p) = (o.whole_by_level[level], o.partial_by_level[level]);
                                if w + p == 0 {
                                    continue;
                                }
                                let (rect, _) =
                                    ui.allocate_exact_size(Vec2::splat(10.0), Sense::hover());
                                ui.painter()
                                    .rect_filled(rect, 1.0, level_color(level as u32));
                                ui.label(format!("{level}"));
                                ui.label(w.to_string());
                                ui.label(p.to_string());
                                ui.label(match &shares {
                                    Some(s) => format!("{:.1} % (of alpha)", s[level] * 100.0),
                                    None => "–".into(),
                                });
                                ui.end_row();
                            }
                        });
                });
        }
        if let Some(st) = &i.stats {
            ui.label(format!(
                "filter {}: k {}, {} fragments, {} cells read",
                i.filter,
                level_text(st),
                st.fragments,
                st.cells_read
            ));
        }
    }

    /// The hit: mesh, triangle, material and uv.
    fn hit_grid(&self, ui: &mut egui::Ui, hit: &footprint_core::inspect::InspectedHit) {
        egui::Grid::new("inspect-hit")
            .num_columns(2)
            .show(ui, |ui| {
                ui.label("mesh");
                ui.label(format!("{} ({})", hit.mesh_name, hit.mesh));
                ui.end_row();
                ui.label("triangle");
                ui.label(hit.triangle.to_string());
                ui.end_row();
                if let Some(scene) = &self.viewer.scene {
                    let m = scene.scene.material_of(hit.mesh);
                    ui.label("material");
                    ui.label(m.name.clone());
                    ui.end_row();
                }
                if let Some(uv) = hit.uv {
                    ui.label("uv");
                    ui.monospace(format!("{:.6}, {:.6}", uv[0], uv[1]));
                    ui.end_row();
                }
            });
    }

    /// The drawn cell (index into the overlay's cells) the pointer was over last frame, in
    /// the texture view or the boundary-cell table.
    pub fn hovered_cell(&self) -> Option<usize> {
        self.hovered_cell
    }

    /// The Gaussian kernel's squares: size, weight, level, area and colour, each a part of
    /// the pixel's colour.
    pub(super) fn gauss_table(
        &self,
        ui: &mut egui::Ui,
        parts: &[footprint_core::inspect::InspectedGaussPart],
        size: [f64; 2],
    ) {
        egui::CollapsingHeader::new(format!("Gaussian kernel: {} squares", parts.len()))
            .default_open(true)
            .show(ui, |ui| {
                egui::Grid::new("inspect-gauss")
                    .striped(true)
                    .show(ui, |ui| {
                        for h in [
                            "half-width",
                            "weight",
                            "k",
                            "area (texels²)",
                            "linear RGB",
                            "weighted",
                        ] {
                            ui.strong(h);
                        }
                        ui.end_row();
                        for g in parts {
                            ui.monospace(format!("{:.3} px", g.half_width_px));
                            ui.monospace(format!("{:.3}", g.weight));
                            ui.monospace(g.k.to_string());
                            ui.monospace(format!("{:.2}", g.area_uv * size[0] * size[1]));
                            ui.monospace(format!(
                                "{:.4} {:.4} {:.4}",
                                g.rgba[0], g.rgba[1], g.rgba[2]
                            ));
                            ui.monospace(format!(
                                "{:.4} {:.4} {:.4}",
                                g.rgba[0] as f64 * g.weight,
                                g.rgba[1] as f64 * g.weight,
                                g.rgba[2] as f64 * g.weight
                            ));
                            ui.end_row();
                        }
                    });
                ui.label("The pixel's colour is the sum of the weighted column.");
            });
    }

    /// The partial cells with their exact weights (the exact mode's boundary cells, a
    /// cover's partial level-k cells); hovering a row marks its cell in the texture view.
    pub(super) fn boundary_table(
        &mut self,
        ui: &mut egui::Ui,
        o: &InspectorOverlay,
        size: [f64; 2],
    ) {
        let partial: Vec<(usize, &(usize, footprint_core::inspect::OverlayCell))> = o
            .cells
            .iter()
            .enumerate()
            .filter(|(_, (_, c))| !c.whole)
            .collect();
        egui::CollapsingHeader::new(format!("Boundary cells ({})", partial.len()))
            .id_salt("inspect-boundary")
            .default_open(partial.len() <= 16)
            .show(ui, |ui| {
                ui.label("Level-k cells read with a partial weight: the share of the cell inside the quad (or fragment); for the exact bilinear integral on the texels (k = N), the texel's share of the bilinear tent over the quad.");
                egui::Grid::new("inspect-boundary-grid")
                    .striped(true)
                    .show(ui, |ui| {
                        for h in ["#", "fragment", "level", "row", "col", "weight", "area (texels²)", "linear RGB"] {
                            ui.strong(h);
                        }
                        ui.end_row();
                        for (n, (index, (fragment, c))) in partial.iter().enumerate() {
                            let hl = self.hovered_cell == Some(*index);
                            let text = |t: String| {
                                let rt = egui::RichText::new(t).monospace();
                                if hl { rt.color(Color32::YELLOW) } else { rt }
                            };
                            let mut hovered = ui.label(text(n.to_string())).hovered();
                            ui.label(text(fragment.to_string()));
                            ui.label(text(c.level.to_string()));
                            ui.label(text(c.row.to_string()));
                            ui.label(text(c.col.to_string()));
                            hovered |= ui.label(text(format!("{:.4}", c.weight))).hovered();
                            ui.label(text(format!("{:.4}", c.overlap_area * size[0] * size[1])));
                            let rgba = c.rgba.unwrap_or([0.0; 4]);
                            ui.label(text(format!("{:.3} {:.3} {:.3}", rgba[0], rgba[1], rgba[2])));
                            if hovered {
                                self.hovered_cell_now = Some(*index);
                            }
                            ui.end_row();
                        }
                    });
            });
    }
}
