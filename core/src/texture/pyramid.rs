//! The full quadtree (pyramid) of a texture: one allocation, levels stored coarse to fine,
//! each level contiguous and row-major.
//!
//! Level 0 is one cell (the whole texture), level λ has 2^λ × 2^λ cells of side 2^-λ in unit
//! texture coordinates, and level N holds the texels. Every parent is the exact mean of its
//! four children, so colour × area of a cell equals the sum over its children; this is what
//! lets the integrator read a whole region through one coarse cell.
//!
//! Colours are linear light with **premultiplied alpha**: a parent's alpha is the mean alpha
//! of its children and its colour the mean of their premultiplied colours, which is what
//! compositing a filtered texel needs (straight-alpha averaging would let the colour of
//! transparent texels bleed into the result).
//!
//! Images that are not 2^N × 2^N are mapped onto the 2^N grid by area-exact resampling: each
//! new texel is the box average of the source over its area, so there is no padding and no
//! seam, and the mean of level 0 equals the mean of the image.

use glam::{DVec4, Vec4};
use rayon::prelude::*;

use crate::texture::{Texels, Texture};
// The level arithmetic lives below the texture (whose budget check needs it) and is part of
// the pyramid's interface.
pub use crate::texture::levels::{MAX_LEVEL, finest_level_for, level_offset};

/// A level is "mostly flat" when at least this share of its cells are flat
/// ([`Pyramid::is_flat`]): the automatic k then tries the coarsest such level first
/// ([`Pyramid::coarsest_mostly_flat_level`]). A try succeeds only if every boundary cell
/// of the footprint is flat, so with ~15 boundary cells a share of 0.9 succeeds about one
/// time in five, 0.99 six times in seven; a failed try costs a walk on the coarser level.
pub const MOSTLY_FLAT_SHARE: f64 = 0.9;

/// A full quadtree of premultiplied linear RGBA cells.
#[derive(Clone, Debug)]
pub struct Pyramid {
    finest_level: u32,
    cells: Vec<Vec4>,
    /// Per cell of levels 0 … N−1 (laid out as `cells`), whether every texel under it has
    /// the same colour ([`Pyramid::is_flat`]).
    flat: Vec<bool>,
    /// The coarsest level whose share of flat cells is at least [`MOSTLY_FLAT_SHARE`] (N
    /// when none is).
    coarsest_mostly_flat: u32,
    source_width_px: u32,
    source_height_px: u32,
}

impl Pyramid {
    /// Builds the pyramid of a texture: area-exact resampling onto 2^N × 2^N, then each
    /// coarser level as the mean of four children.
    pub fn build(texture: &Texture) -> Self {
        let n = finest_level_for(texture.width_px(), texture.height_px());
        let side = 1u32 << n;
        // One allocation for all levels; the finest level is written in place (no copy of
        // a 256 MB base level through a temporary).
        let mut cells = vec![Vec4::ZERO; level_offset(n + 1)];
        resample_area_exact_into(
            texture.texels(),
            texture.width_px(),
            texture.height_px(),
            side,
            &mut cells[level_offset(n)..],
        );
        Self::from_cells(n, cells, texture.width_px(), texture.height_px())
    }

    /// Builds a pyramid whose finest level `n` is given directly (2^n × 2^n texels).
    ///
    /// # Panics
    /// If `finest.len() != 4^n` or `n > MAX_LEVEL`; callers own that invariant.
    pub fn from_finest_level(n: u32, finest: Vec<Vec4>) -> Self {
        let side = 1u32 << n;
        Self::from_finest(n, finest, side, side)
    }

    fn from_finest(n: u32, finest: Vec<Vec4>, source_width_px: u32, source_height_px: u32) -> Self {
        assert!(n <= MAX_LEVEL, "pyramid level {n} exceeds {MAX_LEVEL}");
        assert_eq!(
            finest.len(),
            1usize << (2 * n),
            "finest level has the wrong size"
        );
        let mut cells = Vec::with_capacity(level_offset(n + 1));
        cells.resize(level_offset(n), Vec4::ZERO);
        cells.extend_from_slice(&finest);
        Self::from_cells(n, cells, source_width_px, source_height_px)
    }

    /// Fills levels N−1 … 0 of `cells` (whose finest level is already written) as the means
    /// of their children.
    fn from_cells(
        n: u32,
        mut cells: Vec<Vec4>,
        source_width_px: u32,
        source_height_px: u32,
    ) -> Self {
        assert!(n <= MAX_LEVEL, "pyramid level {n} exceeds {MAX_LEVEL}");
        assert_eq!(
            cells.len(),
            level_offset(n + 1),
            "cell count does not match N"
        );
        for level in (0..n).rev() {
            let (coarse_part, fine_part) = cells.split_at_mut(level_offset(level + 1));
            let coarse = &mut coarse_part[level_offset(level)..];
            let fine = &fine_part[..1usize << (2 * (level + 1))];
            let side = 1usize << level;
            let fine_side = side * 2;
            coarse
                .par_chunks_mut(side)
                .enumerate()
                .with_min_len(split_min_len())
                .for_each(|(row, out)| {
                    let top = &fine[2 * row * fine_side..(2 * row + 1) * fine_side];
                    let bottom = &fine[(2 * row + 1) * fine_side..(2 * row + 2) * fine_side];
                    for (col, o) in out.iter_mut().enumerate() {
                        *o = (top[2 * col]
                            + top[2 * col + 1]
                            + bottom[2 * col]
                            + bottom[2 * col + 1])
                            * 0.25;
                    }
                });
        }
        let flat = flat_cells(n, &cells);
        let coarsest_mostly_flat = (0..n)
            .find(|&level| {
                let part = &flat[level_offset(level)..level_offset(level + 1)];
                part.iter().filter(|&&f| f).count() as f64 >= MOSTLY_FLAT_SHARE * part.len() as f64
            })
            .unwrap_or(n);
        Self {
            finest_level: n,
            cells,
            flat,
            coarsest_mostly_flat,
            source_width_px,
            source_height_px,
        }
    }

    /// Whether every texel under the cell at `index` of `level` (row-major, as in
    /// [`Pyramid::level`]) has the same colour, bit for bit: then T_level equals T_N on the
    /// cell, so a polygon's overlap with it integrates T_N exactly on this level. Texels
    /// are flat by definition.
    #[inline]
    pub fn is_flat(&self, level: u32, index: usize) -> bool {
        level >= self.finest_level || self.flat[level_offset(level) + index]
    }

    /// [`Pyramid::is_flat`] for every cell of `level`, row-major (empty for the texels).
    #[inline]
    pub fn flat_level(&self, level: u32) -> &[bool] {
        if level >= self.finest_level {
            return &[];
        }
        &self.flat[level_offset(level)..level_offset(level + 1)]
    }

    /// The coarsest level on which at least [`MOSTLY_FLAT_SHARE`] of the cells are flat
    /// ([`Pyramid::is_flat`]); N when no coarser level is. Flatness only grows towards the
    /// texels (the four children of a flat cell are flat), so every finer level is mostly
    /// flat too.
    #[inline]
    pub fn coarsest_mostly_flat_level(&self) -> u32 {
        self.coarsest_mostly_flat
    }

    /// N: the finest level (texels). Levels are `0..=N`.
    #[inline]
    pub fn finest_level(&self) -> u32 {
        self.finest_level
    }

    /// Width of the image the pyramid was built from, in pixels.
    pub fn source_width_px(&self) -> u32 {
        self.source_width_px
    }

    /// Height of the image the pyramid was built from, in pixels.
    pub fn source_height_px(&self) -> u32 {
        self.source_height_px
    }

    /// All cells of one level, row-major, `4^level` of them.
    #[inline]
    pub fn level(&self, level: u32) -> &[Vec4] {
        &self.cells[level_offset(level)..level_offset(level + 1)]
    }

    /// One row of cells on `level`.
    #[inline]
    pub fn row(&self, level: u32, row: u32) -> &[Vec4] {
        let side = 1usize << level;
        let start = level_offset(level) + row as usize * side;
        &self.cells[start..start + side]
    }

    /// The cell on `level` at `row` (v) and `col` (u).
    #[inline]
    pub fn cell(&self, level: u32, row: u32, col: u32) -> Vec4 {
        self.cells[level_offset(level) + ((row as usize) << level) + col as usize]
    }

    /// The mean colour of the whole texture (level 0).
    pub fn mean(&self) -> Vec4 {
        self.cells[0]
    }

    /// Bytes held by the cells.
    pub fn size_bytes(&self) -> usize {
        self.cells.len() * std::mem::size_of::<Vec4>()
    }

    /// Checks the structure's invariants: sizes, finite values, and every parent equal to the
    /// mean of its children (to f32 rounding). Returns a description of the first violation.
    pub fn validate(&self) -> Result<(), String> {
        if self.cells.len() != level_offset(self.finest_level + 1) {
            return Err(format!("cell count {} is wrong", self.cells.len()));
        }
        if let Some(i) = self.cells.iter().position(|c| !c.is_finite()) {
            return Err(format!("cell {i} is not finite"));
        }
        for level in 0..self.finest_level {
            let side = 1u32 << level;
            for row in 0..side {
                for col in 0..side {
                    let parent = self.cell(level, row, col);
                    let mean = (self.cell(level + 1, 2 * row, 2 * col)
                        + self.cell(level + 1, 2 * row, 2 * col + 1)
                        + self.cell(level + 1, 2 * row + 1, 2 * col)
                        + self.cell(level + 1, 2 * row + 1, 2 * col + 1))
                        * 0.25;
                    let tol = 1e-6 * (1.0 + mean.abs().max_element());
                    if (parent - mean).abs().max_element() > tol {
                        return Err(format!(
                            "level {level} cell ({row}, {col}) = {parent} is not the mean {mean} of its children"
                        ));
                    }
                }
            }
        }
        Ok(())
    }
}

/// [`Pyramid::is_flat`] for every cell of levels 0 … N−1 of `cells` (laid out as the
/// pyramid's): a cell on level N−1 is flat when its four texels are equal; a coarser one when
/// its four children are flat and their top-left texels are equal. The texels are compared,
/// not the children's means, which rounding could make equal for different texels.
fn flat_cells(n: u32, cells: &[Vec4]) -> Vec<bool> {
    let mut flat = vec![false; level_offset(n)];
    let texels = &cells[level_offset(n)..];
    let texel_side = 1usize << n;
    for level in (0..n).rev() {
        let (coarse_part, fine_part) = flat.split_at_mut(level_offset(level + 1));
        let coarse = &mut coarse_part[level_offset(level)..];
        let fine = (level + 1 < n).then_some(&fine_part[..]);
        let side = 1usize << level;
        // A child on level + 1 spans `span` texels a side.
        let span = 1usize << (n - level - 1);
        coarse
            .par_chunks_mut(side)
            .enumerate()
            .with_min_len(split_min_len())
            .for_each(|(row, out)| {
                for (col, o) in out.iter_mut().enumerate() {
                    let children = [(0, 0), (0, 1), (1, 0), (1, 1)]
                        .map(|(dr, dc)| (2 * row + dr, 2 * col + dc));
                    let texel = |(r, c): (usize, usize)| texels[r * span * texel_side + c * span];
                    let first = texel(children[0]);
                    *o = children.iter().all(|&(r, c)| {
                        fine.is_none_or(|f| f[(r << (level + 1)) + c]) && texel((r, c)) == first
                    });
                }
            });
    }
    flat
}

/// Resamples a `w × h` image onto a `side × side` grid so that each new texel is the exact
/// box average of the source over the area it covers (the source being constant over each
/// of its pixels). Separable: rows first, then columns, both in f64.
pub fn resample_area_exact(src: &[Vec4], w: u32, h: u32, side: u32) -> Vec<Vec4> {
    let mut out = vec![Vec4::ZERO; side as usize * side as usize];
    resample_area_exact_into(Texels::Linear(src), w, h, side, &mut out);
    out
}

/// Output rows per band of [`resample_area_exact_into`]: the horizontal pass of one band
/// (the source rows under 32 output rows, at most 66 of them, each `side` f64 RGBA) takes
/// 17 MiB at side 8192.
const RESAMPLE_BAND_ROWS: usize = 32;

/// The smallest piece a parallel loop of the pyramid build is split into: one row outside
/// rayon's pool, and no split at all inside it. A build inside a render worker (a texture's
/// first lookup) must not split: a split lets the worker steal another tile while it builds,
/// and that tile's lookup would re-enter the pyramid cache (its thread-local shortcut list is
/// borrowed, or the texture's `OnceLock` is held by this very thread) and panic or deadlock.
/// Regression: `regression_a_pyramid_built_inside_a_render_worker_steals_no_tile`.
fn split_min_len() -> usize {
    if rayon::current_thread_index().is_some() {
        usize::MAX
    } else {
        1
    }
}

/// [`resample_area_exact`] from texels in any storage, writing into `out` (`side²` texels).
///
/// In bands of [`RESAMPLE_BAND_ROWS`] output rows, each with the horizontal pass of only the
/// source rows it covers: the whole horizontal pass at once is `h × side` f64 RGBA, 4 GiB for
/// a 16384² image onto 8192², the largest buffer of a load (docs/benchmarks.md, *Memory*).
/// Every output texel is the same sum in the same order as with one whole pass (a source row
/// two bands share is computed twice, identically), so the result is the same bit for bit.
fn resample_area_exact_into(src: Texels<'_>, w: u32, h: u32, side: u32, out: &mut [Vec4]) {
    if w == side && h == side {
        src.copy_into(out);
        return;
    }
    let horizontal = weights_1d(w, side);
    let vertical = weights_1d(h, side);
    let (w, side_us) = (w as usize, side as usize);
    out.par_chunks_mut(side_us * RESAMPLE_BAND_ROWS)
        .enumerate()
        .with_min_len(split_min_len())
        .for_each(|(band_index, band)| {
            let first_out = band_index * RESAMPLE_BAND_ROWS;
            let out_rows = &vertical[first_out..first_out + band.len() / side_us];
            let first_in = out_rows[0][0].0 as usize;
            let last_in = out_rows[out_rows.len() - 1].last().expect("a weight").0 as usize;
            // Horizontal pass of the band's source rows: `side` f64 values each, pushed (not
            // zeroed first: filling a band with zeros cost more than the walk it saves).
            let mut row_buffer = Vec::new();
            let mut mid = Vec::with_capacity((last_in - first_in + 1) * side_us);
            for y in first_in..=last_in {
                let row: &[Vec4] = match src.slice(y * w..(y + 1) * w) {
                    Texels::Linear(row) => row,
                    bytes => {
                        row_buffer.resize(w, Vec4::ZERO);
                        bytes.copy_into(&mut row_buffer);
                        &row_buffer
                    }
                };
                mid.extend(horizontal.iter().map(|weights| {
                    let mut acc = DVec4::ZERO;
                    for &(i, wt) in weights {
                        acc += row[i as usize].as_dvec4() * wt;
                    }
                    acc
                }));
            }
            for (out_row, weights) in band.chunks_mut(side_us).zip(out_rows) {
                for (x, o) in out_row.iter_mut().enumerate() {
                    let mut acc = DVec4::ZERO;
                    for &(i, wt) in weights {
                        acc += mid[(i as usize - first_in) * side_us + x] * wt;
                    }
                    *o = acc.as_vec4();
                }
            }
        });
}

/// For each of `n_out` output texels, the source pixels it overlaps and their weights
/// (overlap length / output texel length), which sum to one.
fn weights_1d(n_in: u32, n_out: u32) -> Vec<Vec<(u32, f64)>> {
    // Work in units where the texture is n_in · n_out long, so every boundary is an integer
    // and the overlaps are exact.
    let (a, b) = (n_in as u64, n_out as u64);
    (0..b)
        .map(|j| {
            let lo = j * a; // output texel j spans [j·a, (j+1)·a) in these units
            let hi = lo + a;
            let first = lo / b;
            let last = (hi - 1) / b;
            (first..=last)
                .map(|i| {
                    let s_lo = (i * b).max(lo);
                    let s_hi = ((i + 1) * b).min(hi);
                    (i as u32, (s_hi - s_lo) as f64 / a as f64)
                })
                .collect()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::random_texture;
    use crate::texture::ColorSpace;

    #[test]
    fn layout_offsets() {
        assert_eq!(level_offset(0), 0);
        assert_eq!(level_offset(1), 1);
        assert_eq!(level_offset(2), 5);
        assert_eq!(level_offset(3), 21);
        assert_eq!(finest_level_for(1, 1), 0);
        assert_eq!(finest_level_for(2, 1), 1);
        assert_eq!(finest_level_for(211, 211), 8);
        assert_eq!(finest_level_for(256, 3), 8);
        assert_eq!(finest_level_for(16384, 16384), MAX_LEVEL);
    }

    #[test]
    fn parent_is_mean_of_children() {
        let t = random_texture(64, 64, 1);
        let p = Pyramid::build(&t);
        assert_eq!(p.finest_level(), 6);
        p.validate().unwrap();
        // The finest level is the image itself.
        assert_eq!(p.cell(6, 3, 5), t.texel(5, 3));
    }

    #[test]
    fn validate_catches_a_wrong_parent() {
        let t = random_texture(8, 8, 2);
        let mut p = Pyramid::build(&t);
        p.cells[level_offset(2) + 3] += Vec4::splat(0.01);
        assert!(p.validate().is_err());
    }

    #[test]
    fn area_exact_resampling_preserves_the_mean() {
        for (w, h) in [(211, 211), (3, 5), (1, 7), (300, 20), (5, 1), (1000, 3)] {
            let t = random_texture(w, h, (w * 31 + h) as u64);
            let p = Pyramid::build(&t);
            p.validate().unwrap();
            let want = t.mean();
            let got = p.mean().as_dvec4();
            let err = (want - got).abs().max_element();
            assert!(err < 1e-5, "{w}x{h}: mean {got} vs image mean {want}");
        }
    }

    #[test]
    fn resampling_is_a_box_average() {
        // 3 texels onto 4: output texel j covers source [0.75 j, 0.75 (j+1)).
        let src: Vec<Vec4> = [1.0, 2.0, 4.0].iter().map(|&x| Vec4::splat(x)).collect();
        let w = weights_1d(3, 4);
        assert_eq!(w[0], vec![(0, 1.0)]);
        assert_eq!(w[1], vec![(0, 1.0 / 3.0), (1, 2.0 / 3.0)]);
        let out = resample_area_exact(&src.repeat(1), 3, 1, 4);
        // A row of height 1 onto height 4: each output row equals the resampled source row.
        let row0: Vec<f32> = out[..4].iter().map(|c| c.x).collect();
        let want = [1.0, 1.0 / 3.0 + 4.0 / 3.0, 2.0 * 2.0 / 3.0 + 4.0 / 3.0, 4.0];
        for (g, w) in row0.iter().zip(want) {
            assert!((g - w).abs() < 1e-6, "{row0:?}");
        }
        for r in 1..4 {
            assert_eq!(&out[r * 4..r * 4 + 4], &out[..4]);
        }
    }

    /// The resampling as one whole horizontal pass, then one vertical pass: what
    /// [`resample_area_exact_into`] did before it went in bands.
    fn resample_in_one_pass(src: &[Vec4], w: u32, h: u32, side: u32) -> Vec<Vec4> {
        let (horizontal, vertical) = (weights_1d(w, side), weights_1d(h, side));
        let (w, h, side) = (w as usize, h as usize, side as usize);
        let mut mid = vec![DVec4::ZERO; h * side];
        for y in 0..h {
            for j in 0..side {
                let mut acc = DVec4::ZERO;
                for &(i, wt) in &horizontal[j] {
                    acc += src[y * w + i as usize].as_dvec4() * wt;
                }
                mid[y * side + j] = acc;
            }
        }
        let mut out = vec![Vec4::ZERO; side * side];
        for j in 0..side {
            for x in 0..side {
                let mut acc = DVec4::ZERO;
                for &(i, wt) in &vertical[j] {
                    acc += mid[i as usize * side + x] * wt;
                }
                out[j * side + x] = acc.as_vec4();
            }
        }
        out
    }

    #[test]
    fn banded_resampling_equals_the_one_pass_bit_for_bit() {
        // Up and down, bands shared by source rows and not, a partial last band, one row.
        for (w, h) in [
            (211, 97),
            (3, 5),
            (1000, 3),
            (5, 1000),
            (100, 70),
            (64, 33),
            (1, 1),
        ] {
            let t = random_texture(w, h, (w * 7 + h) as u64);
            let side = 1 << finest_level_for(w, h);
            let texels = t.texels().to_vec();
            let banded = resample_area_exact(&texels, w, h, side);
            let one_pass = resample_in_one_pass(&texels, w, h, side);
            let bits = |v: &[Vec4]| -> Vec<[u32; 4]> {
                v.iter().map(|c| c.to_array().map(f32::to_bits)).collect()
            };
            assert_eq!(bits(&banded), bits(&one_pass), "{w}x{h}");
        }
    }

    #[test]
    fn no_black_seam_on_npot() {
        // A constant NPOT image must stay constant everywhere, edges included (pbrt-v4 #290
        // was a black seam from padding).
        let v = vec![0.5f32; 211 * 97 * 4];
        let t = Texture::from_straight_rgba("c", 211, 97, &v, ColorSpace::Linear).unwrap();
        let p = Pyramid::build(&t);
        let n = p.finest_level();
        for c in p.level(n) {
            assert!((c.x - 0.25).abs() < 1e-6 && (c.w - 0.5).abs() < 1e-6, "{c}");
        }
    }

    #[test]
    fn alpha_is_premultiplied_in_the_average() {
        // An opaque red texel beside a transparent green one: the parent is half-transparent
        // red, not a red-green mix.
        let v = [
            1.0, 0.0, 0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 1.0, 0.0, 0.0,
        ];
        let t = Texture::from_straight_rgba("a", 2, 2, &v, ColorSpace::Linear).unwrap();
        let p = Pyramid::build(&t);
        assert_eq!(p.mean(), Vec4::new(0.5, 0.0, 0.0, 0.5));
    }

    #[test]
    fn memory_is_four_thirds_of_the_base() {
        let t = random_texture(256, 256, 3);
        let p = Pyramid::build(&t);
        let base = 256 * 256 * 16;
        assert!(p.size_bytes() as f64 <= base as f64 * 4.0 / 3.0 + 16.0);
    }
}
