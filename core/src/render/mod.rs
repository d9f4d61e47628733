//! The progressive multithreaded tracer: framebuffer, texture-filter hook, passes, tiles,
//! generations, cancellation and progress, behind an API that a viewer polls without
//! blocking.
//!
//! A job renders coarse to fine: passes with blocks of 8, 4 and 2 pixels (one ray per block,
//! filling the block, so the image is complete after every pass), then the full-resolution
//! pass, then optional jittered passes accumulated for geometric anti-aliasing. Each pass is
//! split into square tiles that rayon renders in parallel. Starting a new job bumps the
//! generation number; workers check it before every tile, so the old job stops within one
//! tile's time and can no longer write into the framebuffer.
//!
//! The files depend one way: `renderer` (the [`Renderer`] handle) starts a `job`, which
//! renders its passes in `tiles` with [`shading`] over the [`settings`]' passes into
//! [`framebuffer`]s, keeping the hits as a `gbuffer` and what it did as a `report`; this file
//! only declares them and hands their names on.

mod batch;
pub mod framebuffer;
mod gbuffer;
mod job;
mod renderer;
mod report;
pub mod settings;
pub mod shading;
mod state;
mod tiles;

pub use framebuffer::{Framebuffer, NO_HIT, PixelHit};
pub use gbuffer::{GBuffer, GBufferTexel};
pub use job::{running_jobs, started_jobs};
pub use renderer::{Renderer, render_blocking};
pub use report::{JobReport, JobTimeline, PassStats, Progress, Seen};
pub use settings::{
    Pass, PassPart, PixelRect, REFILTER_PREVIEW_BLOCK_PX, RenderSettings, Shading,
    full_res_region_side_px,
};
pub use shading::{ShadedSample, shade_sample};

#[cfg(test)]
mod tests;
