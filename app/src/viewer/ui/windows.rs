//! The small windows: help (from the [`Command`] table), the error, the "overwrite?"
//! question and the in-window file dialog.

use crate::viewer::command::Command;

use super::app::ViewerApp;
use super::shortcuts::{self, GESTURES};

impl ViewerApp {
    pub(super) fn windows(&self, ctx: &egui::Context, out: &mut Vec<Command>) {
        if self.viewer.settings.panels.help {
            let mut open = true;
            egui::Window::new("Help: shortcuts")
                .open(&mut open)
                .resizable(false)
                .show(ctx, |ui| {
                    egui::Grid::new("help").striped(true).show(ui, |ui| {
                        for c in Command::listed() {
                            ui.monospace(
                                shortcuts::shortcut(&c)
                                    .map_or_else(String::new, |s| ctx.format_shortcut(&s)),
                            );
                            ui.label(c.name());
                            ui.label(c.help());
                            ui.end_row();
                        }
                        ui.monospace("?");
                        ui.label("Help");
                        ui.label("This window");
                        ui.end_row();
                        for (g, what) in GESTURES {
                            ui.monospace(*g);
                            ui.label("");
                            ui.label(*what);
                            ui.end_row();
                        }
                    });
                });
            if !open {
                out.push(Command::ToggleHelp);
            }
        }
        if let Some(e) = &self.viewer.error {
            egui::Modal::new(egui::Id::unique("error")).show(ctx, |ui| {
                ui.heading("Error");
                ui.label(e);
                if ui.button("OK").clicked() {
                    out.push(Command::DismissError);
                }
            });
        }
        if let Some(b) = &self.viewer.file_browser {
            file_browser(ctx, b, out);
        }
        if let Some(p) = &self.viewer.pending_overwrite {
            egui::Modal::new(egui::Id::unique("overwrite")).show(ctx, |ui| {
                ui.label(format!("{} exists. Overwrite it?", p.path.display()));
                ui.horizontal(|ui| {
                    if ui.button("Overwrite").clicked() {
                        out.push(Command::ConfirmOverwrite(true));
                    }
                    if ui.button("Cancel").clicked() {
                        out.push(Command::ConfirmOverwrite(false));
                    }
                });
            });
        }
    }
}

/// The in-window file dialog (`viewer::file_browser`): the folder, Up, its folders and
/// files, the name field and the answer buttons, every change sent as a command.
fn file_browser(
    ctx: &egui::Context,
    b: &crate::viewer::file_browser::FileBrowser,
    out: &mut Vec<Command>,
) {
    egui::Modal::new(egui::Id::unique("file-browser")).show(ctx, |ui| {
        ui.set_width(520.0);
        ui.heading(b.request.title());
        ui.label("No file dialog of the desktop opened (no xdg-desktop-portal), so this one lists the folder itself.");
        ui.horizontal(|ui| {
            if ui.button("Up").clicked() {
                out.push(Command::BrowserUp);
            }
            ui.monospace(b.folder.display().to_string());
        });
        if let Some(e) = &b.error {
            ui.colored_label(egui::Color32::from_rgb(255, 120, 120), e);
        }
        egui::ScrollArea::vertical()
            .max_height(320.0)
            .auto_shrink([false, false])
            .show(ui, |ui| {
                for e in &b.entries {
                    let label = if e.is_dir {
                        format!("{}/", e.name)
                    } else {
                        e.name.clone()
                    };
                    let r = ui.selectable_label(!e.is_dir && e.name == b.name, label);
                    if e.is_dir {
                        if r.clicked() {
                            out.push(Command::BrowserOpenFolder(e.name.clone().into()));
                        }
                    } else if r.double_clicked() {
                        out.push(Command::BrowserSetName(e.name.clone()));
                        out.push(Command::BrowserChoose);
                    } else if r.clicked() {
                        out.push(Command::BrowserSetName(e.name.clone()));
                    }
                }
                if b.entries.is_empty() {
                    ui.label(format!(
                        "no folders and no .{} files here",
                        b.request.extensions().join(", .")
                    ));
                }
            });
        ui.horizontal(|ui| {
            ui.label("File name");
            let mut name = b.name.clone();
            let r = ui.add(egui::TextEdit::singleline(&mut name).desired_width(360.0));
            if r.changed() {
                out.push(Command::BrowserSetName(name));
            }
            if r.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter)) {
                out.push(Command::BrowserChoose);
            }
        });
        ui.horizontal(|ui| {
            let answer = if b.request.is_open() { "Open" } else { "Save" };
            if ui.button(answer).clicked() {
                out.push(Command::BrowserChoose);
            }
            if ui.button("Cancel").clicked() {
                out.push(Command::BrowserCancel);
            }
        });
    });
}
