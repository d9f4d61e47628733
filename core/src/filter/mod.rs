//! The texture filters: the interface the renderer calls ([`TextureFilter`], [`SampleRequest`],
//! [`FilterSample`], [`FilterStats`]), the registry of every filter ([`FilterKind`]) and one
//! file per family. Every footprint filter takes the same [`Footprint`](crate::footprint::Footprint)
//! (the pixel's quad in uv), explicitly: [`FootprintFilter::filter_footprint`] takes a prepared
//! texture, a footprint and the wrap modes, the way pbrt's `MIPMap::Filter` takes its
//! derivatives, and the point filters take it too (they read its centre).
//!
//! - `nearest`, `bilinear` ([`point`]): one lookup of the texture at the hit.
//! - `quadtree` (this project's method): by default (`--fragments exact`) the exact integral
//!   of the level-k texture over the quad itself ([`crate::integrate::exact`]: per level-k row whole
//!   inner cells, walked by the paper's method where they form large blocks, and boundary
//!   cells by their exact overlap); with the other modes the quad is cut into fragments
//!   ([`crate::footprint::fragments`]), each fragment's weighted colour is the paper's exact walk over
//!   the level-k texture ([`crate::integrate`](mod@crate::integrate)); k chosen per pixel
//!   ([`crate::footprint::lod`]); the colour is Σ weighted / Σ area ([`quadtree`]).
//! - `sat`: the same fragments and k, integrated with a summed-area table of level k: an
//!   independent exactness cross-check (and the classic constant-time baseline; [`quadtree`]).
//! - `trilinear`: GPU-style: level of detail from the footprint's longer axis, bilinear on
//!   the two nearest pyramid levels, blended.
//! - `ewa`: pbrt-v4's elliptical weighted average: a Gaussian over the ellipse of the two
//!   footprint axes (the shorter grown to at most [`EWA_MAX_ANISOTROPY`]), on the two levels
//!   around the shorter axis's level, blended ([`mip`], with `trilinear`).
//! - `reference`: n × n stratified samples over the pixel, each bilinear on the full-resolution
//!   texture. In the renderer every sample is its own ray (so the ground truth knows nothing
//!   of footprints); for a bare footprint (batch lookups) the samples are spread over the quad
//!   with area weights ([`mod@reference`]).
//! - `aniso`: the hardware anisotropic sampler's model after EXT_texture_filter_anisotropic:
//!   up to `max_anisotropy` trilinear probes along the major axis ([`aniso`]).
//! - `stf`: stochastic texture filtering: one cell per sample at a position drawn from the
//!   box over the quad (or the Gaussian pixel kernel), noisy per pass ([`stf`]).
//! - `closed-form`: the exact box integral over the quad itself, analytic for checkerboards,
//!   else by clipping small footprints against the texels, else the quadtree at k = N
//!   ([`closed_form`]).
//!
//! A footprint of zero area (a point, e.g. from a degenerate triangle) is a point lookup in
//! every filter: the footprint methods take the level-N texel that holds it (the limit of the
//! box integral as the box shrinks), trilinear and EWA do bilinear on level N.
//!
//! Pyramids (and summed-area tables) are built once per texture and shared by all threads,
//! see [`PyramidCache`].
//!
//! Inside the folder the files depend one way: [`kind`] (the registry and the dispatch) uses
//! the families; [`closed_form`] falls back to [`quadtree`]; the families use [`point`] (the
//! zero-area lookups), [`options`], [`prepared`] and [`interface`]; none of them uses
//! [`kind`]. This file only declares the modules and hands their names on.

pub mod aniso;
pub mod closed_form;
pub mod gpu;
pub mod interface;
pub mod kind;
pub mod mip;
pub mod options;
pub mod point;
pub mod prepared;
pub mod quadtree;
pub mod reference;
pub mod stf;

pub use interface::{
    BatchFilter, FilterSample, FilterStats, LEVEL_SLOTS, LevelCells, SampleRequest, TextureFilter,
    request_footprint,
};
pub use kind::{FilterKind, FootprintFilter, GaussSquare};
pub use mip::EWA_MAX_ANISOTROPY;
pub use options::{
    ANISO_MAX_ANISOTROPY_CHOICES, DEFAULT_ANISO_MAX_ANISOTROPY, MaxAnisotropyError,
    parse_max_anisotropy,
};
pub use options::{
    DEFAULT_REFERENCE_SAMPLES_PER_AXIS, FilterOptions, GAUSS_RADIUS_PX, GAUSS_SIGMA_PX,
    GAUSS_SQUARES, PixelFilter, Reconstruction,
};
pub use point::{PointFilter, bilinear_on_level};
pub use prepared::{PreparedTexture, PyramidCache, SAT_MAX_LEVEL};
pub use quadtree::{FragmentDetail, exact_integrated_quad};
