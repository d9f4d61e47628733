//! The menu bar, generated from the [`Command`] table.

use crate::viewer::command::Command;
use crate::viewer::settings::CompareMode;

use super::app::ViewerApp;
use super::shortcuts::{self};

/// The built-in scenes offered in the Scene menu (core's list, with the prefix).
pub(super) fn builtin_scenes() -> Vec<String> {
    footprint_core::scene::BUILTIN_NAMES
        .iter()
        .map(|n| format!("{}{n}", footprint_core::scene::BUILTIN_PREFIX))
        .collect()
}

impl ViewerApp {
    pub(super) fn menu_bar(&self, ui: &mut egui::Ui, out: &mut Vec<Command>) {
        let item = |ui: &mut egui::Ui, out: &mut Vec<Command>, c: Command| {
            let mut b = egui::Button::new(c.name());
            if let Some(s) = shortcuts::shortcut(&c) {
                b = b.shortcut_text(ui.ctx().format_shortcut(&s));
            }
            if ui.add(b).on_hover_text(c.help()).clicked() {
                out.push(c);
            }
        };
        egui::MenuBar::new().ui(ui, |ui| {
            ui.menu_button("File", |ui| {
                item(ui, out, Command::OpenFile);
                ui.menu_button("Recent files", |ui| {
                    if self.viewer.settings.recent_files.is_empty() {
                        ui.label("none yet");
                    }
                    for f in &self.viewer.settings.recent_files {
                        if ui.button(f).clicked() {
                            out.push(Command::OpenScene(f.clone()));
                        }
                    }
                });
                item(ui, out, Command::ReloadScene);
                ui.separator();
                item(ui, out, Command::SaveImage);
                item(ui, out, Command::SaveView);
                item(ui, out, Command::SaveHeatMap);
                item(ui, out, Command::ExportValues);
                ui.separator();
                item(ui, out, Command::Quit);
            });
            ui.menu_button("Scene", |ui| {
                for s in builtin_scenes() {
                    if ui.button(&s).clicked() {
                        out.push(Command::OpenScene(s));
                    }
                }
                ui.separator();
                item(ui, out, Command::FrameScene);
                if let Some(scene) = &self.viewer.scene {
                    for (i, c) in scene.scene.cameras.iter().enumerate() {
                        if ui.button(format!("Camera {i}: {}", c.name)).clicked() {
                            out.push(Command::SceneCamera(i));
                        }
                    }
                }
            });
            ui.menu_button("View", |ui| {
                for m in CompareMode::ALL {
                    if ui
                        .radio(self.viewer.settings.compare == m, m.label())
                        .clicked()
                    {
                        out.push(Command::SetCompare(m));
                    }
                }
                ui.separator();
                item(ui, out, Command::SwapFilters);
                item(ui, out, Command::FlipAB);
                item(ui, out, Command::RenderReference);
                if ui
                    .button("Shimmer mode…")
                    .on_hover_text("Record a slow dolly with A and B and show what flickers")
                    .clicked()
                {
                    out.push(Command::RecordShimmer(self.viewer.shimmer_frames));
                }
                ui.separator();
                item(ui, out, Command::ZoomFit);
                item(ui, out, Command::ZoomOneToOne);
                item(ui, out, Command::ZoomIn);
                item(ui, out, Command::ZoomOut);
                ui.separator();
                item(ui, out, Command::ToggleControls);
                item(ui, out, Command::Rerender);
            });
            ui.menu_button("Help", |ui| item(ui, out, Command::ToggleHelp));
        });
    }
}
