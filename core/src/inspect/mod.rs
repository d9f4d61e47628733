//! Everything about one pixel's texture lookup, as plain serde data: what `footprint
//! inspect` prints and what the viewer's inspector shows.
//!
//! The inspection follows the renderer exactly: the same centre ray, the same footprint
//! region (the pixel for one sample per pixel, 1/√n of it for n), the same filters built
//! from the caller's shared [`PyramidCache`](crate::filter::PyramidCache) (so no pyramid is
//! built twice), and the walk's trace comes from the quadtree filter's own fragments.
//!
//! The files depend one way: `inspection` computes a [`PixelInspection`]; `overlay` turns it
//! into the [`InspectorOverlay`] to draw (and holds [`UvToPixel`], which places it inside the
//! pixel); `picture` draws a level window with the overlay as an image; [`view`] assembles
//! what the viewer's inspector shows around one inspection (the level window, the
//! neighbours' quads, the saved picture, the sampler's wraps). This file only declares them
//! and hands their names on.

mod inspection;
mod overlay;
mod picture;
pub mod view;

pub use inspection::{
    InspectedFootprint, InspectedFragment, InspectedGaussPart, InspectedHit, InspectedProbes,
    InspectedStfSample, InspectedTexture, PixelInspection, inspect_pixel,
};
pub use overlay::{
    InspectorOverlay, OverlayCell, OverlayGaussPart, OverlayProbes, OverlayStfSample, UvToPixel,
};
pub use picture::{
    CUT_FRAGMENT_COLOR, GAUSS_PART_COLOR, INTEGRATED_QUAD_COLOR, PROBE_COLOR, STF_SAMPLE_COLOR,
    draw_overlay, level_color, level_window,
};

#[cfg(test)]
mod tests;
