//! The image a render job fills: colours, the hit of every pixel's centre ray and the
//! filter's statistics per pixel, and the sRGB encodings for display and export.

use glam::{Vec2, Vec4};

use crate::filter::FilterStats;
/// The mesh index stored in [`PixelHit`] for a pixel whose ray hit nothing.
pub const NO_HIT: u32 = u32::MAX;

/// What a pixel's (centre) ray hit: the data the viewer's inspector and heat maps need.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PixelHit {
    /// Index into [`crate::scene::Scene::meshes`], or [`NO_HIT`].
    pub mesh: u32,
    /// Triangle index within the mesh (meaningless when `mesh` is [`NO_HIT`]).
    pub triangle: u32,
    /// Barycentric weights of the triangle's second and third corner.
    pub barycentric: Vec2,
    /// The base-colour texture coordinate looked up (after KHR_texture_transform), or zero for
    /// untextured materials.
    pub uv: Vec2,
    /// Ray parameter of the hit (distance along the unnormalised camera ray).
    pub t: f32,
}

impl PixelHit {
    /// A pixel that saw only background.
    pub const MISS: Self = Self {
        mesh: NO_HIT,
        triangle: 0,
        barycentric: Vec2::ZERO,
        uv: Vec2::ZERO,
        t: f32::INFINITY,
    };

    /// Whether the ray hit geometry.
    pub fn is_hit(&self) -> bool {
        self.mesh != NO_HIT
    }
}
/// One image with its per-pixel hit data and filter statistics, row-major from the top.
#[derive(Clone, Debug)]
pub struct Framebuffer {
    // The render jobs write these directly (a tile at a time, under their lock).
    pub(super) width_px: u32,
    pub(super) height_px: u32,
    /// Increases every time pixels change, so a viewer can upload only when it moved.
    pub(super) version: u64,
    /// Linear-light premultiplied RGBA.
    pub(super) color: Vec<Vec4>,
    /// `color` as straight-alpha sRGB bytes ([`crate::texture::encode_srgb8_fast`]),
    /// written with it, tile by tile: a viewer then copies a quarter of the bytes and encodes
    /// nothing once a pass ends (the encode of a re-filter's ~1 M pixels after its last tile
    /// was 20-40 ms of what its shown image waited for).
    pub(super) srgb8: Vec<[u8; 4]>,
    pub(super) hits: Vec<PixelHit>,
    pub(super) stats: Vec<FilterStats>,
    /// The version at which each row last changed, so that a viewer re-encodes and uploads
    /// only the rows a tile wrote since its last look.
    pub(super) row_versions: Vec<u64>,
    /// Every aligned square of this many pixels holds one colour (the image is that of a
    /// finished coarse pass): a viewer may show it at 1/`block_px` of the size.
    pub(super) block_px: u32,
    /// The hits and statistics are stored per pixel only at the top-left pixel of each
    /// aligned square of this many pixels (a coarse pass writes its blocks' colours per
    /// pixel but their hits and statistics once per block: 84 bytes a pixel were ~10 ms per
    /// coarse pass and filter at 1280 × 720). [`Framebuffer::hit`] and
    /// [`Framebuffer::stat`] look there; a job's first full-resolution pass expands them
    /// back to every pixel before its first tile ([`Framebuffer::expand_stat_blocks`]).
    pub(super) stats_block_px: u32,
    /// Changes whenever the hits or statistics may have changed ([`Framebuffer::stats_id`]).
    pub(super) stats_id: u64,
}

/// A new value for [`Framebuffer::stats_id`], never given before in this process.
pub(super) fn new_stats_id() -> u64 {
    static NEXT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);
    NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
}

impl Framebuffer {
    /// A framebuffer filled with `background`.
    pub fn new(width_px: u32, height_px: u32, background: Vec4) -> Self {
        let n = width_px as usize * height_px as usize;
        Self {
            width_px,
            height_px,
            version: 0,
            color: vec![background; n],
            srgb8: vec![crate::texture::encode_srgb8_fast(background); n],
            hits: vec![PixelHit::MISS; n],
            stats: vec![FilterStats::default(); n],
            row_versions: vec![0; height_px as usize],
            block_px: 1,
            stats_block_px: 1,
            stats_id: new_stats_id(),
        }
    }

    /// An id of the hits and statistics as they are: it changes whenever a tile writes them
    /// (a coarse pass or a job's pixel-centre pass; jittered passes refine only the colour)
    /// or their layout changes, and is never reused, so two reads with the same id (of any
    /// framebuffers) saw the same hits and statistics. A viewer keeps per-frame means
    /// ([`crate::metrics::frame_stat_means`], a pass over every pixel) while it stays.
    pub fn stats_id(&self) -> u64 {
        self.stats_id
    }

    /// The side of the aligned squares of pixels that each hold one colour: the block size of
    /// the finished coarse pass the image shows, 1 once any full-resolution tile is in.
    /// [`Framebuffer::block_colors`] gives the image at that resolution.
    pub fn block_px(&self) -> u32 {
        self.block_px
    }

    /// The side of the aligned squares whose top-left pixel holds the hit and statistics of
    /// every pixel of the square: a finished coarse pass's block size until the job's
    /// full-resolution pass begins, else 1 (then [`Framebuffer::hits`] and
    /// [`Framebuffer::stats`] hold every pixel's own).
    pub fn stats_block_px(&self) -> u32 {
        self.stats_block_px
    }

    /// Copies each block's hit and statistics (at its top-left pixel) to every pixel of the
    /// block, so that they are stored per pixel again; nothing when they are.
    pub(super) fn expand_stat_blocks(&mut self) {
        let b = self.stats_block_px.max(1) as usize;
        self.stats_block_px = 1;
        if b == 1 {
            return;
        }
        self.stats_id = new_stats_id();
        // Row by row with slice fills and copies: the expansion runs under the renderer's
        // lock, over 68 bytes a pixel.
        let (w, h) = (self.width_px as usize, self.height_px as usize);
        for top in (0..h).step_by(b) {
            let row = top * w..(top + 1) * w;
            for x in (0..w).step_by(b) {
                let block = row.start + x..row.start + (x + b).min(w);
                let (hit, stats) = (self.hits[block.start], self.stats[block.start]);
                self.hits[block.clone()].fill(hit);
                self.stats[block].fill(stats);
            }
            for y in top + 1..(top + b).min(h) {
                self.hits.copy_within(row.clone(), y * w);
                self.stats.copy_within(row.clone(), y * w);
            }
        }
    }

    /// Every pixel's hit and statistics, row-major from the top (each block's own while
    /// they are stored per block, see [`Framebuffer::stats_block_px`]).
    pub fn pixel_hits_and_stats(&self) -> impl Iterator<Item = (&PixelHit, &FilterStats)> + '_ {
        // A division per row, and per pixel only while stored per block: the heat map runs
        // this over every pixel on the UI thread.
        let b = self.stats_block_px.max(1) as usize;
        let w = self.width_px as usize;
        (0..self.height_px as usize).flat_map(move |y| {
            let row = y / b * b * w;
            let (hits, stats) = (&self.hits[row..row + w], &self.stats[row..row + w]);
            (0..w).map(move |x| {
                let i = if b == 1 { x } else { x / b * b };
                (&hits[i], &stats[i])
            })
        })
    }

    #[inline]
    fn stat_index(&self, x: u32, y: u32, b: u32) -> usize {
        self.index(x / b * b, y / b * b)
    }

    /// The rows changed after `version` (written by a tile at a later version), as one range
    /// from the first to the last such row; `None` when none did. A job that keeps this image
    /// (its filter and settings unchanged) writes no rows of it, though its version moves.
    pub fn rows_changed_since(&self, version: u64) -> Option<std::ops::Range<u32>> {
        let first = self.row_versions.iter().position(|&v| v > version)?;
        let last = self.row_versions.iter().rposition(|&v| v > version)?;
        Some(first as u32..last as u32 + 1)
    }

    /// The colours of one pixel per [`Framebuffer::block_px`] square (its top-left one), row
    /// by row: ⌈width / block⌉ × ⌈height / block⌉ values, the whole image when the block is
    /// one pixel. A viewer shows a coarse pass from this at a fraction of the bytes.
    pub fn block_colors(&self) -> (u32, u32, Vec<Vec4>) {
        self.one_per_block(&self.color)
    }

    /// The sRGB bytes of one pixel per [`Framebuffer::block_px`] square, as
    /// [`Framebuffer::block_colors`] gives their colours.
    pub fn block_srgb8(&self) -> (u32, u32, Vec<[u8; 4]>) {
        self.one_per_block(&self.srgb8)
    }

    /// The top-left value of each [`Framebuffer::block_px`] square of a per-pixel layer.
    fn one_per_block<T: Copy>(&self, layer: &[T]) -> (u32, u32, Vec<T>) {
        let b = self.block_px.max(1);
        if b == 1 {
            return (self.width_px, self.height_px, layer.to_vec());
        }
        let (w, h) = (self.width_px.div_ceil(b), self.height_px.div_ceil(b));
        let mut out = Vec::with_capacity(w as usize * h as usize);
        for by in 0..h {
            let row = (by * b) as usize * self.width_px as usize;
            out.extend((0..w).map(|bx| layer[row + (bx * b) as usize]));
        }
        (w, h, out)
    }

    /// The hits and statistics, writable: for tests of what is computed from them.
    #[doc(hidden)]
    pub fn pixels_mut_for_tests(&mut self) -> (&mut [PixelHit], &mut [FilterStats]) {
        (&mut self.hits, &mut self.stats)
    }

    /// Width in pixels.
    pub fn width_px(&self) -> u32 {
        self.width_px
    }

    /// Height in pixels.
    pub fn height_px(&self) -> u32 {
        self.height_px
    }

    /// The change counter (see [`crate::render::Renderer::framebuffer_if_newer`]).
    pub fn version(&self) -> u64 {
        self.version
    }

    /// All colours, linear premultiplied, row-major from the top.
    pub fn colors(&self) -> &[Vec4] {
        &self.color
    }

    /// All colours as straight-alpha sRGB RGBA bytes, row-major from the top: always
    /// [`crate::texture::encode_srgb8_fast`] of [`Framebuffer::colors`] (the same codes as
    /// [`crate::texture::encode_srgb8`]), kept up to date as tiles are written.
    pub fn srgb8(&self) -> &[[u8; 4]] {
        &self.srgb8
    }

    /// All pixel hits as stored, row-major from the top: every pixel's own when
    /// [`Framebuffer::stats_block_px`] is 1, else only the blocks' top-left pixels hold one
    /// ([`Framebuffer::pixel_hits_and_stats`] resolves that).
    pub fn hits(&self) -> &[PixelHit] {
        &self.hits
    }

    /// All filter statistics as stored, row-major from the top (per block like
    /// [`Framebuffer::hits`]).
    pub fn stats(&self) -> &[FilterStats] {
        &self.stats
    }

    #[inline]
    fn index(&self, x: u32, y: u32) -> usize {
        y as usize * self.width_px as usize + x as usize
    }

    /// The colour of pixel (`x`, `y`).
    pub fn color(&self, x: u32, y: u32) -> Vec4 {
        self.color[self.index(x, y)]
    }

    /// The hit of pixel (`x`, `y`) (its block's, while they are stored per block).
    pub fn hit(&self, x: u32, y: u32) -> PixelHit {
        self.hits[self.stat_index(x, y, self.stats_block_px.max(1))]
    }

    /// The filter statistics of pixel (`x`, `y`) (its block's, while they are stored per
    /// block).
    pub fn stat(&self, x: u32, y: u32) -> FilterStats {
        self.stats[self.stat_index(x, y, self.stats_block_px.max(1))]
    }

    /// The image as straight-alpha sRGB bytes (for PNG export and display): the stored
    /// [`Framebuffer::srgb8`], which equal [`crate::texture::encode_srgb8`] of every colour
    /// (a `powf` per channel was 7 % of a 1280 × 720 bilinear `footprint render`).
    pub fn to_srgb8(&self) -> image::RgbaImage {
        let bytes = self.srgb8.as_flattened().to_vec();
        image::RgbaImage::from_raw(self.width_px, self.height_px, bytes)
            .expect("the buffer holds width × height RGBA pixels by construction")
    }
}
