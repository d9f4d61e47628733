//! The job: [`run_job`] runs one job's passes tile by tile, on the state a renderer shares
//! with its job threads ([`super::state`]), until it finishes or a newer generation cancels
//! it.

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::time::Instant;

use glam::{UVec2, Vec4};
use rayon::prelude::*;

use super::batch::prepare_batches;
use super::framebuffer::Framebuffer;
use super::gbuffer::{GBuffer, GBufferTexel};
use super::report::{JobReport, JobTimeline, PassStats, Progress};
use super::settings::{Pass, PassPart, PixelRect, RenderSettings};
use super::state::{Shared, State};
use super::tiles::{TileJob, is_kept, render_tile, tile_side_px, write_tile};
use crate::filter::TextureFilter;
use crate::texture::panic_message;

/// The rays (samples per filter) `pass` takes: a part's share of the whole pass, in pixels
/// rendered per filter on average.
fn pass_rays(pass: Pass, w: u32, h: u32, shown: &[PixelRect]) -> u64 {
    let whole = pass.ray_count(w, h);
    let n = shown.len().max(1) as u64;
    let shown_rays = shown.iter().map(PixelRect::area).sum::<u64>().div_ceil(n);
    match pass.part {
        PassPart::Whole => whole,
        PassPart::Shown => shown_rays,
        PassPart::Rest => whole - shown_rays.min(whole),
    }
}

#[allow(clippy::too_many_arguments)]
pub(super) fn run_job(
    shared: &Shared,
    generation: u64,
    settings: &RenderSettings,
    filters: &[Arc<dyn TextureFilter>],
    passes: &[Pass],
    gbuffer: Option<&GBuffer>,
    shown: &[PixelRect],
    (keep, identities): (&[bool], &[Option<String>]),
) {
    let job_start = Instant::now();
    {
        let mut st = shared.lock();
        if st.timeline.generation == generation {
            st.timeline.thread_started = Some(job_start);
        }
    }
    let (w, h) = (settings.width_px, settings.height_px);
    let total_rays: u64 = passes.iter().map(|&p| pass_rays(p, w, h, shown)).sum();
    let mut rays_before = 0u64;
    let current = || shared.generation.load(Ordering::SeqCst) == generation;
    for (pass_index, &pass) in passes.iter().enumerate() {
        let pass_start = Instant::now();
        let full_res_buffers = pass.is_centre().then(|| {
            let (spare_accumulated, spare_hits) = {
                let mut st = shared.lock();
                (
                    std::mem::take(&mut st.spare_accumulated),
                    std::mem::take(&mut st.spare_gbuffer_hits),
                )
            };
            full_res_buffers(
                w as usize * h as usize,
                filters.len(),
                gbuffer.is_none(),
                spare_accumulated,
                spare_hits,
            )
        });
        {
            let mut st = shared.lock();
            if st.progress.generation != generation {
                // A newer job has started: what this one took goes back to the spares for
                // that job.
                if let Some((accumulated, filling)) = full_res_buffers {
                    st.offer_spares(accumulated, filling);
                }
                return;
            }
            if let Some((accumulated, filling)) = full_res_buffers {
                st.accumulated = accumulated;
                st.gbuffer_filling = filling;
                // The coarse passes stored their hits and statistics per block; the tiles of
                // this pass write them per pixel, and the pixels not yet reached must then
                // still read their block's.
                for fb in &mut st.framebuffers {
                    fb.expand_stat_blocks();
                }
            }
            st.progress.pass_index = pass_index;
            st.progress.block_px = pass.block_px;
            st.progress.part = pass.part;
            st.timeline.passes_started.push(Instant::now());
        }
        let tile = tile_side_px(settings, pass);
        // A part's tiles are those with a pixel it renders for some filter.
        let tiles: Vec<UVec2> = (0..h.div_ceil(tile))
            .flat_map(|ty| (0..w.div_ceil(tile)).map(move |tx| UVec2::new(tx * tile, ty * tile)))
            .filter(|o| {
                let t = PixelRect {
                    x0: o.x,
                    y0: o.y,
                    x1: (o.x + tile).min(w),
                    y1: (o.y + tile).min(h),
                };
                shown
                    .iter()
                    .zip(keep)
                    .any(|(&r, &kept)| !kept && pass.part.renders_any(r, t))
            })
            .collect();
        // A batch filter (`gpu`) sees the pass's requests before the pass asks for them.
        let job = TileJob {
            scene: &shared.scene,
            bvh: &shared.bvh,
            settings,
            filters,
            gbuffer,
            shown,
            keep,
        };
        let batches = prepare_batches(&job, pass, &tiles, &current);
        if let Err(message) = batches {
            stop_with_error(shared, generation, message);
        }
        let rays_done = AtomicU64::new(0);
        // Tiles are handed out in order (top to bottom), not split in halves as an indexed
        // parallel iterator would: the rows written between two looks then form one narrow
        // band, which is all a viewer re-encodes and uploads, and the image fills from the top.
        let render_one = |origin: UVec2| {
            if !current() {
                return;
            }
            // A panic in a filter or the tracer is caught per tile, outside the lock: the job
            // stops with an error naming the tile, and the renderer stays usable.
            let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                render_tile(&job, pass, origin)
            }));
            let result = match result {
                Ok(r) => r,
                Err(payload) => {
                    let message = format!(
                        "render worker panicked on the tile at ({}, {}) of pass {} (1/{}): {}",
                        origin.x,
                        origin.y,
                        pass_index + 1,
                        pass.block_px,
                        panic_message(payload.as_ref())
                    );
                    stop_with_error(shared, generation, message);
                    return;
                }
            };
            let mut st = shared.lock();
            // Checked again under the lock: a job cancelled while this tile rendered must not
            // overwrite the pixels of its successor.
            if !current() {
                return;
            }
            write_tile(&mut st, &result, pass, shown, keep);
            if st.timeline.first_tiles_written.len() == pass_index {
                st.timeline.first_tiles_written.push(Instant::now());
            }
            let n = result.layers[0].len() as u64;
            let done = rays_done.fetch_add(n, Ordering::Relaxed) + n;
            st.progress.fraction_done = ((rays_before + done) as f64 / total_rays as f64) as f32;
            drop(st);
            shared.changed.notify_all();
        };
        if pass.part == PassPart::Rest {
            // The pixels not on screen, on one worker: the other core is left to the
            // presenter and the UI, which are taking the shown part's image to the screen.
            tiles.into_iter().for_each(render_one);
        } else {
            tiles.into_iter().par_bridge().for_each(render_one);
        }
        if !current() {
            let mut st = shared.lock();
            if st.progress.generation == generation {
                st.progress.cancelled = true;
                st.report.elapsed_secs = job_start.elapsed().as_secs_f64();
            }
            drop(st);
            shared.changed.notify_all();
            return;
        }
        let rays = pass_rays(pass, w, h, shown);
        rays_before += rays;
        let mut st = shared.lock();
        st.report.passes.push(PassStats {
            pass,
            elapsed_secs: pass_start.elapsed().as_secs_f64(),
            rays,
        });
        st.progress.passes_done = pass_index + 1;
        if st.timeline.generation == generation {
            st.timeline.passes_finished.push(Instant::now());
        }
        finish_pass_blocks(&mut st, pass, keep);
        if pass.is_centre() && gbuffer.is_none() {
            let hits = std::mem::take(&mut st.gbuffer_filling);
            let replaced = st.gbuffer.replace(Arc::new(GBuffer {
                camera: settings.camera.clone(),
                width_px: w,
                height_px: h,
                hits,
            }));
            st.keep_gbuffer_as_spare(replaced);
        }
        drop(st);
        shared.changed.notify_all();
    }
    let mut st = shared.lock();
    if st.progress.generation == generation && current() {
        // Every image of the job is now the finished render of its filter.
        st.complete = Some((settings.clone(), identities.to_vec()));
        st.progress.finished = true;
        st.progress.fraction_done = 1.0;
        st.report.finished = true;
        st.report.elapsed_secs = job_start.elapsed().as_secs_f64();
    }
    drop(st);
    shared.changed.notify_all();
}

/// Stops job `generation` with `message` as its report's error: its image can no longer be
/// complete. A newer job is not touched.
fn stop_with_error(shared: &Shared, generation: u64, message: String) {
    if shared
        .generation
        .compare_exchange(
            generation,
            generation + 1,
            Ordering::SeqCst,
            Ordering::SeqCst,
        )
        .is_ok()
    {
        let mut st = shared.lock();
        if st.report.error.is_none() {
            st.report.error = Some(message);
        }
    }
}

/// Marks a finished pass's block size on every framebuffer: all its tiles are in, so every
/// aligned block of that size holds one value again.
pub(super) fn finish_pass_blocks(st: &mut State, pass: Pass, keep: &[bool]) {
    for (i, fb) in st.framebuffers.iter_mut().enumerate() {
        fb.block_px = pass.block_px;
        // A kept image's hits and statistics stay per pixel: the pass wrote none of its.
        if pass.block_px > 1 && !is_kept(keep, i) {
            fb.stats_block_px = pass.block_px;
            fb.stats_id = super::framebuffer::new_stats_id();
        }
    }
}

/// The buffers of a job's first full-resolution pass: the running sums of each filter and,
/// when the pass traces (`fills_gbuffer`), the G-buffer it fills. Spares of the right size are
/// reused as they are, without clearing: a pass at sample 0 writes every pixel of both before
/// anything reads them (`write_tile`), and a cancelled pass publishes nothing.
fn full_res_buffers(
    pixels: usize,
    filter_count: usize,
    fills_gbuffer: bool,
    mut spare_accumulated: Vec<Vec<Vec4>>,
    spare_hits: Vec<GBufferTexel>,
) -> (Vec<Vec<Vec4>>, Vec<GBufferTexel>) {
    spare_accumulated.retain(|a| a.len() == pixels);
    spare_accumulated.truncate(filter_count);
    while spare_accumulated.len() < filter_count {
        spare_accumulated.push(vec![Vec4::ZERO; pixels]);
    }
    let filling = match fills_gbuffer {
        false => Vec::new(),
        true if spare_hits.len() == pixels => spare_hits,
        true => vec![None; pixels],
    };
    (spare_accumulated, filling)
}

impl State {
    /// No job yet: these framebuffers, no buffers, no G-buffer.
    pub(super) fn new(framebuffers: Vec<Framebuffer>) -> Self {
        State {
            framebuffers,
            accumulated: Vec::new(),
            gbuffer_filling: Vec::new(),
            gbuffer: None,
            spare_accumulated: Vec::new(),
            spare_gbuffer_hits: Vec::new(),
            progress: Progress::default(),
            report: JobReport::default(),
            timeline: JobTimeline::default(),
            running_generations: Vec::new(),
            complete: None,
        }
    }

    /// Keeps buffers for the next job to overwrite: each fills its spare if that is empty (a
    /// job takes both spares when its full-resolution pass begins, so a spare is empty
    /// whenever a job has buffers to give back), and is dropped otherwise.
    pub(super) fn offer_spares(&mut self, accumulated: Vec<Vec<Vec4>>, hits: Vec<GBufferTexel>) {
        if self.spare_accumulated.is_empty() {
            self.spare_accumulated = accumulated;
        }
        if self.spare_gbuffer_hits.is_empty() {
            self.spare_gbuffer_hits = hits;
        }
    }

    /// Moves the current job's full-resolution buffers to the spares.
    pub(super) fn keep_spares(&mut self) {
        let accumulated = std::mem::take(&mut self.accumulated);
        let filling = std::mem::take(&mut self.gbuffer_filling);
        self.offer_spares(accumulated, filling);
    }

    /// Keeps a G-buffer that has been replaced or forgotten as the spare hits, if nobody else
    /// holds it (a viewer may still re-filter from its own copy of the `Arc`).
    pub(super) fn keep_gbuffer_as_spare(&mut self, gbuffer: Option<Arc<GBuffer>>) {
        if let Some(old) = gbuffer.and_then(|g| Arc::try_unwrap(g).ok()) {
            self.offer_spares(Vec::new(), old.hits);
        }
    }
}

/// Job threads of every [`Renderer`] in the process that have started and not yet returned.
static RUNNING_JOBS: AtomicUsize = AtomicUsize::new(0);
/// Job threads started in the process, ever.
static STARTED_JOBS: AtomicU64 = AtomicU64::new(0);

/// Job threads of all renderers in this process still running: a cancelled job's thread
/// ends within one tile, so after a cancel and a short wait this falls back to the jobs
/// that were not cancelled. The soak test (`scripts/soak.sh`) watches it for jobs that
/// never end.
pub fn running_jobs() -> usize {
    RUNNING_JOBS.load(Ordering::SeqCst)
}

/// Job threads started by all renderers in this process since it began.
pub fn started_jobs() -> u64 {
    STARTED_JOBS.load(Ordering::SeqCst)
}

/// Counts a job thread as running from its creation until it is dropped, however the
/// thread ends (a panic included).
pub(super) struct RunningJob;

impl RunningJob {
    pub(super) fn start() -> Self {
        RUNNING_JOBS.fetch_add(1, Ordering::SeqCst);
        STARTED_JOBS.fetch_add(1, Ordering::SeqCst);
        RunningJob
    }
}

impl Drop for RunningJob {
    fn drop(&mut self) {
        RUNNING_JOBS.fetch_sub(1, Ordering::SeqCst);
    }
}
