//! The exact integral of the level-k texture over the footprint quad itself (fragment mode
//! `exact`, [`crate::footprint::fragments::FragmentMode::Exact`]): ∬_Q T_k, with no excess area.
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
//! Rows run across the quad's shorter extent: a tall quad is cut into level-k columns (the
//! grid is transposed and the reads map back), since every row costs its set-up while the
//! boundary cells are the same either way.
//!
//! [`integrate_quad_bilinear`] runs the same rows on the grid of squares between texel
//! centres, on each of which the bilinear reconstruction is one polynomial: the exact box
//! integral of what bilinear lookups (and the `reference` filter) see.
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
use crate::texture::pyramid::Pyramid;
use crate::texture::wrap::WrapMode;

/// The most points a polygon may have (a footprint quad has four).
pub const MAX_POINTS: usize = 8;

/// The most level-k rows a quad may span; a taller one is refused (the caller falls back to
/// a cut), so a fixed fine k on a huge footprint cannot cost millions of rows. The automatic
/// k keeps every footprint within 256 cells along its longer axis.
pub const MAX_ROWS: u64 = 4096;

/// A block of rows whose common inner rectangle is at least this many cells wide and this
/// many rows tall is walked as one rectangle; smaller ones are summed row by row (the walk's
/// set-up and the scan for the common rectangle cost more than the few cells a smaller
/// block would save: going from 4 to 8 took 4 % off the instructions of a builtin:checker
/// frame, whose footprints, 4 to 8 level-k cells across under the automatic k, rarely have
/// a block worth walking).
const WALK_MIN_CELLS: i64 = 8;

/// The result of [`integrate_quad`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QuadIntegral {
    /// ∬ T_k over the polygon (premultiplied linear RGBA × area in unit uv).
    pub weighted: DVec4,
    /// The polygon's area in unit uv.
    pub area: f64,
    /// Cells read from the tree.
    pub cells_read: u64,
    /// Boundary cells (bilinear: squares between texel centres) weighted by their overlap;
    /// their reads are in `cells_read` (one per cell; bilinear: each texel of a run's
    /// squares once).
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

/// One row's share of a convex polygon (grid units: level-k cells of side 1), found from
/// the polygon's edges directly (no clipping of the polygon per row): the edges of the
/// strip for [`Edges::column_area`] (v local to the row's top line), its u-range, and the
/// sections by the row's top and bottom lines.
struct RowGeometry {
    edges: Edges,
    u_min: f64,
    u_max: f64,
    /// The section by the top line, empty (lo > hi) when the line misses the polygon.
    top: (f64, f64),
    /// The section by the bottom line, likewise.
    bottom: (f64, f64),
}

/// No section.
const NO_SECTION: (f64, f64) = (f64::INFINITY, f64::NEG_INFINITY);

/// A polygon edge a → b with what every row needs of it, computed once per polygon.
#[derive(Clone, Copy, Default)]
struct PolyEdge {
    a: DVec2,
    b: DVec2,
    y_lo: f64,
    y_hi: f64,
    /// du/dv (unused for a horizontal edge).
    dx_dy: f64,
    /// dv/du (unused for a vertical edge).
    dy_dx: f64,
}

impl PolyEdge {
    fn new(a: DVec2, b: DVec2) -> Self {
        Self {
            a,
            b,
            y_lo: min_f(a.y, b.y),
            y_hi: max_f(a.y, b.y),
            dx_dy: (b.x - a.x) / (b.y - a.y),
            dy_dx: (b.y - a.y) / (b.x - a.x),
        }
    }
}

/// Widens an interval (possibly empty) by `x`.
#[inline]
fn include(range: &mut (f64, f64), x: f64) {
    range.0 = min_f(range.0, x);
    range.1 = max_f(range.1, x);
}

impl RowGeometry {
    /// No row yet.
    fn empty() -> Self {
        Self {
            edges: Edges {
                items: [[0.0; 5]; MAX_POINTS + 1],
                len: 0,
            },
            u_min: f64::INFINITY,
            u_max: f64::NEG_INFINITY,
            top: NO_SECTION,
            bottom: NO_SECTION,
        }
    }

    /// The strip of the polygon `p` (grid units, orientation `sign` = ±1) between the lines
    /// v = row and v = row + 1, into `self` (one buffer for all rows: no copy, no zeroing
    /// per row). Its boundary is each polygon edge clipped to the row (with the polygon's
    /// orientation) plus the polygon's sections along the two lines, traversed as the
    /// polygon's orientation requires; the top one lies at local v = 0, where −∮ v du has
    /// nothing to add, so only the bottom one is kept (unless it is itself an edge of the
    /// polygon, which a convex polygon then has no part below).
    fn fill(&mut self, p: &[PolyEdge], row: f64, sign: f64) {
        let g = self;
        g.edges.len = 0;
        g.u_min = f64::INFINITY;
        g.u_max = f64::NEG_INFINITY;
        g.top = NO_SECTION;
        g.bottom = NO_SECTION;
        let (y0, y1) = (row, row + 1.0);
        let mut bottom_is_edge = false;
        for e in p {
            let (a, b) = (e.a, e.b);
            if e.y_hi < y0 || e.y_lo > y1 {
                continue;
            }
            if a.y == b.y {
                let v = a.y - row;
                g.u_min = min_f(g.u_min, min_f(a.x, b.x));
                g.u_max = max_f(g.u_max, max_f(a.x, b.x));
                if a.y == y0 {
                    include(&mut g.top, a.x);
                    include(&mut g.top, b.x);
                } else if a.y == y1 {
                    include(&mut g.bottom, a.x);
                    include(&mut g.bottom, b.x);
                    bottom_is_edge |= a.x != b.x;
                }
                if a.x != b.x && v != 0.0 {
                    g.edges.push_line(a.x, b.x, v, 0.0);
                }
                continue;
            }
            // x on the edge at height y, exact at its ends.
            let x_at = |y: f64| {
                if y == a.y {
                    a.x
                } else if y == b.y {
                    b.x
                } else {
                    a.x + (y - a.y) * e.dx_dy
                }
            };
            let (ya, yb) = (a.y.clamp(y0, y1), b.y.clamp(y0, y1));
            let (xa, xb) = (x_at(ya), x_at(yb));
            g.u_min = min_f(g.u_min, min_f(xa, xb));
            g.u_max = max_f(g.u_max, max_f(xa, xb));
            for (x, y) in [(xa, ya), (xb, yb)] {
                if y == y0 {
                    include(&mut g.top, x);
                }
                if y == y1 {
                    include(&mut g.bottom, x);
                }
            }
            if xa != xb {
                let v_left = if xa < xb { ya } else { yb } - row;
                g.edges.push_line(xa, xb, v_left, e.dy_dx);
            }
        }
        let (lo, hi) = g.bottom;
        if !bottom_is_edge && hi > lo {
            // Positive orientation runs along the bottom line towards −u (as a unit square
            // (0,0) → (1,0) → (1,1) → (0,1) does), negative towards +u.
            let (from, to) = if sign > 0.0 { (hi, lo) } else { (lo, hi) };
            g.edges.push_line(from, to, 1.0, 0.0);
        }
    }
}

/// A strip's edges that contribute to −∮ v du, each as [u_left, u_right, v_left, slope,
/// sign] (sign: −1 for an edge running towards +u, whose −∮ is −∫ du), so a column's area
/// costs no division.
struct Edges {
    items: [[f64; 5]; MAX_POINTS + 1],
    len: usize,
}

impl Edges {
    /// Adds the segment from u = `from` to u = `to` (≠ `from`) of a line of `slope`, at local
    /// v = `v_left` at its left end.
    #[inline]
    fn push_line(&mut self, from: f64, to: f64, v_left: f64, slope: f64) {
        if self.len == self.items.len() {
            return;
        }
        let (l, r, sign) = if from < to {
            (from, to, -1.0)
        } else {
            (to, from, 1.0)
        };
        self.items[self.len] = [l, r, v_left, slope, sign];
        self.len += 1;
    }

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
        || !crate::geometry::is_convex(polygon)
    {
        return None;
    }
    // Rows run across the polygon's shorter extent: every row costs its set-up, and the
    // boundary cells are the same either way. A tall polygon is cut into columns: the grid
    // is transposed (grid rows are texture columns) and the reads map back.
    let bb_uv = crate::geometry::bounding_box(polygon);
    let transposed = bb_uv.height() > bb_uv.width();
    let s = pow2(k);
    // The dual grid's square (j, c) spans texel centres j … j+1 and c … c+1.
    let offset = if dual { 0.5 } else { 0.0 };
    let mut pts = [DVec2::ZERO; MAX_POINTS];
    for (q, p) in pts.iter_mut().zip(polygon) {
        let p = if transposed { DVec2::new(p.y, p.x) } else { *p };
        *q = p * s - offset;
    }
    let pts = &pts[..n];
    let bb = crate::geometry::bounding_box(pts);
    let (r0, r1) = (floor_f(bb.v_min), ceil_f(bb.v_max));
    // The points are finite (checked above), so the comparison is too.
    if r1 - r0 > MAX_ROWS as f64 {
        return None;
    }
    // About the first point: a tiny polygon far from the origin keeps its area's precision
    // (the absolute shoelace cancels terms of the coordinates' size).
    let signed = {
        let o = pts[0];
        let mut twice = 0.0;
        for i in 1..n - 1 {
            twice += (pts[i] - o).perp_dot(pts[i + 1] - o);
        }
        0.5 * twice
    };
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
    if signed == 0.0 {
        return Some(out);
    }
    let grid = Grid {
        pyramid,
        k,
        side: 1i64 << k,
        transposed,
        wrap_rows: if transposed { wrap_u } else { wrap_v },
        wrap_cols: if transposed { wrap_v } else { wrap_u },
        wrap_u,
        wrap_v,
    };
    let (row0, rows) = (r0 as i64, (r1 - r0) as usize);
    visitor.piece(
        grid.rect(
            (bb.u_min + offset) / s,
            (bb.v_min + offset) / s,
            (bb.u_max + offset) / s,
            (bb.v_max + offset) / s,
        ),
        1.0,
    );
    // One cell (or one square between texel centres) holds the whole polygon: a magnified
    // footprint, the common case near the camera. Its integral is the polygon's area (or
    // its four tent moments) at once, without the rows.
    let c0 = floor_f(bb.u_min);
    if rows == 1 && ceil_f(bb.u_max) - c0 <= 1.0 {
        let (row, col) = (row0, c0 as i64);
        if !dual {
            let a = signed.abs();
            let (r, c, color) = grid.read(row, col);
            visitor.partial_cell(k, r, c, a * inv_s2, color);
            out.weighted = color.as_dvec4() * (a * inv_s2);
            out.cells_read = 1;
            out.boundary_cells = 1;
            return Some(out);
        }
        let [m0, ms, mt, mst] = polygon_moments(pts, DVec2::new(c0, row0 as f64)).map(|m| m * sign);
        for (dr, dc, w) in [
            (0, 0, m0 - ms - mt + mst),
            (0, 1, ms - mst),
            (1, 0, mt - mst),
            (1, 1, mst),
        ] {
            let (r, c, color) = grid.read(row + dr, col + dc);
            visitor.partial_cell(k, r, c, w * inv_s2, color);
            out.weighted += color.as_dvec4() * (w * inv_s2);
        }
        out.cells_read = 4;
        out.boundary_cells = 1;
        return Some(out);
    }
    SPANS.with_borrow_mut(|spans| {
        spans.clear();
        let mut boundary = DVec4::ZERO;
        let mut g = RowGeometry::empty();
        let mut poly = [PolyEdge::default(); MAX_POINTS];
        for (i, e) in poly.iter_mut().enumerate().take(n) {
            *e = PolyEdge::new(pts[i], pts[(i + 1) % n]);
        }
        let poly = &poly[..n];
        // Bilinear boundary runs: per texel column of the run, the weights of the texels in
        // the rows above and below (zeroed again as they are read).
        let mut weights = [[0.0f64; 2]; 64];
        for j in 0..rows {
            let row = row0 + j as i64;
            g.fill(poly, row as f64, sign);
            if g.edges.len == 0 || g.u_max <= g.u_min {
                spans.push((0, 0));
                continue;
            }
            let (c_first, c_end) = (floor_f(g.u_min) as i64, ceil_f(g.u_max) as i64);
            // The inner span [lo, hi): covered for the whole row height.
            // (An empty section makes the bounds cross, so no span either.)
            let (lo, hi) = {
                let (top, bottom) = (g.top, g.bottom);
                let lo = max_f(top.0, bottom.0);
                let hi = min_f(top.1, bottom.1);
                if hi - lo >= 1.0 {
                    let (lo, hi) = (ceil_f(lo) as i64, floor_f(hi) as i64);
                    if hi > lo { (lo, hi) } else { (c_end, c_end) }
                } else {
                    (c_end, c_end)
                }
            };
            spans.push((lo, hi));
            let edges = &g.edges;
            let left = c_first..lo.min(c_end);
            let right = hi.max(c_first).max(lo.min(c_end))..c_end;
            if !dual {
                for col in left.chain(right) {
                    let c0 = col as f64;
                    // Rounding can leave a sliver a hair outside [0, 1] cell.
                    let a = (edges.column_area(c0, c0 + 1.0) * sign).clamp(0.0, 1.0);
                    if a > 0.0 {
                        let (r, c, color) = grid.read(row, col);
                        visitor.partial_cell(k, r, c, a * inv_s2, color);
                        boundary += color.as_dvec4() * a;
                        out.cells_read += 1;
                        out.boundary_cells += 1;
                    }
                }
                continue;
            }
            for run in [left, right] {
                if run.is_empty() {
                    continue;
                }
                // ∬ of each bilinear patch: its four corner texels by their tent moments (s
                // along the grid's columns, t along its rows, whichever texture axes they
                // are). Neighbouring squares share two texels, so the weights are gathered per
                // texel first and each texel is read once.
                let (first, len) = (run.start, (run.end - run.start) as usize);
                let buffered = len < weights.len();
                for col in run {
                    let [m0, ms, mt, mst] = edges.column_moments(col as f64).map(|m| m * sign);
                    if m0 <= 0.0 || m0.is_nan() {
                        continue;
                    }
                    out.boundary_cells += 1;
                    let tent = [
                        (0, 0, m0 - ms - mt + mst),
                        (0, 1, ms - mst),
                        (1, 0, mt - mst),
                        (1, 1, mst),
                    ];
                    if buffered {
                        let i = (col - first) as usize;
                        for (dr, dc, w) in tent {
                            weights[i + dc as usize][dr as usize] += w;
                        }
                        continue;
                    }
                    for (dr, dc, w) in tent {
                        let (r, c, color) = grid.read(row + dr, col + dc);
                        visitor.partial_cell(k, r, c, w * inv_s2, color);
                        boundary += color.as_dvec4() * w;
                        out.cells_read += 1;
                    }
                }
                if buffered {
                    for (i, w) in weights[..=len].iter_mut().enumerate() {
                        for (dr, wt) in w.iter_mut().enumerate() {
                            if *wt != 0.0 {
                                let (r, c, color) = grid.read(row + dr as i64, first + i as i64);
                                visitor.partial_cell(k, r, c, *wt * inv_s2, color);
                                boundary += color.as_dvec4() * *wt;
                                out.cells_read += 1;
                                *wt = 0.0;
                            }
                        }
                    }
                }
            }
        }
        out.weighted += boundary * inv_s2;
        let ctx = Cover {
            grid: &grid,
            inv_s2,
            spans: &spans[..],
            row0,
            dual,
        };
        ctx.cover(0, rows, i64::MIN, i64::MAX, visitor, &mut out);
    });
    Some(out)
}

/// The moments ∬ 1, ∬ s, ∬ t, ∬ s·t of a polygon in coordinates s, t relative to `origin`
/// (signed by its orientation), by Green's theorem over its edges, summed about its first
/// point and moved back so that a tiny polygon keeps its precision.
pub(crate) fn polygon_moments(polygon: &[DVec2], origin: DVec2) -> [f64; 4] {
    let o = polygon[0];
    let mut m = [0.0; 4];
    for i in 0..polygon.len() {
        let (p, q) = (polygon[i] - o, polygon[(i + 1) % polygon.len()] - o);
        let cross = p.x * q.y - q.x * p.y;
        m[0] += cross;
        m[1] += (p.x + q.x) * cross;
        m[2] += (p.y + q.y) * cross;
        m[3] += (p.x * q.y + 2.0 * p.x * p.y + 2.0 * q.x * q.y + q.x * p.y) * cross;
    }
    let (a, mx, my, mxy) = (m[0] / 2.0, m[1] / 6.0, m[2] / 6.0, m[3] / 24.0);
    let d = o - origin;
    [
        a,
        mx + d.x * a,
        my + d.y * a,
        mxy + d.x * my + d.y * mx + d.x * d.y * a,
    ]
}

/// The level-k grid as the rows see it: possibly transposed, wrapped cell by cell.
struct Grid<'a> {
    pyramid: &'a Pyramid,
    k: u32,
    side: i64,
    /// Grid rows are texture columns (and grid columns texture rows).
    transposed: bool,
    /// The wrap mode along the grid's rows index (v, or u when transposed).
    wrap_rows: WrapMode,
    /// The wrap mode along the grid's column index.
    wrap_cols: WrapMode,
    wrap_u: WrapMode,
    wrap_v: WrapMode,
}

impl Grid<'_> {
    /// The texture's (row, column) and colour of grid cell (`row`, `col`), wrapped.
    #[inline]
    fn read(&self, row: i64, col: i64) -> (u32, u32, glam::Vec4) {
        let (a, b) = (
            wrap_cell(self.wrap_rows, row, self.side),
            wrap_cell(self.wrap_cols, col, self.side),
        );
        let (r, c) = if self.transposed { (b, a) } else { (a, b) };
        (r, c, self.pyramid.cell(self.k, r, c))
    }

    /// A rectangle given in grid axes (u along grid columns), in texture axes.
    #[inline]
    fn rect(&self, u0: f64, v0: f64, u1: f64, v1: f64) -> Rect {
        if self.transposed {
            Rect::new(v0, u0, v1, u1)
        } else {
            Rect::new(u0, v0, u1, v1)
        }
    }
}

/// The inner staircase: row spans and how to read them.
struct Cover<'a> {
    grid: &'a Grid<'a>,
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
    fn partial_cell(&mut self, level: u32, row: u32, col: u32, area: f64, color: glam::Vec4) {
        self.inner.partial_cell(level, row, col, area, color);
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
                let g = self.grid;
                let s = g.side as f64;
                let (u0, v0, u1, v1) = (
                    lo_max as f64 / s,
                    (self.row0 + a as i64) as f64 / s,
                    hi_min as f64 / s,
                    (self.row0 + b as i64) as f64 / s,
                );
                let rect = g.rect(u0, v0, u1, v1);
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
                    let (du, dv) = (du / s, dv / s);
                    let r = g.rect(u0 + du, v0 + dv, u1 + du, v1 + dv);
                    let mut v = Scaled {
                        inner: &mut *visitor,
                        scale,
                    };
                    if let Ok(i) = integrate(g.pyramid, r, g.k, g.wrap_u, g.wrap_v, &mut v) {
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
                    // The squares lo … hi−1 weigh texels lo … hi of the rows above and below
                    // them ¼, ½, …, ½, ¼.
                    let g = self.grid;
                    for r in [row, row + 1] {
                        for col in [lo, hi] {
                            let (tr, tc, color) = g.read(r, col);
                            let w = 0.25 * self.inv_s2;
                            visitor.partial_cell(g.k, tr, tc, w, color);
                            out.weighted += color.as_dvec4() * w;
                        }
                        out.cells_read += 2;
                        if hi > lo + 1 {
                            self.run(r, lo + 1, hi, 0.5, visitor, out);
                        }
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
        let g = self.grid;
        if g.transposed {
            // A texture column: one read per cell.
            for col in lo..hi {
                let (r, c, color) = g.read(row, col);
                visitor.partial_cell(g.k, r, c, weight * self.inv_s2, color);
                out.weighted += color.as_dvec4() * (weight * self.inv_s2);
            }
            out.cells_read += (hi - lo).max(0) as u64;
            out.inner_pieces += 1;
            return;
        }
        let side = g.side;
        let wrow = wrap_cell(g.wrap_v, row, side);
        let cells = g.pyramid.row(g.k, wrow);
        let mut start = lo;
        while start < hi {
            let period = start.div_euclid(side);
            let end = hi.min((period + 1) * side);
            let count = (end - start) as usize;
            // The period's cells, as a contiguous range of the level row (mirrored periods
            // run backwards, which the sum does not see; clamp-to-edge repeats one cell).
            let (c0, c1, times) = match (g.wrap_u, period) {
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
            visitor.whole_strip(g.k, wrow, c0 as u32..c1 as u32, sum);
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
                crate::footprint::fragments::exact_polygon_integral(&p, &q, k, w, w, 1 << 20)
                    .unwrap();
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
