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
//! The files depend one way: [`jobs`] runs [`shading`] over the [`settings`]' passes into
//! [`framebuffer`]s; this file only declares them and hands their names on.

pub mod framebuffer;
pub mod jobs;
pub mod settings;
pub mod shading;

pub use framebuffer::{Framebuffer, NO_HIT, PixelHit};
pub use jobs::{
    GBuffer, GBufferTexel, JobReport, JobTimeline, PassStats, Progress, Renderer, Seen,
    render_blocking, running_jobs, started_jobs,
};
pub use settings::{
    Pass, PassPart, PixelRect, REFILTER_PREVIEW_BLOCK_PX, RenderSettings, Shading,
    full_res_region_side_px,
};
pub use shading::{ShadedSample, shade_sample};
