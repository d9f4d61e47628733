//! What the viewer remembers between runs: one serde struct, stored as JSON in
//! [`settings_path`] and written atomically (a temporary file, then a rename), so a crash or
//! a full disk in the middle of a save leaves the previous settings, never half a file.
//! eframe's own persistence is not used: it truncates its file before writing it.
//!
//! Every field has a default, so a settings file from an older version (or a hand-edited one)
//! loads; values that no longer apply (a deleted recent file, a camera the scene lacks) are
//! dropped by [`ViewerSettings::sanitize`] when they are used, never a crash.

use footprint_core::filter::FilterKind;
use footprint_core::filter::{
    ANISO_MAX_ANISOTROPY_CHOICES, DEFAULT_ANISO_MAX_ANISOTROPY, FilterOptions, PixelFilter,
    Reconstruction,
};
use footprint_core::footprint::fragments::FragmentMode;
use footprint_core::footprint::lod::LodChoice;
use footprint_core::render::Shading;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Where the viewer keeps its settings: `$FOOTPRINT_SETTINGS` if set, else
/// `$XDG_CONFIG_HOME/footprint/settings.json`, else `$HOME/.config/footprint/settings.json`.
/// `None` when none of these variables is set.
pub fn settings_path() -> Option<PathBuf> {
    let var = |name: &str| std::env::var_os(name).filter(|v| !v.is_empty());
    if let Some(p) = var("FOOTPRINT_SETTINGS") {
        return Some(PathBuf::from(p));
    }
    let config = var("XDG_CONFIG_HOME")
        .map(PathBuf::from)
        .or_else(|| var("HOME").map(|h| PathBuf::from(h).join(".config")))?;
    Some(config.join("footprint").join("settings.json"))
}

/// How the two filters are shown.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum CompareMode {
    /// A on the left of a draggable split line, B on the right.
    #[default]
    Split,
    /// A alone.
    OnlyA,
    /// B alone.
    OnlyB,
    /// |A − B| × gain in false colour.
    Difference,
}

impl CompareMode {
    /// Every mode, in menu order.
    pub const ALL: [CompareMode; 4] = [
        CompareMode::Split,
        CompareMode::OnlyA,
        CompareMode::OnlyB,
        CompareMode::Difference,
    ];

    /// The label in the UI.
    pub fn label(self) -> &'static str {
        match self {
            CompareMode::Split => "Split A | B",
            CompareMode::OnlyA => "A only",
            CompareMode::OnlyB => "B only",
            CompareMode::Difference => "Difference |A − B|",
        }
    }
}

/// The render size: the viewport panel's, scaled, or a fixed one.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum RenderSize {
    /// The panel's size in physical pixels times `scale` (0.1 to 2).
    FollowPanel {
        /// Resolution scale.
        scale: f32,
    },
    /// A fixed size in pixels.
    Fixed {
        /// Width in pixels.
        width_px: u32,
        /// Height in pixels.
        height_px: u32,
    },
}

impl Default for RenderSize {
    fn default() -> Self {
        RenderSize::FollowPanel { scale: 1.0 }
    }
}

/// The largest render side the viewer asks for (the CLI's limit is larger; an interactive
/// trace beyond this would not answer at once on a CPU).
pub const MAX_VIEW_SIDE_PX: u32 = 8192;

impl RenderSize {
    /// The size to render for a panel of `panel_px` physical pixels, each side 1 to
    /// [`MAX_VIEW_SIDE_PX`].
    pub fn resolve(self, panel_px: [f32; 2]) -> [u32; 2] {
        let clamp = |v: f32| (v.round() as i64).clamp(1, MAX_VIEW_SIDE_PX as i64) as u32;
        match self {
            RenderSize::FollowPanel { scale } => {
                let s = if scale.is_finite() {
                    scale.clamp(0.1, 2.0)
                } else {
                    1.0
                };
                [clamp(panel_px[0] * s), clamp(panel_px[1] * s)]
            }
            RenderSize::Fixed {
                width_px,
                height_px,
            } => [
                width_px.clamp(1, MAX_VIEW_SIDE_PX),
                height_px.clamp(1, MAX_VIEW_SIDE_PX),
            ],
        }
    }
}

/// Which panels are open.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default)]
pub struct Panels {
    /// The controls on the left.
    pub controls: bool,
    /// The statistics below the controls.
    pub stats: bool,
    /// The help window.
    pub help: bool,
}

impl Default for Panels {
    fn default() -> Self {
        Self {
            controls: true,
            stats: true,
            help: false,
        }
    }
}

/// The most recent files remembered.
pub const MAX_RECENT: usize = 8;

/// Everything the viewer persists.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ViewerSettings {
    /// `builtin:NAME` or a glTF path.
    pub scene: String,
    /// The scene camera the view started from.
    pub camera: usize,
    /// The filter on the left (or alone).
    pub filter_a: FilterKind,
    /// The filter on the right.
    pub filter_b: FilterKind,
    /// The pixel kernel.
    pub pixel_filter: PixelFilter,
    /// The final level k.
    pub k: LodChoice,
    /// The cut into fragments.
    pub fragments: FragmentMode,
    /// The texel reconstruction.
    pub reconstruction: Reconstruction,
    /// The aniso filter's maximum anisotropy (1, 2, 4, 8 or 16).
    pub max_anisotropy: u32,
    /// Unlit or Lambert.
    pub shading: Shading,
    /// The render size.
    pub size: RenderSize,
    /// Full-resolution samples per pixel the progressive render stops at (1 to 64).
    pub sample_budget: u32,
    /// Reference sub-pixel samples per axis (2 to 32).
    pub reference_samples: u32,
    /// How A and B are shown.
    pub compare: CompareMode,
    /// Where the split line is, 0 (left edge) to 1 (right edge) of the image.
    pub split: f32,
    /// Gain of the difference view.
    pub difference_gain: f32,
    /// Open panels.
    pub panels: Panels,
    /// A heat map of filter A's per-pixel statistic over the image (`None`: off).
    pub overlay: Option<footprint_core::metrics::Aov>,
    /// The heat map's opacity, 0 to 1.
    pub overlay_opacity: f32,
    /// Recently opened files, newest first.
    pub recent_files: Vec<String>,
}

impl Default for ViewerSettings {
    fn default() -> Self {
        Self {
            scene: "builtin:checker".to_owned(),
            camera: 0,
            filter_a: FilterKind::Quadtree,
            filter_b: FilterKind::Bilinear,
            pixel_filter: PixelFilter::Box,
            k: LodChoice::default(),
            fragments: FragmentMode::default(),
            reconstruction: Reconstruction::default(),
            max_anisotropy: DEFAULT_ANISO_MAX_ANISOTROPY,
            shading: Shading::Unlit,
            size: RenderSize::default(),
            sample_budget: 4,
            reference_samples: 8,
            compare: CompareMode::Split,
            split: 0.5,
            difference_gain: 8.0,
            panels: Panels::default(),
            overlay: None,
            overlay_opacity: 0.7,
            recent_files: Vec::new(),
        }
    }
}

impl ViewerSettings {
    /// The footprint filters' options these settings describe.
    pub fn filter_options(&self) -> FilterOptions {
        FilterOptions {
            lod: self.k,
            fragments: self.fragments,
            reference_samples_per_axis: self.reference_samples,
            reconstruction: self.reconstruction,
            pixel_filter: self.pixel_filter,
            max_anisotropy: self.max_anisotropy,
        }
    }

    /// Reads settings stored by [`ViewerSettings::store`]. `Ok(None)` when there is no file
    /// yet; an unreadable or malformed file is an error naming it (the viewer then starts from
    /// the defaults and says so, and the next save replaces the file).
    pub fn load(path: &Path) -> anyhow::Result<Option<Self>> {
        use anyhow::Context as _;
        let bytes = match std::fs::read(path) {
            Ok(b) => b,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(e) => return Err(e).with_context(|| format!("cannot read {}", path.display())),
        };
        let mut settings: Self = serde_json::from_slice(&bytes)
            .with_context(|| format!("{} is not a settings file", path.display()))?;
        settings.sanitize();
        Ok(Some(settings))
    }

    /// Writes the settings to `path` atomically (creating its folder), replacing the file.
    pub fn store(&self, path: &Path) -> anyhow::Result<()> {
        use anyhow::Context as _;
        if let Some(folder) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
            std::fs::create_dir_all(folder)
                .with_context(|| format!("cannot create {}", folder.display()))?;
        }
        crate::files::write_atomically(path, true, |w| {
            serde_json::to_writer_pretty(&mut *w, self)?;
            Ok(())
        })
    }

    /// Brings every value into its range (a hand-edited or older settings file may hold
    /// anything serde accepts) and drops recent files that no longer exist.
    pub fn sanitize(&mut self) {
        self.sample_budget = self.sample_budget.clamp(1, 64);
        self.reference_samples = self.reference_samples.clamp(2, 32);
        if !ANISO_MAX_ANISOTROPY_CHOICES.contains(&self.max_anisotropy) {
            self.max_anisotropy = DEFAULT_ANISO_MAX_ANISOTROPY;
        }
        if !self.split.is_finite() {
            self.split = 0.5;
        }
        self.split = self.split.clamp(0.0, 1.0);
        if !self.difference_gain.is_finite() {
            self.difference_gain = 8.0;
        }
        self.difference_gain = self.difference_gain.clamp(1.0, 256.0);
        if !self.overlay_opacity.is_finite() {
            self.overlay_opacity = 0.7;
        }
        self.overlay_opacity = self.overlay_opacity.clamp(0.0, 1.0);
        if LodChoice::parse(&self.k.name()).is_err() {
            self.k = LodChoice::default();
        }
        if FragmentMode::parse(&self.fragments.name()).is_err() {
            self.fragments = FragmentMode::default();
        }
        if let RenderSize::FollowPanel { scale } = &mut self.size
            && !(scale.is_finite() && (0.1..=2.0).contains(scale))
        {
            *scale = 1.0;
        }
        self.recent_files
            .retain(|f| std::path::Path::new(f).is_file());
        self.recent_files.dedup();
        self.recent_files.truncate(MAX_RECENT);
    }

    /// Puts `path` at the front of the recent files.
    pub fn remember_file(&mut self, path: &str) {
        self.recent_files.retain(|f| f != path);
        self.recent_files.insert(0, path.to_owned());
        self.recent_files.truncate(MAX_RECENT);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_settings_file_is_written_atomically_and_read_back() {
        let dir = std::env::temp_dir().join(format!("footprint-settings-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let path = dir.join("nested").join("settings.json");
        assert!(
            ViewerSettings::load(&path).unwrap().is_none(),
            "no file yet"
        );
        let settings = ViewerSettings {
            sample_budget: 7,
            ..ViewerSettings::default()
        };
        settings.store(&path).unwrap();
        assert_eq!(ViewerSettings::load(&path).unwrap(), Some(settings.clone()));
        // Replacing it leaves no temporary file behind.
        settings.store(&path).unwrap();
        let names: Vec<_> = std::fs::read_dir(path.parent().unwrap())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names, ["settings.json"]);
        // A truncated file (as eframe's non-atomic writer could leave) is an error naming it.
        std::fs::write(&path, b"{\"scene\": \"builtin:ch").unwrap();
        let err = format!("{:#}", ViewerSettings::load(&path).unwrap_err());
        assert!(err.contains("settings.json"), "{err}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn settings_survive_a_serde_round_trip() {
        let mut s = ViewerSettings {
            filter_a: FilterKind::Ewa,
            k: LodChoice::Fixed(5),
            fragments: FragmentMode::Slabs(7),
            compare: CompareMode::Difference,
            size: RenderSize::Fixed {
                width_px: 1280,
                height_px: 720,
            },
            ..Default::default()
        };
        s.remember_file("/no/such/file.glb");
        let json = serde_json::to_string(&s).unwrap();
        let back: ViewerSettings = serde_json::from_str(&json).unwrap();
        assert_eq!(back, s);
    }

    #[test]
    fn stale_or_out_of_range_values_are_dropped_not_fatal() {
        // An older file with fields missing and others out of range still loads.
        let json = r#"{"sample_budget": 100000, "split": 7.5, "recent_files": ["/no/such.glb"],
                       "max_anisotropy": 3,
                       "size": {"FollowPanel": {"scale": -3.0}}, "unknown_field": 1}"#;
        let mut s: ViewerSettings = serde_json::from_str(json).unwrap();
        s.sanitize();
        assert_eq!(s.sample_budget, 64);
        assert_eq!(s.split, 1.0);
        assert_eq!(s.max_anisotropy, 16, "a rate no sampler offers");
        assert!(s.recent_files.is_empty());
        assert_eq!(s.size, RenderSize::FollowPanel { scale: 1.0 });
        assert_eq!(s.scene, "builtin:checker");
    }

    #[test]
    fn render_size_resolves_within_limits() {
        assert_eq!(
            RenderSize::FollowPanel { scale: 0.5 }.resolve([801.0, 600.0]),
            [401, 300]
        );
        assert_eq!(
            RenderSize::FollowPanel { scale: 1.0 }.resolve([0.0, f32::NAN]),
            [1, 1]
        );
        assert_eq!(
            RenderSize::Fixed {
                width_px: 0,
                height_px: 99999
            }
            .resolve([10.0, 10.0]),
            [1, MAX_VIEW_SIDE_PX]
        );
    }
}
