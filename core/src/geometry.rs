//! Plane geometry in unit texture coordinates, the lowest layer with [`crate::fastmath`]:
//! the axis-aligned [`Rect`] that fragments and walks are made of, a polygon's signed area,
//! convexity and bounding box, and one polygon clipper against axis-aligned lines, shared by
//! the footprint, the fragment cuts, the exact integral, its oracle and the closed form.

use glam::DVec2;

use crate::fastmath::{max_f, min_f, pow2};

/// An axis-aligned rectangle in unit texture coordinates, half-open on its max sides.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Rect {
    /// Left edge (inclusive).
    pub u_min: f64,
    /// Top edge (inclusive).
    pub v_min: f64,
    /// Right edge (exclusive).
    pub u_max: f64,
    /// Bottom edge (exclusive).
    pub v_max: f64,
}

impl Rect {
    /// A rectangle from its two corners.
    pub const fn new(u_min: f64, v_min: f64, u_max: f64, v_max: f64) -> Self {
        Self {
            u_min,
            v_min,
            u_max,
            v_max,
        }
    }

    /// Width × height (zero or positive for a valid rectangle).
    pub fn area(&self) -> f64 {
        (self.u_max - self.u_min) * (self.v_max - self.v_min)
    }

    /// Width along u.
    pub fn width(&self) -> f64 {
        self.u_max - self.u_min
    }

    /// Height along v.
    pub fn height(&self) -> f64 {
        self.v_max - self.v_min
    }

    /// True when all four coordinates are finite.
    pub fn is_finite(&self) -> bool {
        self.u_min.is_finite()
            && self.v_min.is_finite()
            && self.u_max.is_finite()
            && self.v_max.is_finite()
    }

    /// Perimeter measured in level-k cells, the unit of the cells-read bound.
    pub fn perimeter_in_cells(&self, k: u32) -> f64 {
        2.0 * (self.width() + self.height()) * pow2(k)
    }
}

/// The signed area of a polygon (shoelace), positive when its vertices run counter-clockwise
/// in a y-up frame.
pub fn polygon_area(points: &[DVec2]) -> f64 {
    let n = points.len();
    let mut twice = 0.0;
    for i in 0..n {
        let (p, q) = (points[i], points[(i + 1) % n]);
        twice += p.x * q.y - q.x * p.y;
    }
    0.5 * twice
}

/// Whether a polygon is convex (every turn the same way; collinear points allowed).
pub fn is_convex(polygon: &[DVec2]) -> bool {
    let n = polygon.len();
    let (mut pos, mut neg) = (false, false);
    for i in 0..n {
        let (a, b, c) = (polygon[i], polygon[(i + 1) % n], polygon[(i + 2) % n]);
        let turn = (b - a).perp_dot(c - b);
        pos |= turn > 0.0;
        neg |= turn < 0.0;
    }
    !(pos && neg)
}

/// The bounding box of a polygon (empty, with infinite bounds the wrong way round, for no
/// points).
#[inline]
pub fn bounding_box(polygon: &[DVec2]) -> Rect {
    let mut r = Rect::new(
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    );
    // The accumulators start infinite and never become NaN, so a NaN coordinate is skipped,
    // as `f64::min` would skip it.
    for p in polygon {
        r.u_min = min_f(r.u_min, p.x);
        r.v_min = min_f(r.v_min, p.y);
        r.u_max = max_f(r.u_max, p.x);
        r.v_max = max_f(r.v_max, p.y);
    }
    r
}

/// How many points a [`ClipPolygon`] holds. A convex polygon of up to 8 points (every
/// footprint quad, widened or not) clipped by a cell's four sides has at most 12; the margin
/// lets most non-convex ones through, and the rest are marked broken rather than cut short.
pub const CLIP_CAPACITY: usize = 20;

/// A small polygon for clipping by axis-aligned lines, without a heap allocation (a quad
/// clipped by a few lines stays small), of at most `N` points. A caller that knows a tighter
/// bound (the exact integral's small cut: 8 points and three cuts) names it, since the
/// points are zeroed whenever one is made.
#[derive(Clone, Copy, Debug)]
pub struct ClipPolygon<const N: usize = CLIP_CAPACITY> {
    pts: [DVec2; N],
    len: usize,
    broken: bool,
}

impl<const N: usize> ClipPolygon<N> {
    /// The polygon with `points`; one of more than `N` points keeps the first ones and is
    /// marked broken.
    pub fn new(points: &[DVec2]) -> Self {
        let len = points.len().min(N);
        let mut p = Self {
            pts: [DVec2::ZERO; N],
            len,
            broken: points.len() > N,
        };
        p.pts[..len].copy_from_slice(&points[..len]);
        p
    }

    /// The points, in order.
    pub fn points(&self) -> &[DVec2] {
        &self.pts[..self.len]
    }

    /// The points, writable (to move the polygon into a cell's own coordinates).
    pub fn points_mut(&mut self) -> &mut [DVec2] {
        &mut self.pts[..self.len]
    }

    /// How many points there are.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether there are no points.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Whether a clip produced more points than the capacity, so the points are not the
    /// clipped polygon; callers give up on it (the sum over the cells would be wrong).
    pub fn is_broken(&self) -> bool {
        self.broken
    }

    /// No points.
    pub const EMPTY: Self = Self {
        pts: [DVec2::ZERO; N],
        len: 0,
        broken: false,
    };

    fn push(&mut self, p: DVec2) {
        if self.len < N {
            self.pts[self.len] = p;
            self.len += 1;
        } else {
            self.broken = true;
        }
    }

    /// Both halves of [`ClipPolygon::clip`] at `c` in one pass: into `below` the part with
    /// coordinate `AXIS` ≤ `c`, into `above` the part ≥ `c` (both start empty). A point on
    /// the line goes to both, a crossing is put exactly on it; written into the caller's
    /// buffers, since returning two polygons copies them (the exact integral's small cut
    /// takes three splits per footprint).
    #[inline(always)]
    pub fn split<const AXIS: usize>(&self, c: f64, below: &mut Self, above: &mut Self) {
        below.broken |= self.broken;
        above.broken |= self.broken;
        let pts = self.points();
        let Some(&last) = pts.last() else {
            return;
        };
        let coord = |p: DVec2| if AXIS == 0 { p.x } else { p.y };
        let mut p = last;
        for &q in pts {
            // The edge p → q: its crossing, then q, in the polygon's order.
            let (a, b) = (coord(p), coord(q));
            if (a < c && b > c) || (a > c && b < c) {
                let t = (c - a) / (b - a);
                let x = if AXIS == 0 {
                    DVec2::new(c, p.y + (q.y - p.y) * t)
                } else {
                    DVec2::new(p.x + (q.x - p.x) * t, c)
                };
                below.push(x);
                above.push(x);
            }
            if b <= c {
                below.push(q);
            }
            if b >= c {
                above.push(q);
            }
            p = q;
        }
    }

    /// Sutherland–Hodgman against the half-plane where coordinate `axis` (0: x or u, 1: y or
    /// v) is ≥ `c` (`keep_above`) or ≤ `c`. Exact for any simple polygon against a
    /// half-plane (the zero-width bridges it may leave add nothing to areas or moments);
    /// crossings are put exactly on the line, so adjacent cells share them.
    pub fn clip(&self, axis: usize, c: f64, keep_above: bool) -> Self {
        let inside = |p: DVec2| {
            if keep_above {
                p[axis] >= c
            } else {
                p[axis] <= c
            }
        };
        let mut out = Self {
            broken: self.broken,
            ..Self::EMPTY
        };
        for i in 0..self.len {
            let (a, b) = (self.pts[i], self.pts[(i + 1) % self.len]);
            let (ia, ib) = (inside(a), inside(b));
            if ia {
                out.push(a);
            }
            if ia != ib {
                let t = (c - a[axis]) / (b[axis] - a[axis]);
                let mut q = a + (b - a) * t;
                q[axis] = c;
                out.push(q);
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounding_box_skips_nan_coordinates() {
        let b = bounding_box(&[
            DVec2::new(0.5, -1.0),
            DVec2::new(f64::NAN, 2.0),
            DVec2::new(-0.25, 0.0),
        ]);
        assert_eq!(b, Rect::new(-0.25, -1.0, 0.5, 2.0));
    }

    #[test]
    fn clipping_a_square_by_a_strip_keeps_the_strip_with_crossings_on_the_lines() {
        let square = [
            DVec2::new(0.0, 0.0),
            DVec2::new(2.0, 0.0),
            DVec2::new(2.0, 2.0),
            DVec2::new(0.0, 2.0),
        ];
        let strip = ClipPolygon::<CLIP_CAPACITY>::new(&square)
            .clip(1, 0.5, true)
            .clip(1, 1.25, false);
        assert!(!strip.is_broken());
        let b = bounding_box(strip.points());
        assert_eq!(b, Rect::new(0.0, 0.5, 2.0, 1.25));
        assert_eq!(polygon_area(strip.points()).abs(), 2.0 * 0.75);
    }

    #[test]
    fn a_polygon_too_long_for_the_capacity_is_broken_not_cut_short() {
        // A comb of teeth crossing y = 0.5: clipping it keeps two points per tooth edge.
        let mut comb = Vec::new();
        for i in 0..11 {
            comb.push(DVec2::new(i as f64, 0.0));
            comb.push(DVec2::new(i as f64 + 0.5, 1.0));
        }
        comb.push(DVec2::new(11.0, -1.0));
        comb.push(DVec2::new(0.0, -1.0));
        assert!(ClipPolygon::<CLIP_CAPACITY>::new(&comb).is_broken());
        let few = &comb[..CLIP_CAPACITY];
        assert!(!ClipPolygon::<CLIP_CAPACITY>::new(few).is_broken());
        assert!(
            ClipPolygon::<CLIP_CAPACITY>::new(few)
                .clip(1, 0.5, false)
                .is_broken()
        );
    }
}
