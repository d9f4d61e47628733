//! Saving: the image of A, the view as shown, the heat map and the inspection, each asking
//! before it replaces a file, with the settings written into the PNG's text.

use std::path::PathBuf;

use footprint_core::filter::FilterKind;
use footprint_core::metrics;

use super::export;
use super::file_browser::{DialogRequest, FileBrowser};
use super::logic::{PendingOverwrite, Viewer};
use super::settings::CompareMode;
use footprint_core::inspect::view::InspectionPicture;

impl Viewer {
    /// The image a save writes: filter A's (`view` false) or the view as shown.
    pub fn image_to_save(&self, view: bool) -> Option<image::RgbaImage> {
        let (a, b) = Self::srgb_sides(self.scene.as_ref()?);
        if !view {
            return Some(a);
        }
        let compare = if self.peek_b {
            CompareMode::OnlyB
        } else {
            self.settings.compare
        };
        let shown = self.compare_image(compare, a, b)?;
        // The heat-map overlay is part of the view as shown: blended as the display blends it.
        match (&self.heat, self.settings.overlay) {
            (Some(h), Some(aov)) if h.aov == aov => {
                metrics::blend_over(&shown, &h.image, self.settings.overlay_opacity)
            }
            _ => Some(shown),
        }
    }

    /// The compare view of the two sides' images.
    pub(super) fn compare_image(
        &self,
        compare: CompareMode,
        a: image::RgbaImage,
        b: image::RgbaImage,
    ) -> Option<image::RgbaImage> {
        Some(match compare {
            CompareMode::OnlyA => a,
            CompareMode::OnlyB => b,
            CompareMode::Split => {
                let col = (self.settings.split * a.width() as f32).round() as u32;
                metrics::compose_split(&a, &b, col)?
            }
            CompareMode::Difference => {
                let mut out = Vec::new();
                metrics::difference_false_color(
                    a.as_raw(),
                    b.as_raw(),
                    self.settings.difference_gain,
                    &mut out,
                )?;
                image::RgbaImage::from_raw(a.width(), a.height(), out)?
            }
        })
    }

    /// The text metadata written into saved PNGs.
    pub fn metadata(&self, view: bool) -> Vec<(String, String)> {
        let s = &self.settings;
        let cam = self.camera.as_ref().map_or_else(String::new, |c| {
            format!(
                "position {:?} target {:?} vertical_fov_rad {}",
                c.position.to_array(),
                c.target.to_array(),
                c.vertical_fov_rad
            )
        });
        let spp = self
            .progress()
            .map_or(0, |(_, r)| r.samples_per_pixel_done());
        vec![
            (
                "Software".into(),
                format!("footprint {}", env!("CARGO_PKG_VERSION")),
            ),
            ("footprint:scene".into(), s.scene.clone()),
            ("footprint:camera".into(), cam),
            (
                "footprint:filter_a".into(),
                self.describe_filter(s.filter_a),
            ),
            (
                "footprint:filter_b".into(),
                self.describe_filter(s.filter_b),
            ),
            ("footprint:kernel".into(), s.pixel_filter.name().into()),
            ("footprint:k".into(), s.k.name()),
            ("footprint:fragments".into(), s.fragments.name()),
            (
                "footprint:reconstruction".into(),
                s.reconstruction.name().into(),
            ),
            (
                "footprint:max_anisotropy".into(),
                s.max_anisotropy.to_string(),
            ),
            ("footprint:samples_per_pixel".into(), spp.to_string()),
            (
                "footprint:image".into(),
                if view {
                    match (&self.heat, s.overlay) {
                        (Some(_), Some(aov)) => format!(
                            "view as shown ({}) under the heat map of {} at opacity {:.2}",
                            s.compare.label(),
                            aov.name(),
                            s.overlay_opacity
                        ),
                        _ => format!("view as shown ({})", s.compare.label()),
                    }
                } else {
                    "filter A".into()
                },
            ),
        ]
        .into_iter()
        .chain(
            [s.filter_a, s.filter_b]
                .contains(&FilterKind::Gpu)
                .then(|| footprint_core::filter::gpu::adapter_name().ok())
                .flatten()
                .map(|name| ("footprint:gpu_adapter".into(), name)),
        )
        .collect()
    }

    /// Writes the inspection as JSON (what `footprint inspect` prints for the pixel) next to
    /// the texture view's PNG with its overlays.
    pub(super) fn save_inspection(&mut self, chosen: Option<PathBuf>) {
        let (Some(i), Some(_), Some(_)) = (&self.inspection, &self.overlay, &self.level_view)
        else {
            self.error = Some("no textured pixel inspected".into());
            return;
        };
        let [x, y] = i.pixel;
        let path = match chosen {
            Some(p) => p,
            None => {
                let name = format!("footprint-pixel-{x}-{y}.png");
                let Some(p) = self.dialogs.save_png(&name) else {
                    self.fall_back(DialogRequest::SaveInspection, &name);
                    return;
                };
                p
            }
        };
        let json_path = path.with_extension("json");
        let Some(InspectionPicture { image: picture, .. }) = self.inspection_picture() else {
            return;
        };
        let Some(i) = &self.inspection else {
            return;
        };
        let json = match serde_json::to_value(i).and_then(|v| serde_json::to_string_pretty(&v)) {
            Ok(j) => j,
            Err(e) => {
                self.error = Some(format!("inspection to JSON: {e}"));
                return;
            }
        };
        let result = export::write_png(&path, &picture, &self.metadata(false)).and_then(|()| {
            crate::files::write_atomically(&json_path, true, |w| {
                use std::io::Write as _;
                w.write_all(json.as_bytes())?;
                Ok(())
            })
        });
        match result {
            Ok(()) => {
                self.notice = Some(format!(
                    "saved {} and {}",
                    path.display(),
                    json_path.display()
                ))
            }
            Err(e) => self.error = Some(format!("{e:#}")),
        }
    }

    /// Where a native dialog answered without showing anything (no portal), opens the
    /// in-window dialog for `request` instead, on the folder of the scene's file (else the
    /// most recent file's, else the current folder), with `name` in its name field. A
    /// dialog the user cancelled changes nothing.
    pub(super) fn fall_back(&mut self, request: DialogRequest, name: &str) {
        if !self.dialogs.unavailable() {
            return;
        }
        let folder_of = |spec: &str| {
            footprint_core::scene::scene_file(spec)
                .and_then(|f| f.parent())
                .filter(|p| p.is_dir())
                .map(std::path::Path::to_owned)
        };
        let folder = folder_of(&self.settings.scene)
            .or_else(|| self.settings.recent_files.iter().find_map(|f| folder_of(f)))
            .unwrap_or_else(|| PathBuf::from("."));
        self.file_browser = Some(FileBrowser::new(request, &folder, name));
    }

    /// The in-window dialog's answer: its file, for what it was opened for; an empty name or
    /// a missing file to open keeps it open and says so.
    pub(super) fn browser_choose(&mut self) {
        let Some(b) = &mut self.file_browser else {
            return;
        };
        let Some(path) = b.chosen() else {
            b.error = Some(if b.request.is_open() {
                format!("no file {:?} in {}", b.name.trim(), b.folder.display())
            } else {
                "type a file name".to_owned()
            });
            return;
        };
        let request = b.request;
        self.file_browser = None;
        if !request.is_open() && request != DialogRequest::SaveInspection && path.exists() {
            // Never overwrite without asking, as after the native dialog.
            self.pending_overwrite = Some(PendingOverwrite { path, request });
            return;
        }
        self.write_chosen(request, path);
    }

    /// Does what `request` asks with `path`, a dialog's answer the user has confirmed.
    pub(super) fn write_chosen(&mut self, request: DialogRequest, path: PathBuf) {
        match request {
            DialogRequest::Open => self.begin_load(&path.to_string_lossy()),
            DialogRequest::SaveImage { view } => self.save(view, Some(path)),
            DialogRequest::SaveHeatMap => self.save_heat_map(Some(path)),
            DialogRequest::ExportValues => self.export_values(Some(path)),
            DialogRequest::SaveInspection => self.save_inspection(Some(path)),
        }
    }

    /// Exports the values per pixel as one OpenEXR (core's `write_values_exr`, the file
    /// `footprint render --values` writes): A, B when the compare has a second filter,
    /// |A − reference| once the reference of the current view is rendered, and A's
    /// statistics and hits; the settings go into its header. Asks before replacing a file.
    pub(super) fn export_values(&mut self, confirmed: Option<PathBuf>) {
        let path = match confirmed {
            Some(p) => p,
            None => {
                let name = "footprint-values.exr";
                let Some(p) = self.dialogs.save_exr(name) else {
                    self.fall_back(DialogRequest::ExportValues, name);
                    return;
                };
                if p.exists() {
                    self.pending_overwrite = Some(PendingOverwrite {
                        path: p,
                        request: DialogRequest::ExportValues,
                    });
                    return;
                }
                p
            }
        };
        let Some(scene) = &self.scene else {
            self.error = Some("nothing rendered yet to export".into());
            return;
        };
        // The reference only while it belongs to the current view (`follow_reference` drops
        // a stale one).
        let reference = self
            .reference_image
            .is_some()
            .then(|| scene.reference.with_framebuffer(Clone::clone));
        let mut attributes: Vec<(String, String)> = self
            .metadata(false)
            .into_iter()
            .filter(|(k, _)| k.starts_with("footprint:") && k != "footprint:image")
            .collect();
        if reference.is_some() {
            attributes.push((
                "footprint:diff".into(),
                format!(
                    "|A - reference|, reference {}x{} rays per pixel",
                    self.settings.reference_samples, self.settings.reference_samples
                ),
            ));
        }
        let result = scene.renderer.with_framebuffers(|fbs| {
            let layers = footprint_core::values::ValueLayers {
                a: &fbs[0],
                b: fbs.get(1),
                reference: reference.as_ref(),
            };
            crate::files::write_atomically(&path, true, |file| {
                footprint_core::values::write_values_exr(file, &layers, &attributes)
                    .map_err(anyhow::Error::from)
            })
        });
        match result {
            Ok(()) => self.notice = Some(format!("exported {}", path.display())),
            Err(e) => self.error = Some(format!("cannot export {}: {e:#}", path.display())),
        }
    }

    pub(super) fn save(&mut self, view: bool, confirmed: Option<PathBuf>) {
        let path = match confirmed {
            Some(p) => p,
            None => {
                let name = if view {
                    "footprint-view.png"
                } else {
                    "footprint.png"
                };
                let Some(p) = self.dialogs.save_png(name) else {
                    self.fall_back(DialogRequest::SaveImage { view }, name);
                    return;
                };
                if p.exists() {
                    // Never overwrite without asking.
                    self.pending_overwrite = Some(PendingOverwrite {
                        path: p,
                        request: DialogRequest::SaveImage { view },
                    });
                    return;
                }
                p
            }
        };
        let Some(img) = self.image_to_save(view) else {
            self.error = Some("nothing rendered yet to save".into());
            return;
        };
        match export::write_png(&path, &img, &self.metadata(view)) {
            Ok(()) => self.notice = Some(format!("saved {}", path.display())),
            Err(e) => self.error = Some(format!("{e:#}")),
        }
    }

    /// Saves the heat map alone (its colours, at render resolution, no image under it) as
    /// PNG, asking before it replaces a file; the metadata names the statistic and its
    /// value range.
    pub(super) fn save_heat_map(&mut self, confirmed: Option<PathBuf>) {
        let Some(heat) = self.heat.clone() else {
            self.error = Some("no heat map shown: choose an overlay first".into());
            return;
        };
        let path = match confirmed {
            Some(p) => p,
            None => {
                let name = format!("footprint-heat-{}.png", heat.aov.name());
                let Some(p) = self.dialogs.save_png(&name) else {
                    self.fall_back(DialogRequest::SaveHeatMap, &name);
                    return;
                };
                if p.exists() {
                    self.pending_overwrite = Some(PendingOverwrite {
                        path: p,
                        request: DialogRequest::SaveHeatMap,
                    });
                    return;
                }
                p
            }
        };
        let mut text = self.metadata(false);
        for (k, v) in &mut text {
            if k == "footprint:image" {
                *v = match heat.range {
                    Some((lo, hi)) => {
                        format!("heat map of {} (filter A), {lo} to {hi}", heat.aov.name())
                    }
                    None => format!(
                        "heat map of {} (filter A): no pixel has a value",
                        heat.aov.name()
                    ),
                };
            }
        }
        match export::write_png(&path, &heat.image, &text) {
            Ok(()) => self.notice = Some(format!("saved {}", path.display())),
            Err(e) => self.error = Some(format!("{e:#}")),
        }
    }
}
