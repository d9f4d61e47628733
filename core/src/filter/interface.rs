//! The interface between the renderer and the texture filters: what a filter is asked
//! ([`SampleRequest`]: the hit, its uv, the region of the image it stands for) and what it
//! answers ([`FilterSample`]: the colour and the [`FilterStats`] the heat maps show).

use glam::{DVec2, Vec2, Vec3, Vec4};

use crate::bvh::Bvh;
use crate::camera::{Ray, RayGenerator};
use crate::footprint::Footprint;
use crate::scene::{Hit, Scene, TextureBinding};
use crate::texture::Texture;
/// Per-pixel statistics reported by a texture filter: the level, fragments and cells of a
/// footprint filter, the texels read by a point filter (no level, no fragments), and none
/// for misses and untextured hits. The constructors below are the shapes filters report.
///
/// As JSON (`footprint inspect`'s `stats`) the level is the key `k`, 0 where there is none,
/// as it has always been written (the private `FilterStatsRecord`).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(into = "FilterStatsRecord", from = "FilterStatsRecord")]
pub struct FilterStats {
    /// The pyramid level (k) the filter integrated on, fractional for the mip filters and
    /// for the Gaussian kernel's weighted squares; `None` for a filter that reads no level
    /// (a lookup of the texture itself: `nearest`, `bilinear`, the `reference`), an
    /// untextured hit or a miss.
    pub level: Option<f32>,
    /// How many axis-aligned fragments the footprint was cut into.
    pub fragments: u32,
    /// How many texels or pyramid cells were read.
    pub cells_read: u32,
    /// Of those, the pyramid cells read on each level. Filters that read the texture itself
    /// rather than its pyramid (`nearest`, `bilinear`, the `reference` samples) leave it
    /// empty; for the others it sums to `cells_read` (unless a count saturated).
    pub cells_by_level: LevelCells,
}

impl FilterStats {
    /// The statistics of a lookup of the texture itself rather than of its pyramid (the
    /// point filters, the reference's bilinear samples): no level, no fragments, `cells_read`
    /// texels and no pyramid cells.
    pub fn texels(cells_read: u64) -> Self {
        Self {
            level: None,
            fragments: 0,
            cells_read: saturate_u32(cells_read),
            cells_by_level: LevelCells::default(),
        }
    }

    /// The statistics of `cells` pyramid cells read on `level` alone, without fragments: a
    /// point lookup on a level, or a closed form counted in pieces on the level it used.
    pub fn on_level(level: u32, cells: u64) -> Self {
        Self {
            level: Some(level as f32),
            fragments: 0,
            cells_read: saturate_u32(cells),
            cells_by_level: LevelCells::single(level, cells),
        }
    }

    /// The statistics of an integration on level `k` (fractional for the mip filters) over
    /// `fragments` pieces that read `cells_read` cells, `cells_by_level` of them per level;
    /// the counts saturate at `u32::MAX`.
    pub fn integrated(k: f32, fragments: u64, cells_read: u64, cells_by_level: LevelCells) -> Self {
        Self {
            level: Some(k),
            fragments: saturate_u32(fragments),
            cells_read: saturate_u32(cells_read),
            cells_by_level,
        }
    }

    /// The pyramid level whose cells the filter read: [`FilterStats::level`], and `None`
    /// also for a filter that integrated on a level yet counted no pyramid cell there. What
    /// the k heat map and the frame's mean k show.
    pub fn level_read(&self) -> Option<f32> {
        self.level.filter(|_| self.cells_by_level.total() > 0)
    }

    /// Adds `part`, one of several pieces of one pixel weighted `weight` in its kernel (the
    /// Gaussian kernel's squares): the level weighted, the counts summed.
    pub fn add_weighted(&mut self, part: &FilterStats, weight: f32) {
        self.level = match (self.level, part.level) {
            (None, None) => None,
            (sum, level) => Some(sum.unwrap_or(0.0) + level.unwrap_or(0.0) * weight),
        };
        self.fragments += part.fragments;
        self.cells_read += part.cells_read;
        self.cells_by_level.merge(&part.cells_by_level);
    }
}

/// [`FilterStats`] as it is written and read: the level as `k`, 0 for none (the JSON that
/// `footprint inspect` documents). Read back, `k` is a level unless it is 0 with no pyramid
/// cell counted (the statistics of a lookup of the texture itself).
#[derive(Clone, Copy, serde::Serialize, serde::Deserialize)]
struct FilterStatsRecord {
    k: f32,
    fragments: u32,
    cells_read: u32,
    cells_by_level: LevelCells,
}

impl From<FilterStats> for FilterStatsRecord {
    fn from(s: FilterStats) -> Self {
        Self {
            k: s.level.unwrap_or(0.0),
            fragments: s.fragments,
            cells_read: s.cells_read,
            cells_by_level: s.cells_by_level,
        }
    }
}

impl From<FilterStatsRecord> for FilterStats {
    fn from(r: FilterStatsRecord) -> Self {
        let no_level = r.k == 0.0 && r.cells_by_level.total() == 0;
        Self {
            level: (!no_level).then_some(r.k),
            fragments: r.fragments,
            cells_read: r.cells_read,
            cells_by_level: r.cells_by_level,
        }
    }
}

/// `x` as a `u32`, `u32::MAX` if it does not fit.
fn saturate_u32(x: u64) -> u32 {
    x.min(u32::MAX as u64) as u32
}

/// How many levels a [`LevelCells`] holds: 0 (the 1 × 1 root) to
/// [`crate::texture::pyramid::MAX_LEVEL`].
pub const LEVEL_SLOTS: usize = crate::texture::pyramid::MAX_LEVEL as usize + 1;

/// Cells read per pyramid level for one pixel (index = level), each count saturating at
/// `u16::MAX` so a pixel's statistics stay small (28 bytes) in a full-HD framebuffer.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct LevelCells(pub [u16; LEVEL_SLOTS]);

impl LevelCells {
    /// `count` cells on `level`, none elsewhere.
    pub fn single(level: u32, count: u64) -> Self {
        let mut c = Self::default();
        c.add(level, count);
        c
    }

    /// Adds `count` cells on `level` (levels beyond the last slot count on the last).
    #[inline]
    pub fn add(&mut self, level: u32, count: u64) {
        let slot = &mut self.0[(level as usize).min(LEVEL_SLOTS - 1)];
        *slot = slot.saturating_add(count.min(u16::MAX as u64) as u16);
    }

    /// Adds another pixel's (or square's) counts.
    pub fn merge(&mut self, other: &LevelCells) {
        for (a, b) in self.0.iter_mut().zip(other.0) {
            *a = a.saturating_add(b);
        }
    }

    /// The cells read on `level` (0 beyond the last slot).
    pub fn on(&self, level: u32) -> u16 {
        self.0.get(level as usize).copied().unwrap_or(0)
    }

    /// Σ over levels.
    pub fn total(&self) -> u64 {
        self.0.iter().map(|&c| c as u64).sum()
    }
}

/// Everything a texture filter reads to compute one texture value for one ray hit, and
/// nothing more (every field is read by some filter).
///
/// The point filters use only `texture`, `uv` and the binding's wrap modes; footprint filters also use
/// the pixel's corner rays ([`SampleRequest::corner_rays`]) and the hit triangle's positions
/// and uvs ([`SampleRequest::triangle_positions`], [`SampleRequest::triangle_uvs`]) to
/// project the pixel footprint into uv space.
pub struct SampleRequest<'a> {
    /// The scene being rendered.
    pub scene: &'a Scene,
    /// Its BVH, for filters that trace rays of their own (the `reference` filter's
    /// sub-pixel samples).
    pub bvh: &'a Bvh,
    /// The camera's ray generator for this image size.
    pub rays: RayGenerator,
    /// The hit being shaded.
    pub hit: &'a Hit,
    /// The ray that produced the hit.
    pub ray: Ray,
    /// Its base-colour texture binding (uv set, wrap modes, transform).
    pub binding: &'a TextureBinding,
    /// The texture itself.
    pub texture: &'a Texture,
    /// The uv at the hit, transformed by the binding's KHR_texture_transform.
    pub uv: DVec2,
    /// The top-left corner of the region this sample stands for, in continuous pixel
    /// coordinates (jittered passes shift it by the jitter).
    pub region_origin_px: Vec2,
    /// The side of the square region the footprint covers, in pixels: the block size in
    /// coarse passes, one pixel for a single full-resolution sample, and the sub-pixel size
    /// 1/√n when n samples per pixel are averaged (each jittered sample stands for 1/n of
    /// the pixel, so a whole-pixel footprint per sample would blur by the jitter).
    pub region_side_px: f32,
}

impl SampleRequest<'_> {
    /// The rays through the region's four corners (top-left, top-right, bottom-right,
    /// bottom-left); in coarse passes the region is the whole block, so the footprint covers
    /// what the block shows.
    pub fn corner_rays(&self) -> [Ray; 4] {
        self.rays
            .square_corners(self.region_origin_px, self.region_side_px)
    }

    /// World-space corners of the hit triangle.
    pub fn triangle_positions(&self) -> [Vec3; 3] {
        self.scene.meshes[self.hit.triangle.mesh as usize]
            .triangle_positions(self.hit.triangle.triangle)
    }

    /// The hit triangle's corner uvs in the binding's uv set, transformed by its
    /// KHR_texture_transform, in f64 (the same space as [`SampleRequest::uv`]).
    pub fn triangle_uvs(&self) -> [DVec2; 3] {
        let mesh = &self.scene.meshes[self.hit.triangle.mesh as usize];
        mesh.triangle_uvs(self.hit.triangle.triangle, self.binding.tex_coord)
            .map(|uv| self.binding.transform.apply(uv.as_dvec2()))
    }
}

/// A filter's answer: the texture value (linear premultiplied) and its statistics.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FilterSample {
    /// Filtered texture colour, linear premultiplied RGBA.
    pub color: Vec4,
    /// Statistics for the heat maps.
    pub stats: FilterStats,
}

impl FilterSample {
    /// A lookup of the texture itself (nearest or bilinear) that read `cells` texels: no
    /// level, no fragments, no pyramid cells.
    pub fn point(color: Vec4, cells: u32) -> Self {
        Self {
            color,
            stats: FilterStats::texels(cells as u64),
        }
    }
}

/// How a texture is filtered at a hit. Implementations must be deterministic (the renderer
/// promises the same image for the same seed) and cheap to share across threads.
pub trait TextureFilter: Send + Sync {
    /// A short name for messages and stats.
    fn name(&self) -> &str;

    /// Filters `request.texture` for one hit.
    fn sample(&self, request: &SampleRequest<'_>) -> FilterSample;

    /// What decides this filter's samples, as text: two filters with the same identity give
    /// the same sample for every request on the same scene. A renderer keeps the finished
    /// image of a filter whose identity and render settings are unchanged instead of
    /// filtering it again (a k switch need not redo bilinear, nor a change of filter B the
    /// quadtree on side A). `None`, the default: unknown, never kept.
    fn identity(&self) -> Option<String> {
        None
    }

    /// The filter's batch side, for a filter that answers a pass's samples only after it
    /// has seen all of them (`gpu`: one dispatch per texture, not one per pixel). `None`,
    /// the default: every sample is answered on its own.
    fn batch(&self) -> Option<&dyn BatchFilter> {
        None
    }
}

/// A filter that computes a whole pass at once. Before a pass the renderer shades every
/// sample of the pass with a recording stand-in that hands each request to
/// [`BatchFilter::record`], then calls [`BatchFilter::run`]; the pass itself then calls
/// [`TextureFilter::sample`] with the same requests, which reads the batch's answers (and
/// must still answer a request it did not record, the same way, if more slowly).
pub trait BatchFilter: Send + Sync {
    /// Notes one request of the coming pass (called from several threads).
    fn record(&self, request: &SampleRequest<'_>);

    /// Computes every recorded request; an error stops the job with its message.
    fn run(&self) -> Result<(), String>;
}

/// The footprint of a render request: the pixel's (or block's) corner rays on the hit
/// triangle's plane.
pub fn request_footprint(r: &SampleRequest<'_>) -> Footprint {
    Footprint::project(
        &r.corner_rays(),
        &r.ray,
        r.region_side_px as f64,
        r.triangle_positions(),
        r.triangle_uvs(),
        r.uv,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The JSON keeps the key `k`, 0 for a filter that reads no level, and reads back the
    /// statistics it was written from.
    #[test]
    fn the_level_is_written_as_k_and_none_as_zero() {
        let texels = FilterStats::texels(4);
        let on_level = FilterStats::integrated(2.5, 3, 7, LevelCells::single(2, 7));
        let root = FilterStats::on_level(0, 1);
        let json = |s: &FilterStats| serde_json::to_string(s).unwrap();
        assert_eq!(
            json(&texels),
            format!(
                r#"{{"k":0.0,"fragments":0,"cells_read":4,"cells_by_level":{}}}"#,
                serde_json::to_string(&LevelCells::default()).unwrap()
            )
        );
        assert!(json(&on_level).starts_with(r#"{"k":2.5,"fragments":3,"cells_read":7,"#));
        for s in [texels, on_level, root, FilterStats::default()] {
            let back: FilterStats = serde_json::from_str(&json(&s)).unwrap();
            assert_eq!(back, s, "{}", json(&s));
        }
        assert_eq!((texels.level, root.level), (None, Some(0.0)));
    }
}
