//! Saving: the image of A, the view as shown, the heat map and the inspection, each asking
//! before it replaces a file, with the settings written into the PNG's text.

use std::path::PathBuf;

use footprint_core::filter::FilterKind;
use footprint_core::metrics;

use super::export;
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
                .then(|| footprint_core::gpu::adapter_name().ok())
                .flatten()
                .map(|name| ("footprint:gpu_adapter".into(), name)),
        )
        .collect()
    }

    /// Writes the inspection as JSON (what `footprint inspect` prints for the pixel) next to
    /// the texture view's PNG with its overlays.
    pub(super) fn save_inspection(&mut self) {
        let (Some(i), Some(_), Some(_)) = (&self.inspection, &self.overlay, &self.level_view)
        else {
            self.error = Some("no textured pixel inspected".into());
            return;
        };
        let [x, y] = i.pixel;
        let Some(path) = self
            .dialogs
            .save_png(&format!("footprint-pixel-{x}-{y}.png"))
        else {
            return;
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
                    return;
                };
                if p.exists() {
                    // Never overwrite without asking.
                    self.pending_overwrite = Some(PendingOverwrite {
                        path: p,
                        view,
                        heat_map: false,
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
                let Some(p) = self
                    .dialogs
                    .save_png(&format!("footprint-heat-{}.png", heat.aov.name()))
                else {
                    return;
                };
                if p.exists() {
                    self.pending_overwrite = Some(PendingOverwrite {
                        path: p,
                        view: false,
                        heat_map: true,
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
