//! Tiles: one pass's square of pixels rendered with every filter of the job on a worker
//! ([`render_tile`]), and copied into the framebuffers under the renderer's lock
//! ([`write_tile`]).

use std::sync::Arc;

use glam::{UVec2, Vec2, Vec4};

use super::framebuffer::PixelHit;
use super::gbuffer::{GBuffer, GBufferTexel};
use super::settings::{Pass, PixelRect, RenderSettings, full_res_region_side_px};
use super::shading::{ShadedSample, shade_hit};
use super::state::State;
use crate::bvh::Bvh;
use crate::filter::{FilterStats, TextureFilter};
use crate::scene::Scene;
use crate::texture::encode_srgb8_fast;

/// An odd multiplier that spreads the seed over all 64 bits before it is combined with the
/// pixel and the sample: with the seed XORed in as it is, seeds that differ only where the
/// sample index lives (5 and 6 over samples 1 and 2) drew the same jitters in another order,
/// and so rendered the same image. Seed 0 stays 0, so the default images do not change.
const SEED_SPREAD: u64 = 0x9E37_79B9_7F4A_7C15;

/// A deterministic jitter in [0, 1)² for pixel (`x`, `y`) and sample `s` (sample 0 is the
/// centre), from a hash so that tiles can be rendered in any order and on any thread.
pub(super) fn jitter(seed: u64, x: u32, y: u32, s: u32) -> Vec2 {
    if s == 0 {
        return Vec2::splat(0.5);
    }
    let mut h = seed.wrapping_mul(SEED_SPREAD) ^ ((x as u64) << 40) ^ ((y as u64) << 20) ^ s as u64;
    // A splitmix64 sequence started at the packed pixel and sample.
    let mut next = || {
        h = h.wrapping_add(crate::fastmath::SPLITMIX_GAMMA);
        crate::fastmath::splitmix64(h)
    };
    let a = (next() >> 40) as f32 / (1u64 << 24) as f32;
    let b = (next() >> 40) as f32 / (1u64 << 24) as f32;
    Vec2::new(a, b)
}

/// The side of a pass's tiles in pixels: `tile_blocks` blocks.
pub(super) fn tile_side_px(settings: &RenderSettings, pass: Pass) -> u32 {
    settings
        .tile_blocks
        .max(1)
        .saturating_mul(pass.block_px.max(1))
}

/// One rendered tile of one pass, before it is copied into the framebuffers.
pub(super) struct TileResult {
    pub(super) origin: UVec2,
    pub(super) size: UVec2,
    /// One layer of samples per filter of the job, each one sample per block, row-major.
    pub(super) layers: Vec<Vec<ShadedSample>>,
    /// Each sample's colour as display bytes ([`encode_srgb8_fast`]), per layer, when the
    /// pass writes the samples' own colours (coarse passes and the centre pass); empty for
    /// a jittered pass, whose pixels show a running mean encoded as it is written, and for
    /// a kept filter's layer, which is not written. Encoded here, in the worker, so that the
    /// renderer's lock, which the other workers' tiles wait on, is not held for it.
    pub(super) srgb8: Vec<Vec<[u8; 4]>>,
    /// The traced centre hits, one per pixel, for the full-resolution centre pass only (the
    /// G-buffer being filled); empty otherwise.
    pub(super) centre_hits: Vec<GBufferTexel>,
}

/// What every tile of one job is rendered with, whatever its pass and place: the scene and
/// its BVH, the settings, the job's filters, the G-buffer a re-filtering job reads its hits
/// from, each filter's shown rectangle, and which filters keep their image.
#[derive(Clone, Copy)]
pub(super) struct TileJob<'a> {
    pub(super) scene: &'a Scene,
    pub(super) bvh: &'a Bvh,
    pub(super) settings: &'a RenderSettings,
    pub(super) filters: &'a [Arc<dyn TextureFilter>],
    pub(super) gbuffer: Option<&'a GBuffer>,
    pub(super) shown: &'a [PixelRect],
    pub(super) keep: &'a [bool],
}

/// Renders the tile at `origin` of `pass` with every filter of `job`. With `job.gbuffer`,
/// the full-resolution centre pass reads its hits from it instead of tracing. Filter `i`
/// renders the pixels that `pass.part` gives it with `job.shown[i]`; the others hold
/// [`not_rendered`], which `write_tile` skips by the same rule.
pub(super) fn render_tile(job: &TileJob<'_>, pass: Pass, origin: UVec2) -> TileResult {
    let TileJob {
        scene,
        bvh,
        settings,
        filters,
        gbuffer,
        shown,
        keep,
    } = *job;
    let side_px = tile_side_px(settings, pass);
    let size = UVec2::new(
        side_px.min(settings.width_px - origin.x),
        side_px.min(settings.height_px - origin.y),
    );
    let b = pass.block_px;
    let blocks = UVec2::new(size.x.div_ceil(b), size.y.div_ceil(b));
    let count = (blocks.x * blocks.y) as usize;
    let mut layers: Vec<Vec<ShadedSample>> =
        filters.iter().map(|_| Vec::with_capacity(count)).collect();
    let centre_pass = pass.is_centre_ray();
    // A re-filtering job reads its centre pass and its coarse preview from the G-buffer;
    // jittered samples are always traced.
    let gbuffer = gbuffer.filter(|_| pass.sample_index == 0);
    let mut centre_hits = Vec::with_capacity(if centre_pass && gbuffer.is_none() {
        count
    } else {
        0
    });
    let rays = settings.camera.rays(settings.width_px, settings.height_px);
    for by in 0..blocks.y {
        for bx in 0..blocks.x {
            let x = origin.x + bx * b;
            let y = origin.y + by * b;
            let region = Vec2::new(x as f32, y as f32);
            let offset = if b == 1 {
                jitter(settings.seed, x, y, pass.sample_index)
            } else {
                Vec2::splat(b as f32 * 0.5)
            };
            let mut sample_px = region + offset;
            let (ray, hit) = match gbuffer {
                Some(g) => {
                    // The pixel nearest the block's centre (the pixel itself at full
                    // resolution), with the centre ray its hit was traced along. A preview
                    // block filters that pixel's own footprint, not the block's: it shows
                    // the value the full pass will give that pixel, at 1/b² of its cost
                    // whatever the filter (a block's footprint at a fixed fine k covers b²
                    // times the cells, and took a k switch's preview from 6 to 60–90 ms).
                    let px = (x + b / 2).min(settings.width_px - 1);
                    let py = (y + b / 2).min(settings.height_px - 1);
                    sample_px = Vec2::new(px as f32 + 0.5, py as f32 + 0.5);
                    let ray = rays.ray(sample_px.x, sample_px.y);
                    (ray, g.hits[py as usize * g.width_px as usize + px as usize])
                }
                None => {
                    let ray = rays.ray(sample_px.x, sample_px.y);
                    (ray, bvh.closest_hit(scene, &ray))
                }
            };
            if centre_pass && gbuffer.is_none() {
                centre_hits.push(hit);
            }
            // At full resolution the footprint is centred on the ray; with n samples per
            // pixel each stands for 1/n of the pixel, so its region is 1/√n pixels wide.
            let (region_origin, region_side) = if b == 1 || gbuffer.is_some() {
                let side = full_res_region_side_px(settings.samples_per_pixel);
                (sample_px - Vec2::splat(side * 0.5), side)
            } else {
                (region, b as f32)
            };
            for (i, ((layer, filter), &shown)) in
                layers.iter_mut().zip(filters).zip(shown).enumerate()
            {
                if is_kept(keep, i) || !pass.part.renders(shown, x, y) {
                    layer.push(not_rendered());
                    continue;
                }
                layer.push(shade_hit(
                    scene,
                    bvh,
                    settings,
                    filter.as_ref(),
                    &rays,
                    ray,
                    hit.as_ref(),
                    region_origin,
                    region_side,
                ));
            }
        }
    }
    let srgb8 = if pass.block_px > 1 || pass.sample_index == 0 {
        (layers.iter().enumerate())
            .map(|(i, layer)| match is_kept(keep, i) {
                true => Vec::new(),
                false => layer.iter().map(|s| encode_srgb8_fast(s.color)).collect(),
            })
            .collect()
    } else {
        Vec::new()
    };
    TileResult {
        origin,
        size,
        layers,
        srgb8,
        centre_hits,
    }
}

/// What a layer of a [`PassPart::Shown`] or [`PassPart::Rest`] tile holds for a pixel that
/// part does not render for that filter (never written to a framebuffer).
pub(super) fn not_rendered() -> ShadedSample {
    ShadedSample {
        color: Vec4::ZERO,
        hit: PixelHit::MISS,
        stats: FilterStats::default(),
    }
}

/// Whether filter `i` of a job keeps its image (`keep` may be shorter than the filters:
/// the rest are rendered).
pub(super) fn is_kept(keep: &[bool], i: usize) -> bool {
    keep.get(i).copied().unwrap_or(false)
}

pub(super) fn write_tile(
    st: &mut State,
    tile: &TileResult,
    pass: Pass,
    shown: &[PixelRect],
    keep: &[bool],
) {
    let State {
        framebuffers,
        accumulated,
        gbuffer_filling,
        ..
    } = st;
    let width = framebuffers[0].width_px as usize;
    let b = pass.block_px as usize;
    let tile_w = tile.size.x as usize;
    let blocks_x = tile_w.div_ceil(b);
    if !tile.centre_hits.is_empty() {
        for y in 0..tile.size.y as usize {
            let row = (tile.origin.y as usize + y) * width + tile.origin.x as usize;
            gbuffer_filling[row..row + tile_w]
                .copy_from_slice(&tile.centre_hits[y * tile_w..(y + 1) * tile_w]);
        }
    }
    // Not zipped with `accumulated`: a job's coarse passes run before its first
    // full-resolution pass sets those sums up, and a zip with the empty list wrote none of
    // their tiles (the viewer showed the previous image at block resolution instead).
    for (filter, ((fb, layer), &shown)) in framebuffers
        .iter_mut()
        .zip(&tile.layers)
        .zip(shown)
        .enumerate()
    {
        // This runs under the framebuffer lock, so it works row by row with slice fills: a
        // pixel-by-pixel copy of a 1/8 pass into a 1280×720 image took most of the pass's
        // time. A kept image is not written, but its version moves with the others'.
        let kept = is_kept(keep, filter);
        for y in (0..tile.size.y as usize).filter(|_| !kept) {
            let row = (tile.origin.y as usize + y) * width + tile.origin.x as usize;
            let first_sample = (y / b) * blocks_x;
            if b == 1 {
                let accumulated = &mut accumulated[filter];
                let samples = &layer[first_sample..first_sample + tile_w];
                let range = row..row + tile_w;
                if pass.sample_index == 0 {
                    let encoded = &tile.srgb8[filter][first_sample..first_sample + tile_w];
                    // A part of a split centre pass writes only the pixels it rendered for
                    // this filter (the same rule as `render_tile`; a whole pass writes all).
                    let y_px = tile.origin.y + y as u32;
                    for (((i, s), &e), x_px) in range.zip(samples).zip(encoded).zip(tile.origin.x..)
                    {
                        if !pass.part.renders(shown, x_px, y_px) {
                            continue;
                        }
                        accumulated[i] = s.color;
                        fb.color[i] = s.color;
                        fb.srgb8[i] = e;
                        // Hits and stats describe the pixel-centre sample, which the
                        // inspector reproduces; jittered samples only refine the colour.
                        fb.hits[i] = s.hit;
                        fb.stats[i] = s.stats;
                    }
                } else {
                    let inv_n = 1.0 / (pass.sample_index as f32 + 1.0);
                    for (i, s) in range.zip(samples) {
                        accumulated[i] += s.color;
                        fb.color[i] = accumulated[i] * inv_n;
                        fb.srgb8[i] = encode_srgb8_fast(fb.color[i]);
                    }
                }
            } else {
                let encoded = &tile.srgb8[filter][first_sample..first_sample + blocks_x];
                for (bx, (s, &e)) in layer[first_sample..first_sample + blocks_x]
                    .iter()
                    .zip(encoded)
                    .enumerate()
                {
                    let range = row + bx * b..row + ((bx + 1) * b).min(tile_w);
                    fb.color[range.clone()].fill(s.color);
                    fb.srgb8[range.clone()].fill(e);
                    // The hit and statistics once per block, at its top-left pixel
                    // (`Framebuffer::stats_block_px`).
                    if y % b == 0 {
                        fb.hits[range.start] = s.hit;
                        fb.stats[range.start] = s.stats;
                    }
                }
            }
        }
        fb.version += 1;
        // A kept image did not change: a viewer need not copy or encode its rows again, nor
        // recompute its statistics' means.
        if !kept {
            // Coarse passes and the pixel-centre pass wrote hits and statistics.
            if b > 1 || pass.sample_index == 0 {
                fb.stats_id = super::framebuffer::new_stats_id();
            }
            let rows = tile.origin.y as usize..(tile.origin.y + tile.size.y) as usize;
            fb.row_versions[rows].fill(fb.version);
        }
        // A finer tile breaks the coarser blocks; a pass that finishes makes its own block
        // size hold everywhere again (`run_job`).
        fb.block_px = fb.block_px.min(pass.block_px);
    }
}
