//! Every change the window asks of the viewer's logic, as one enum: buttons, menu entries
//! and keyboard shortcuts all send a [`Command`], and so does what the window itself reports
//! (its panel's size, the pixels on screen, a key held, an upload done, an error of its own).
//! [`super::Viewer::apply`] is the only place that acts on one. Names and help texts live
//! here, so the menus and the help window are generated from one table (as rerun's
//! `UICommand`); the keys bound to them are the window's (`super::ui::shortcuts`).

use footprint_core::filter::FilterKind;
use footprint_core::filter::{PixelFilter, Reconstruction};
use footprint_core::footprint::fragments::FragmentMode;
use footprint_core::footprint::lod::LodChoice;
use footprint_core::glam::Vec2;
use footprint_core::render::Shading;

use super::image_view::ImageView;
use super::settings::{CompareMode, RenderSize};

/// A user action.
#[derive(Clone, Debug, PartialEq)]
pub enum Command {
    /// Open a glTF file (a file dialog, or the injected path in tests).
    OpenFile,
    /// Load this scene (`builtin:NAME` or a path).
    OpenScene(String),
    /// Reload the current scene from disk.
    ReloadScene,
    /// Save the rendered image of filter A (render resolution, no UI) as PNG.
    SaveImage,
    /// Save the compare or difference view as shown (render resolution) as PNG.
    SaveView,
    /// Export the values per pixel (A, B, |A − reference|, k, fragments, cells, uv) as one
    /// multi-layer OpenEXR, as `footprint render --values` writes them.
    ExportValues,
    /// Frame the whole scene.
    FrameScene,
    /// Go to the scene's camera N.
    SceneCamera(usize),
    /// Filter of side A.
    SetFilterA(FilterKind),
    /// Filter of side B.
    SetFilterB(FilterKind),
    /// Swap the filters of A and B.
    SwapFilters,
    /// Switch between showing A and B (or leave the difference view).
    FlipAB,
    /// Compare mode.
    SetCompare(CompareMode),
    /// Unlit or Lambert shading.
    SetShading(Shading),
    /// Render the reference for the current kernel in the background, then PSNR and FLIP.
    RenderReference,
    /// Fit the image to the panel.
    ZoomFit,
    /// One rendered pixel per screen pixel.
    ZoomOneToOne,
    /// Magnify the image (nearest filtering: pixels become squares).
    ZoomIn,
    /// Shrink the image.
    ZoomOut,
    /// Show or hide the controls panel.
    ToggleControls,
    /// Show or hide the help window.
    ToggleHelp,
    /// Re-trace from scratch (drops the G-buffer).
    Rerender,
    /// Close the viewer.
    Quit,
    /// The pixel kernel (box or Gaussian).
    SetPixelFilter(PixelFilter),
    /// The final level k.
    SetK(LodChoice),
    /// The cut into fragments.
    SetFragments(FragmentMode),
    /// The texel reconstruction.
    SetReconstruction(Reconstruction),
    /// The aniso filter's maximum anisotropy (1, 2, 4, 8 or 16).
    SetMaxAnisotropy(u32),
    /// The render size.
    SetSize(RenderSize),
    /// Full-resolution samples per pixel to stop at.
    SetSampleBudget(u32),
    /// Reference samples per pixel axis.
    SetReferenceSamples(u32),
    /// The split line, 0 to 1 of the image width.
    SetSplit(f32),
    /// Gain of the difference view.
    SetDifferenceGain(f32),
    /// Zoom the image by `factor` keeping the point at `cursor` (points from the panel
    /// centre) in place.
    ZoomAt {
        /// Magnification factor.
        factor: f32,
        /// The fixed point, in points from the panel centre.
        cursor: Vec2,
    },
    /// Pan the image by this many points.
    PanImage(Vec2),
    /// Zoom and pan the image to this view at once; a view the zoom gestures cannot reach
    /// is refused ([`ImageView::is_reachable`]).
    SetImageView(ImageView),
    /// The zoom "fit" currently means (sent before the first hand zoom).
    SetFitZoom(f32),
    /// Orbit the camera around its target.
    Orbit {
        /// Turn around world up.
        yaw_rad: f32,
        /// Raise the eye.
        pitch_rad: f32,
    },
    /// Pan the camera (world units along its right and up axes).
    PanCamera {
        /// Along the camera's right axis.
        right: f32,
        /// Along the camera's up axis.
        up: f32,
    },
    /// Dolly: scale the distance to the target.
    Dolly(f32),
    /// A fly step (see [`footprint_core::camera::fly`]).
    Fly {
        /// Forward, world units.
        forward: f32,
        /// Right, world units.
        right: f32,
        /// Up, world units.
        up: f32,
        /// Turn left.
        yaw_rad: f32,
        /// Look up.
        pitch_rad: f32,
    },
    /// The heat map over the image (`None`: off).
    SetOverlay(Option<footprint_core::metrics::Aov>),
    /// The heat map's opacity.
    SetOverlayOpacity(f32),
    /// Open the pixel inspector on this pixel (render pixels from the top-left).
    Inspect([u32; 2]),
    /// Move the inspected pixel by (dx, dy).
    MoveInspected([i32; 2]),
    /// A what-if k for the inspected pixel alone (`None`: the global setting).
    SetInspectK(Option<u32>),
    /// The pyramid level the inspector's texture view shows (`None`: the pixel's k).
    SetInspectLevel(Option<u32>),
    /// Close the pixel inspector.
    CloseInspector,
    /// Record the shimmer mode's slow dolly with this many frames.
    RecordShimmer(usize),
    /// Close the shimmer window (stops a recording).
    CloseShimmer,
    /// Show or hide the eight neighbouring pixels' footprints in the inspector.
    ToggleNeighbours,
    /// Save the inspector's texture view with its overlays (PNG, at the chosen scale) and its data
    /// (JSON, as `footprint inspect` prints it).
    SaveInspection,
    /// Output pixels per texture cell in the inspector's saved view (`None`: about 512
    /// pixels on a side).
    SetInspectExportScale(Option<u32>),
    /// Save the heat map alone (its colours at render resolution, no image under it) as PNG.
    SaveHeatMap,
    /// The in-window file dialog: list this folder (relative to the one shown).
    BrowserOpenFolder(std::path::PathBuf),
    /// The in-window file dialog: the folder above.
    BrowserUp,
    /// The in-window file dialog: the file name typed or picked.
    BrowserSetName(String),
    /// The in-window file dialog: take the file named.
    BrowserChoose,
    /// The in-window file dialog: close it, choosing nothing.
    BrowserCancel,
    /// Answer to "overwrite the file?".
    ConfirmOverwrite(bool),
    /// Close the error window.
    DismissError,
    /// Show this error until dismissed (a dropped file that is no scene, settings that could
    /// not be read or saved).
    ShowError(String),
    /// The viewport panel's size in physical pixels, as the window laid it out: a render
    /// size that follows the panel follows it.
    SetPanelSize([f32; 2]),
    /// The rendered pixels the viewport shows (`None`: all of them, or no image yet), so a
    /// re-filter renders what is on screen first.
    SetVisiblePixels(Option<footprint_core::render::PixelRect>),
    /// Show B in place of the compare while the key is held (`false`: released).
    PeekB(bool),
    /// The window uploaded the last frame taken from the presenter into its textures.
    FrameUploaded,
}

impl Command {
    /// The commands with a fixed meaning, in the order the help window lists them.
    pub fn listed() -> Vec<Command> {
        vec![
            Command::OpenFile,
            Command::ReloadScene,
            Command::SaveImage,
            Command::SaveView,
            Command::ExportValues,
            Command::FrameScene,
            Command::SwapFilters,
            Command::FlipAB,
            Command::SetCompare(CompareMode::Split),
            Command::SetCompare(CompareMode::Difference),
            Command::RenderReference,
            Command::ZoomFit,
            Command::ZoomOneToOne,
            Command::ZoomIn,
            Command::ZoomOut,
            Command::ToggleControls,
            Command::ToggleHelp,
            Command::Rerender,
            Command::Quit,
        ]
    }

    /// The name shown in menus and the help window.
    pub fn name(&self) -> String {
        match self {
            Command::OpenFile => "Open glTF…".into(),
            Command::OpenScene(s) => format!("Open {s}"),
            Command::ReloadScene => "Reload scene".into(),
            Command::SaveImage => "Save image (filter A)…".into(),
            Command::SaveView => "Save view as shown…".into(),
            Command::SaveHeatMap => "Save heat map…".into(),
            Command::ExportValues => "Export values…".into(),
            Command::FrameScene => "Frame the scene".into(),
            Command::SceneCamera(i) => format!("Scene camera {i}"),
            Command::SetFilterA(f) => format!("A: {}", f.name()),
            Command::SetFilterB(f) => format!("B: {}", f.name()),
            Command::SwapFilters => "Swap A and B".into(),
            Command::FlipAB => "Flip A/B".into(),
            Command::SetCompare(m) => m.label().into(),
            Command::SetShading(Shading::Unlit) => "Unlit".into(),
            Command::SetShading(Shading::Lambert) => "Lambert".into(),
            Command::RenderReference => "Render reference".into(),
            Command::ZoomFit => "Zoom to fit".into(),
            Command::ZoomOneToOne => "Zoom 1:1".into(),
            Command::ZoomIn => "Zoom in".into(),
            Command::ZoomOut => "Zoom out".into(),
            Command::ToggleControls => "Controls panel".into(),
            Command::ToggleHelp => "Help".into(),
            Command::Rerender => "Re-trace".into(),
            Command::Quit => "Quit".into(),
            other => format!("{other:?}"),
        }
    }

    /// What the command does, for the help window and tooltips.
    pub fn help(&self) -> &'static str {
        match self {
            Command::OpenFile => "Open a .gltf or .glb file; the current scene stays if it fails",
            Command::OpenScene(_) => "Load a built-in scene or a recent file",
            Command::ReloadScene => "Load the current scene again from disk",
            Command::SaveImage => "Filter A's image at render resolution, sRGB PNG with metadata",
            Command::SaveView => {
                "The split or difference view at render resolution, as shown (with the heat map when one is on)"
            }
            Command::ExportValues => {
                "One OpenEXR at render resolution: A and B (linear RGBA), |A − reference| once the reference is rendered, k, fragments, cells and uv, the settings in its header (as `footprint render --values`)"
            }
            Command::FrameScene => "Move the camera so the whole scene is in view",
            Command::SceneCamera(_) => "One of the scene's own cameras",
            Command::SetFilterA(_) | Command::SetFilterB(_) => "Choose a side's filter",
            Command::SwapFilters => "Exchange the filters of A and B",
            Command::FlipAB => "Show A alone, then B alone (hold B to peek at B)",
            Command::SetCompare(CompareMode::Split) => "A left, B right of a draggable line",
            Command::SetCompare(CompareMode::Difference) => "|A − B| × gain in false colour",
            Command::SetCompare(_) => "How A and B are shown",
            Command::SetShading(_) => "Lighting of the hits",
            Command::RenderReference => {
                "Supersampled reference for the current kernel; then PSNR and FLIP of A and B"
            }
            Command::ZoomFit => "Fit the rendered image to the panel",
            Command::ZoomOneToOne => "One rendered pixel per screen pixel",
            Command::ZoomIn => "Magnify (nearest: rendered pixels become squares)",
            Command::ZoomOut => "Shrink the image",
            Command::ToggleControls => "Show or hide the controls on the left",
            Command::ToggleHelp => "This window",
            Command::Rerender => "Trace again from the coarse passes (drops the G-buffer)",
            Command::Quit => "Close the viewer (settings are saved)",
            Command::SaveInspection => {
                "The texture view with its overlays as PNG (at the chosen pixels per cell) and the inspection as JSON beside it"
            }
            Command::SaveHeatMap => {
                "The heat map alone, its colours at render resolution, as PNG (the view with it blended in is \"Save view as shown\")"
            }
            _ => "A control or gesture of the viewer",
        }
    }
}
