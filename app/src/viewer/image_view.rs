//! The image view's zoom and pan, apart from the viewer's logic so that a [`Command`]
//! can carry one without the command list depending on the logic that applies it.
//!
//! [`Command`]: super::Command

use footprint_core::glam::Vec2;

/// The smallest magnification the zoom gestures reach (physical pixels per rendered pixel).
pub const MIN_ZOOM: f32 = 1.0 / 16.0;

/// The largest magnification (physical pixels per rendered pixel).
pub const MAX_ZOOM: f32 = 128.0;

/// The image view's zoom and pan.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImageView {
    /// Physical screen pixels per rendered pixel; `None` fits the image to the panel.
    pub zoom: Option<f32>,
    /// Offset of the image centre from the panel centre, in points.
    pub offset: Vec2,
}

impl Default for ImageView {
    fn default() -> Self {
        Self {
            zoom: None,
            offset: Vec2::ZERO,
        }
    }
}

impl ImageView {
    /// Whether the zoom gestures could reach this view: a zoom within
    /// [`MIN_ZOOM`]..=[`MAX_ZOOM`] (or fitted) and a finite offset. `Command::SetImageView`
    /// takes only such a view.
    pub fn is_reachable(&self) -> bool {
        let zoom_ok = self.zoom.is_none_or(|z| (MIN_ZOOM..=MAX_ZOOM).contains(&z));
        zoom_ok && self.offset.is_finite()
    }
}
