//! Footprint core: exact texture filtering over pixel footprints with a full quadtree.
//!
//! The path of one pixel: camera ray → hit → footprint quad in uv → axis-aligned fragments →
//! [`integrate()`] on the texture's [`texture::pyramid::Pyramid`] → Σ weighted colour / Σ area.
//! See `ARCHITECTURE.md` at the repository root for the code map and invariants.

pub mod bvh;
pub mod camera;
pub mod fastmath;
pub mod filter;
pub mod footprint;
pub mod fuzzing;
pub mod geometry;
pub mod inspect;
pub mod integrate;
pub mod metrics;
pub mod raster;
pub mod render;
pub mod scene;
pub mod shimmer;
pub mod testing;
pub mod texture;
pub mod values;

pub use glam;
pub use integrate::{Case, Integral, IntegrateError, NoTrace, Rect, Trace, Visitor, integrate};
