//! The exact integral of the level-k texture over the footprint quad itself (fragment mode
//! `exact`, [`crate::fragments::FragmentMode::Exact`]): ∬_Q T_k, with no excess area.
//!
//! The quad (any convex polygon of up to [`MAX_POINTS`] points) is cut along the level-k
//! cell rows. In each row its section is a convex polygon (the *strip*), and the row's cells
//! fall into two kinds:
//! - the **inner span**, the cells the quad covers for the whole row height: for a convex
//!   polygon, the columns between the larger of the two left ends and the smaller of the two
//!   right ends of its sections by the row's two lines (the left boundary is a convex
//!   function of v, so its maximum over the row is at one of the lines, and the right one
//!   concave). These cells have weight one cell each;
//! - the **boundary cells** at either end of the row, each weighted by the exact area of its
//!   overlap with the strip: area(strip ∩ column) = −∮ v du over the strip's edges clipped to
//!   the column (the column's own vertical sides add nothing to ∮ v du), a few flops per edge
//!   instead of a Sutherland–Hodgman clip per cell.
//!
//! The inner spans of all rows form a staircase region. Short spans are summed straight from
//! the level-k rows (one contiguous run each, the thin path); where the staircase is wide
//! and tall, its common rectangle over a block of rows is integrated by the paper's walk
//! ([`crate::integrate::integrate`], whole cells read on the coarsest level where they are
//! whole), and what is left on either side is covered the same way on each half of the
//! block. So the cost stays linear in the perimeter (times the depth of that halving) even
//! for a fixed fine k, and for the automatic k (a few level-k cells across the footprint) it
//! is the boundary cells plus a handful of inner ones.
//!
//! Every read goes through the [`Visitor`]: boundary cells as
//! [`Visitor::partial_cell`] with their overlap area, inner runs as
//! [`Visitor::whole_strip`] (one per run and wrap period), walked rectangles as the walk
//! reports them; so a [`crate::integrate::Trace`] lists exactly the pieces whose weighted
//! sum is the result (what the inspector draws). Wrap modes are applied cell by cell (and
//! by the walk's split for walked rectangles), as [`crate::integrate::integrate_thin`] does.

use std::cell::RefCell;

use glam::{DVec2, DVec4};

use crate::fastmath::{ceil_f, floor_f, inv_pow2, max_f, min_f, pow2};
use crate::integrate::{Rect, Visitor, integrate, wrap_cell};
use crate::quadtree::Pyramid;
use crate::wrap::WrapMode;

/// The most points a polygon may have (a footprint quad has four).
pub const MAX_POINTS: usize = 8;

/// The most level-k rows a quad may span; a taller one is refused (the caller falls back to
/// a cut), so a fixed fine k on a huge footprint cannot cost millions of rows. The automatic
/// k keeps every footprint within 256 cells along its longer axis.
pub const MAX_ROWS: u64 = 4096;

/// A block of rows whose common inner rectangle is at least this many cells wide and this
/// many rows tall is walked as one rectangle; smaller ones are summed row by row (the walk's
/// set-up costs more than the few cells it would save).
const WALK_MIN_CELLS: i64 = 4;

/// The result of [`integrate_quad`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QuadIntegral {
    /// ∬ T_k over the polygon (premultiplied linear RGBA × area in unit uv).
    pub weighted: DVec4,
    /// The polygon's area in unit uv.
    pub area: f64,
    /// Cells read from the tree.
    pub cells_read: u64,
    /// Boundary cells weighted by their overlap (each also counted in `cells_read`).
    pub boundary_cells: u64,
    /// Inner pieces: runs summed from level k plus rectangles walked.
    pub inner_pieces: u64,
    /// Rectangles of the inner region integrated by the walk.
    pub walked_rects: u64,
}

thread_local! {
    /// Per-row inner spans, reused across calls.
    static SPANS: RefCell<Vec<(i64, i64)>> = const { RefCell::new(Vec::new()) };
}

/// A convex polygon clipped to one row, in grid units (level-k cells of side 1), v relative
/// to the row's top line.
struct Strip {
    pts: [DVec2; MAX_POINTS + 4],
    len: usize,
}

impl Strip {
    /// The polygon `p` (grid units) clipped to rows v ∈ [row, row + 1], v made local.
    /// Crossings are put exactly on the lines (local v = 0 or 1), so the sections at the
    /// lines can be read off the points.
    fn clip_row(p: &[DVec2], row: f64) -> Self {
        let mut a = Self {
            pts: [DVec2::ZERO; MAX_POINTS + 4],
            len: 0,
        };
        let mut tmp = [DVec2::ZERO; MAX_POINTS + 4];
        for (t, q) in tmp.iter_mut().zip(p) {
            *t = DVec2::new(q.x, q.y - row);
        }
        let n = clip_half(&tmp[..p.len()], 0.0, true, &mut a.pts);
        let mut b = [DVec2::ZERO; MAX_POINTS + 4];
        let m = clip_half(&a.pts[..n], 1.0, false, &mut b);
        a.pts = b;
        a.len = m;
        a
    }

    fn points(&self) -> &[DVec2] {
        &self.pts[..self.len]
    }

    /// The u-range of the strip's section by the local line v = `line` (0 or 1), when the
    /// strip has an edge or a vertex there. Exact: clipped points lie on the line exactly.
    fn section(&self, line: f64) -> Option<(f64, f64)> {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for p in self.points() {
            if p.y == line {
                lo = min_f(lo, p.x);
                hi = max_f(hi, p.x);
            }
        }
        (lo <= hi).then_some((lo, hi))
    }

    /// The strip's edges as [`Edges`] for [`Edges::column_area`].
    fn edges(&self) -> Edges {
        let pts = self.points();
        let n = pts.len();
        let mut e = Edges {
            items: [[0.0; 5]; MAX_POINTS + 4],
            len: 0,
        };
        for i in 0..n {
            let (a, b) = (pts[i], pts[(i + 1) % n]);
            // Vertical edges add nothing to ∮ v du, nor do edges along the row's top line
            // (v = 0 there).
            if a.x == b.x || (a.y == 0.0 && b.y == 0.0) {
                continue;
            }
            let (l, r, sign) = if a.x < b.x { (a, b, -1.0) } else { (b, a, 1.0) };
            let slope = (r.y - l.y) / (r.x - l.x);
            e.items[e.len] = [l.x, r.x, l.y, slope, sign];
            e.len += 1;
        }
        e
    }
}

/// A strip's edges that contribute to −∮ v du, each as [u_left, u_right, v_left, slope,
/// sign] (sign: −1 for an edge running towards +u, whose −∮ is −∫ du), so a column's area
/// costs no division.
struct Edges {
    items: [[f64; 5]; MAX_POINTS + 4],
    len: usize,
}

impl Edges {
    /// −∮ v du over the strip's boundary within the column u ∈ [c0, c1]: the strip's signed
    /// area there (positive for the orientation of the caller's `sign`). The column's own
    /// vertical sides add nothing to ∮ v du, so the edges clipped to the column suffice.
    #[inline]
    fn column_area(&self, c0: f64, c1: f64) -> f64 {
        let mut sum = 0.0;
        for &[l, r, v, slope, sign] in &self.items[..self.len] {
            let x0 = max_f(l, c0);
            let x1 = min_f(r, c1);
            if x1 > x0 {
                // (x1 − x0) · (v(x0) + v(x1)), v(x) = v_left + slope · (x − u_left).
                sum += sign * (x1 - x0) * (2.0 * v + slope * (x0 + x1 - 2.0 * l));
            }
        }
        sum * 0.5
    }

    /// The moments ∬ 1, ∬ s, ∬ t, ∬ s·t of the strip within the column u ∈ [c0, c0 + 1]
    /// (s = u − c0, t = v local to the row), signed as [`Edges::column_area`]: by Green's
    /// theorem ∬ f = −∮ F du with ∂F/∂t = f (F = t, s·t, t²/2, s·t²/2), each clipped edge
    /// by two-point Gauss–Legendre, exact for these cubics.
    #[inline]
    fn column_moments(&self, c0: f64) -> [f64; 4] {
        const NODE: f64 = 0.577_350_269_189_625_8; // 1/√3
        let mut m = [0.0; 4];
        for &[l, r, v, slope, sign] in &self.items[..self.len] {
            let x0 = max_f(l, c0);
            let x1 = min_f(r, c0 + 1.0);
            if x1 > x0 {
                let (mid, half) = ((x0 + x1) * 0.5, (x1 - x0) * 0.5);
                let w = sign * half;
                for x in [mid - half * NODE, mid + half * NODE] {
                    let t = v + slope * (x - l);
                    let s = x - c0;
                    m[0] += w * t;
                    m[1] += w * s * t;
                    m[2] += w * 0.5 * t * t;
                    m[3] += w * 0.5 * s * t * t;
                }
            }
        }
        m
    }
}

/// Sutherland–Hodgman of a convex polygon against v ≥ c (`above`) or v ≤ c, into `out`;
/// returns the number of points. Crossings get v = c exactly.
fn clip_half(p: &[DVec2], c: f64, above: bool, out: &mut [DVec2; MAX_POINTS + 4]) -> usize {
    let inside = |q: DVec2| if above { q.y >= c } else { q.y <= c };
    let mut len = 0;
    let n = p.len();
    for i in 0..n {
        let (a, b) = (p[i], p[(i + 1) % n]);
        let (ia, ib) = (inside(a), inside(b));
        if ia && len < out.len() {
            out[len] = a;
            len += 1;
        }
        if ia != ib && len < out.len() {
            let t = (c - a.y) / (b.y - a.y);
            out[len] = DVec2::new(a.x + (b.x - a.x) * t, c);
            len += 1;
        }
    }
    len
}

/// ∬ T_k over a convex polygon (3 to [`MAX_POINTS`] points, unit uv, anywhere: wrapped by
/// `wrap_u` / `wrap_v`), exactly: inner spans whole, boundary cells by their overlap area
/// (see the module docs), every read reported to `visitor`.
///
/// `None` when the polygon is not convex, has too few or too many points, a point is not
/// finite, it spans more than [`MAX_ROWS`] level-k rows, or k is deeper than the tree: the
/// caller then cuts it into fragments instead. A polygon without area integrates to zero.
pub fn integrate_quad<V: Visitor>(
    pyramid: &Pyramid,
    polygon: &[DVec2],
    k: u32,
    wrap_u: WrapMode,
    wrap_v: WrapMode,
    visitor: &mut V,
) -> Option<QuadIntegral> {
    integrate_grid(pyramid, polygon, k, false, wrap_u, wrap_v, visitor)
}

/// ∬ over a convex polygon of the *bilinear* reconstruction of the texels (level N,
/// interpolated between texel centres with the wrap modes, as
/// [`crate::texture::Texture::bilinear`] and the `reference` filter see it), exactly: the
/// same rows as [`integrate_quad`] on the grid of squares between four texel centres (on
/// each of which the texture is one bilinear polynomial). An inner square weighs each of its
/// four texels ¼ (four shifted runs or walks, each a quarter); a boundary square gives its
/// four texels the moments ∬ (1−s)(1−t), ∬ s(1−t), ∬ (1−s)t, ∬ st of its overlap, from
/// Green's theorem along the clipped edges (two-point Gauss–Legendre, exact for the cubic
/// integrands). Every texel weight is reported to `visitor` as a partial cell (weight as
/// its overlap area), the quarter runs as whole strips of a quarter of their sum.
///
/// `None` as for [`integrate_quad`] (on level N).
pub fn integrate_quad_bilinear<V: Visitor>(
    pyramid: &Pyramid,
    polygon: &[DVec2],
    wrap_u: WrapMode,
    wrap_v: WrapMode,
    visitor: &mut V,
) -> Option<QuadIntegral> {
    integrate_grid(
        pyramid,
        polygon,
        pyramid.finest_level(),
        true,
        wrap_u,
        wrap_v,
        visitor,
    )
}

/// [`integrate_quad`] (`dual` false: level-k cells) or [`integrate_quad_bilinear`] (`dual`
/// true, k = N: the squares between texel centres).
fn integrate_grid<V: Visitor>(
    pyramid: &Pyramid,
    polygon: &[DVec2],
    k: u32,
    dual: bool,
    wrap_u: WrapMode,
    wrap_v: WrapMode,
    visitor: &mut V,
) -> Option<QuadIntegral> {
    let n = polygon.len();
    if !(3..=MAX_POINTS).contains(&n)
        || k > pyramid.finest_level()
        || !polygon.iter().all(|p| p.is_finite())
        || !crate::closed_form::is_convex(polygon)
    {
        return None;
    }
    let s = pow2(k);
    // The dual grid's square (j, c) spans texel centres j … j+1 and c … c+1.
    let offset = if dual { 0.5 } else { 0.0 };
    let mut pts = [DVec2::ZERO; MAX_POINTS];
    for (q, p) in pts.iter_mut().zip(polygon) {
        *q = *p * s - offset;
    }
    let pts = &pts[..n];
    let bb = crate::fragments::bounding_box(pts);
    let (r0, r1) = (floor_f(bb.v_min), ceil_f(bb.v_max));
    if !(r1 - r0 <= MAX_ROWS as f64) {
        return None;
    }
    let signed = crate::footprint::polygon_area(pts);
    let sign = if signed < 0.0 { -1.0 } else { 1.0 };
    let inv_s2 = inv_pow2(2 * k);
    let mut out = QuadIntegral {
        weighted: DVec4::ZERO,
        area: signed.abs() * inv_s2,
        cells_read: 0,
        boundary_cells: 0,
        inner_pieces: 0,
        walked_rects: 0,
    };
    if !(signed != 0.0) {
        return Some(out);
    }
    let side = 1i64 << k;
    let (row0, rows) = (r0 as i64, (r1 - r0) as usize);
    visitor.piece(
        Rect::new(
            (bb.u_min + offset) / s,
            (bb.v_min + offset) / s,
            (bb.u_max + offset) / s,
            (bb.v_max + offset) / s,
        ),
        1.0,
    );
    SPANS.with_borrow_mut(|spans| {
        spans.clear();
        let mut boundary = DVec4::ZERO;
        for j in 0..rows {
            let row = row0 + j as i64;
            let strip = Strip::clip_row(pts, row as f64);
            if strip.len < 3 {
                spans.push((0, 0));
                continue;
            }
            let sb = crate::fragments::bounding_box(strip.points());
            let (c_first, c_end) = (floor_f(sb.u_min) as i64, ceil_f(sb.u_max) as i64);
            // The inner span [lo, hi): covered for the whole row height.
            let (lo, hi) = match (strip.section(0.0), strip.section(1.0)) {
                (Some(top), Some(bottom)) => {
                    let lo = ceil_f(max_f(top.0, bottom.0)) as i64;
                    let hi = floor_f(min_f(top.1, bottom.1)) as i64;
                    if hi > lo { (lo, hi) } else { (c_end, c_end) }
                }
                _ => (c_end, c_end),
            };
            spans.push((lo, hi));
            let edges = strip.edges();
            let wrow = wrap_cell(wrap_v, row, side);
            let cells = pyramid.row(k, wrow);
            let next = if dual {
                pyramid.row(k, wrap_cell(wrap_v, row + 1, side))
            } else {
                cells
            };
            let wrow_next = wrap_cell(wrap_v, row + 1, side);
            let left = c_first..lo.min(c_end);
            let right = hi.max(c_first).max(lo.min(c_end))..c_end;
            for col in left.chain(right) {
                let c0 = col as f64;
                let wcol = wrap_cell(wrap_u, col, side);
                if !dual {
                    // Rounding can leave a sliver a hair outside [0, 1] cell.
                    let a = (edges.column_area(c0, c0 + 1.0) * sign).clamp(0.0, 1.0);
                    if a > 0.0 {
                        let c = cells[wcol as usize];
                        visitor.partial_cell(k, wrow, wcol, a * inv_s2, c);
                        boundary += c.as_dvec4() * a;
                        out.cells_read += 1;
                        out.boundary_cells += 1;
                    }
                    continue;
                }
                let [m0, ms, mt, mst] = edges.column_moments(c0).map(|m| m * sign);
                if !(m0 > 0.0) {
                    continue;
                }
                let wcol_next = wrap_cell(wrap_u, col + 1, side);
                // ∬ of the bilinear patch: each corner texel by its tent moment.
                let corners = [
                    (wrow, wcol, cells[wcol as usize], m0 - ms - mt + mst),
                    (wrow, wcol_next, cells[wcol_next as usize], ms - mst),
                    (wrow_next, wcol, next[wcol as usize], mt - mst),
                    (wrow_next, wcol_next, next[wcol_next as usize], mst),
                ];
                for (r, c, colour, w) in corners {
                    visitor.partial_cell(k, r, c, w * inv_s2, colour);
                    boundary += colour.as_dvec4() * w;
                }
                out.cells_read += 4;
                out.boundary_cells += 1;
            }
        }
        out.weighted += boundary * inv_s2;
        let ctx = Cover {
            pyramid,
            k,
            side,
            wrap_u,
            wrap_v,
            inv_s2,
            spans: &spans[..],
            row0,
            dual,
        };
        ctx.cover(0, rows, i64::MIN, i64::MAX, visitor, &mut out);
    });
    Some(out)
}

/// The inner staircase: row spans and how to read them.
struct Cover<'a> {
    pyramid: &'a Pyramid,
    k: u32,
    side: i64,
    wrap_u: WrapMode,
    wrap_v: WrapMode,
    inv_s2: f64,
    spans: &'a [(i64, i64)],
    row0: i64,
    /// The squares between texel centres (bilinear): every inner piece is the mean of its
    /// four corner-shifted copies.
    dual: bool,
}

/// Passes everything on with every piece's scale multiplied by `scale` (the quarter walks of
/// the bilinear inner rectangles).
struct Scaled<'a, V> {
    inner: &'a mut V,
    scale: f64,
}

impl<V: Visitor> Visitor for Scaled<'_, V> {
    #[inline]
    fn piece(&mut self, rect: Rect, scale: f64) {
        self.inner.piece(rect, scale * self.scale);
    }
    #[inline]
    fn whole_strip(&mut self, level: u32, row: u32, cols: std::ops::Range<u32>, sum: DVec4) {
        self.inner.whole_strip(level, row, cols, sum);
    }
    #[inline]
    fn partial_cell(&mut self, level: u32, row: u32, col: u32, area: f64, colour: glam::Vec4) {
        self.inner.partial_cell(level, row, col, area, colour);
    }
}

impl Cover<'_> {
    /// Row j's span restricted to columns [cl, ch).
    #[inline]
    fn span(&self, j: usize, cl: i64, ch: i64) -> (i64, i64) {
        let (lo, hi) = self.spans[j];
        (lo.max(cl), hi.min(ch))
    }

    /// Integrates rows `a..b` of the staircase restricted to columns [cl, ch): the common
    /// rectangle by the walk when it is large, the rest by halves; small blocks row by row.
    fn cover<V: Visitor>(
        &self,
        a: usize,
        b: usize,
        cl: i64,
        ch: i64,
        visitor: &mut V,
        out: &mut QuadIntegral,
    ) {
        if a >= b {
            return;
        }
        if b - a >= WALK_MIN_CELLS as usize {
            let (mut lo_max, mut hi_min) = (i64::MIN, i64::MAX);
            for j in a..b {
                let (lo, hi) = self.span(j, cl, ch);
                lo_max = lo_max.max(lo);
                hi_min = hi_min.min(hi);
            }
            if hi_min - lo_max >= WALK_MIN_CELLS {
                let s = self.side as f64;
                let rect = Rect::new(
                    lo_max as f64 / s,
                    (self.row0 + a as i64) as f64 / s,
                    hi_min as f64 / s,
                    (self.row0 + b as i64) as f64 / s,
                );
                // Aligned, finite and ordered: the walk cannot refuse it. On the dual grid the
                // squares' bilinear integral is the mean of the four texel rectangles shifted
                // by (0 or 1, 0 or 1) texels: each texel weighs ¼ per square it is a corner of.
                let shifts: &[(f64, f64)] = if self.dual {
                    &[(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)]
                } else {
                    &[(0.0, 0.0)]
                };
                let scale = 1.0 / shifts.len() as f64;
                for &(du, dv) in shifts {
                    let r = Rect::new(
                        rect.u_min + du / s,
                        rect.v_min + dv / s,
                        rect.u_max + du / s,
                        rect.v_max + dv / s,
                    );
                    let mut v = Scaled {
                        inner: &mut *visitor,
                        scale,
                    };
                    if let Ok(i) =
                        integrate(self.pyramid, r, self.k, self.wrap_u, self.wrap_v, &mut v)
                    {
                        out.weighted += i.weighted * scale;
                        out.cells_read += i.cells_read;
                        out.inner_pieces += 1;
                    }
                }
                out.walked_rects += 1;
                // What follows counts once, outside the walk's (possibly scaled) pieces.
                visitor.piece(rect, 1.0);
                let mid = a + (b - a) / 2;
                for (x, y) in [(a, mid), (mid, b)] {
                    self.cover(x, y, cl, lo_max, visitor, out);
                    self.cover(x, y, hi_min, ch, visitor, out);
                }
                return;
            }
            let wide = (a..b).any(|j| {
                let (lo, hi) = self.span(j, cl, ch);
                hi - lo >= WALK_MIN_CELLS
            });
            if wide && b - a >= 2 * WALK_MIN_CELLS as usize {
                let mid = a + (b - a) / 2;
                self.cover(a, mid, cl, ch, visitor, out);
                self.cover(mid, b, cl, ch, visitor, out);
                return;
            }
        }
        for j in a..b {
            let (lo, hi) = self.span(j, cl, ch);
            if hi > lo {
                let row = self.row0 + j as i64;
                if self.dual {
                    for (dr, dc) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
                        self.run(row + dr, lo + dc, hi + dc, 0.25, visitor, out);
                    }
                } else {
                    self.run(row, lo, hi, 1.0, visitor, out);
                }
            }
        }
    }

    /// Whole cells [lo, hi) of `row`, summed from level k, one strip per wrap period, each
    /// counted `weight` times.
    fn run<V: Visitor>(
        &self,
        row: i64,
        lo: i64,
        hi: i64,
        weight: f64,
        visitor: &mut V,
        out: &mut QuadIntegral,
    ) {
        let side = self.side;
        let wrow = wrap_cell(self.wrap_v, row, side);
        let cells = self.pyramid.row(self.k, wrow);
        let mut start = lo;
        while start < hi {
            let period = start.div_euclid(side);
            let end = hi.min((period + 1) * side);
            let count = (end - start) as usize;
            // The period's cells, as a contiguous range of the level row (mirrored periods
            // run backwards, which the sum does not see; clamp-to-edge repeats one cell).
            let (c0, c1, times) = match (self.wrap_u, period) {
                (_, 0) | (WrapMode::Repeat, _) => {
                    let c = start - period * side;
                    (c, c + count as i64, 1.0)
                }
                (WrapMode::MirroredRepeat, p) if p.rem_euclid(2) == 0 => {
                    let c = start - period * side;
                    (c, c + count as i64, 1.0)
                }
                (WrapMode::MirroredRepeat, _) => {
                    let c = (period + 1) * side - end;
                    (c, c + count as i64, 1.0)
                }
                (WrapMode::ClampToEdge, p) => {
                    let c = if p < 0 { 0 } else { side - 1 };
                    (c, c + 1, count as f64)
                }
            };
            let sum = cells[c0 as usize..c1 as usize]
                .iter()
                .fold(DVec4::ZERO, |acc, c| acc + c.as_dvec4())
                * (times * weight);
            visitor.whole_strip(self.k, wrow, c0 as u32..c1 as u32, sum);
            out.weighted += sum * self.inv_s2;
            out.cells_read += (c1 - c0) as u64;
            out.inner_pieces += 1;
            start = end;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::integrate::{NoTrace, Trace};

    fn pyramid(level: u32) -> Pyramid {
        Pyramid::build(&crate::testing::random_texture(1 << level, 1 << level, 5))
    }

    #[test]
    fn an_aligned_rectangle_equals_the_walk() {
        let p = pyramid(6);
        let q = [
            DVec2::new(0.1, 0.2),
            DVec2::new(0.8, 0.2),
            DVec2::new(0.8, 0.7),
            DVec2::new(0.1, 0.7),
        ];
        let r = Rect::new(0.1, 0.2, 0.8, 0.7);
        for k in [0, 2, 5, 6] {
            let w = WrapMode::Repeat;
            let a = integrate_quad(&p, &q, k, w, w, &mut NoTrace).unwrap();
            let b = integrate(&p, r, k, w, w, &mut NoTrace).unwrap();
            let (o, _) =
                crate::fragments::exact_polygon_integral(&p, &q, k, w, w, 1 << 20).unwrap();
            assert!(
                (a.weighted - o).abs().max_element() < 1e-9,
                "{k} {a:?} {o} {}",
                b.weighted
            );
            // The walk reads coarser levels, whose f32 means round differently.
            assert!((a.weighted - b.weighted).abs().max_element() < 1e-6, "{k}");
            assert!((a.area - r.area()).abs() < 1e-12);
        }
    }

    #[test]
    fn the_trace_sums_to_the_result_and_counts_the_reads() {
        let p = pyramid(7);
        let q = [
            DVec2::new(-0.3, 0.1),
            DVec2::new(0.6, -0.2),
            DVec2::new(0.9, 0.5),
            DVec2::new(0.0, 0.8),
        ];
        for w in [
            WrapMode::Repeat,
            WrapMode::MirroredRepeat,
            WrapMode::ClampToEdge,
        ] {
            let mut t = Trace::default();
            let a = integrate_quad(&p, &q, 6, w, w, &mut t).unwrap();
            assert!(a.walked_rects > 0, "the large inner region is walked");
            assert!((t.weighted_sum() - a.weighted).abs().max_element() < 1e-9);
            assert_eq!(t.cells(), a.cells_read);
        }
    }

    #[test]
    fn non_convex_and_bad_input_are_refused() {
        let p = pyramid(3);
        let w = WrapMode::Repeat;
        let bow = [DVec2::ZERO, DVec2::ONE, DVec2::X, DVec2::Y];
        assert!(integrate_quad(&p, &bow, 2, w, w, &mut NoTrace).is_none());
        assert!(integrate_quad(&p, &[DVec2::NAN; 4], 2, w, w, &mut NoTrace).is_none());
        let sq = [DVec2::ZERO, DVec2::X, DVec2::ONE, DVec2::Y];
        assert!(integrate_quad(&p, &sq, 4, w, w, &mut NoTrace).is_none());
        let line = [DVec2::ZERO, DVec2::X, DVec2::X, DVec2::ZERO];
        let z = integrate_quad(&p, &line, 2, w, w, &mut NoTrace).unwrap();
        assert_eq!((z.area, z.cells_read), (0.0, 0));
    }
}
