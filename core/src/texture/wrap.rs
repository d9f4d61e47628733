//! Texture coordinates outside `[0, 1)`: glTF's three wrap modes, for single lookups and for
//! splitting an integration interval into in-range pieces.

use crate::fastmath::{ceil_f, floor_f};

/// How a texture continues outside `[0, 1)` (glTF sampler `wrapS` / `wrapT`).
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize,
)]
pub enum WrapMode {
    /// The texture tiles: T(x) = T(x − ⌊x⌋). glTF's default (10497).
    #[default]
    Repeat,
    /// Every other tile is mirrored: T(x) = T(1 − (x − n)) on odd tiles n (33648).
    MirroredRepeat,
    /// The edge texel continues forever (33071).
    ClampToEdge,
}

impl WrapMode {
    /// The glTF sampler constant for this mode.
    pub fn gltf_code(self) -> u32 {
        match self {
            WrapMode::Repeat => 10497,
            WrapMode::MirroredRepeat => 33648,
            WrapMode::ClampToEdge => 33071,
        }
    }

    /// Maps an integer texel index (given as an `f64` so that huge or negative values do not
    /// overflow) into `0..n`. A non-finite index maps to 0.
    #[inline]
    pub fn wrap_index(self, index: f64, n: u32) -> u32 {
        // Most lookups land inside the texture: skip the f64 remainder (a libm `fmod` call,
        // measured at 7 % of a shaded pass) for them.
        if index >= 0.0 && index < n as f64 {
            return index as u32;
        }
        // Repeating uvs (tiled floors) put most taps outside: integer remainders are an order
        // of magnitude cheaper than f64 `rem_euclid` for every index an i64 can hold exactly.
        if index.abs() < 4.0e15 {
            let i = index as i64;
            let n = n as i64;
            let w = match self {
                WrapMode::Repeat => i.rem_euclid(n),
                WrapMode::MirroredRepeat => {
                    let m = i.rem_euclid(2 * n);
                    if m >= n { 2 * n - 1 - m } else { m }
                }
                WrapMode::ClampToEdge => i.clamp(0, n - 1),
            };
            return w as u32;
        }
        if !index.is_finite() {
            return 0;
        }
        let n_f = n as f64;
        let i = match self {
            WrapMode::Repeat => index.rem_euclid(n_f),
            WrapMode::MirroredRepeat => {
                let m = index.rem_euclid(2.0 * n_f);
                if m >= n_f { 2.0 * n_f - 1.0 - m } else { m }
            }
            WrapMode::ClampToEdge => index.clamp(0.0, n_f - 1.0),
        };
        (i as u32).min(n - 1)
    }

    /// The whole number of periods to subtract from coordinates near `x` without changing
    /// the texture: a multiple of one period for repeat, of two for mirrored repeat (odd
    /// periods are mirrored), none for clamp-to-edge, and none for a non-finite `x`.
    /// `rounding` says which multiple; see [`PeriodRounding`] for which caller wants which.
    #[inline]
    pub fn period_shift(self, x: f64, rounding: PeriodRounding) -> f64 {
        if !x.is_finite() {
            return 0.0;
        }
        let whole = |t: f64| match rounding {
            PeriodRounding::Down => floor_f(t),
            PeriodRounding::Nearest => t.round(),
        };
        match self {
            WrapMode::Repeat => whole(x),
            WrapMode::MirroredRepeat => 2.0 * whole(x * 0.5),
            WrapMode::ClampToEdge => 0.0,
        }
    }

    /// Maps a coordinate into `[0, 1]` for point lookups.
    #[inline]
    pub fn wrap_coord(self, x: f64) -> f64 {
        match self {
            WrapMode::Repeat => x - floor_f(x),
            WrapMode::MirroredRepeat => {
                let m = x.rem_euclid(2.0);
                if m > 1.0 { 2.0 - m } else { m }
            }
            WrapMode::ClampToEdge => x.clamp(0.0, 1.0),
        }
    }
}

/// Which whole number of periods [`WrapMode::period_shift`] takes: the two callers want
/// different ones, for the reasons given here.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PeriodRounding {
    /// The multiple at or below `x` (⌊x⌋ for repeat): the fragment filters move the quad so
    /// that its centre lies in the first period, `[0, 1)` (or `[0, 2)` mirrored), where most
    /// fragments then need no wrap split.
    Down,
    /// The nearest multiple (ties away from zero): the closed form moves the polygon's first
    /// point within half a period of the origin and never farther from it than it was, which
    /// keeps its antiderivatives small, and x − round(x) is exact, so a tiny polygon keeps
    /// every bit of its shape.
    Nearest,
}

/// One in-range piece of a 1-D interval: the interval `[lo, hi) ⊆ [0, 1]` of the texture,
/// counted `scale` times. The integral over the original interval is
/// Σ scale · ∫_{lo}^{hi} T.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Piece1d {
    /// Start in unit texture coordinates, inside `[0, 1]`.
    pub lo: f64,
    /// End in unit texture coordinates, inside `[0, 1]`, `hi > lo`.
    pub hi: f64,
    /// How many times the piece counts (whole periods, or the stretch of a clamp overhang).
    pub scale: f64,
}

/// Splits `[a, b)` into in-range pieces under `mode`; `edge_width` is the width of one cell on
/// the level being integrated (2^-k), used for the clamp-to-edge overhang, which integrates
/// the edge column: ∫ over an overhang of length L = L · T(edge cell) = (L / w) · ∫ over the
/// edge cell of width w.
///
/// At most three pieces carry a non-unit `scale`-free part: a partial first period, a
/// whole-period piece `[0, 1)` with scale = the number of whole periods, and a partial last
/// period; mirrored periods integrate the same as plain ones over a whole period, so whole
/// periods are merged in both repeat modes. Requires finite `a < b`.
pub fn split_interval(a: f64, b: f64, mode: WrapMode, edge_width: f64) -> Pieces1d {
    debug_assert!(a.is_finite() && b.is_finite() && a < b);
    let mut out = Pieces1d::default();
    match mode {
        WrapMode::ClampToEdge => {
            if a < 0.0 {
                let len = b.min(0.0) - a;
                out.push(Piece1d {
                    lo: 0.0,
                    hi: edge_width,
                    scale: len / edge_width,
                });
            }
            let (lo, hi) = (a.max(0.0), b.min(1.0));
            if lo < hi {
                out.push(Piece1d { lo, hi, scale: 1.0 });
            }
            if b > 1.0 {
                let len = b - a.max(1.0);
                out.push(Piece1d {
                    lo: 1.0 - edge_width,
                    hi: 1.0,
                    scale: len / edge_width,
                });
            }
        }
        WrapMode::Repeat | WrapMode::MirroredRepeat => {
            let first = floor_f(a);
            let last = (ceil_f(b) - 1.0).max(first);
            let mirror = mode == WrapMode::MirroredRepeat;
            let local = |tile: f64, lo: f64, hi: f64| -> Piece1d {
                // Beyond 2^52 a coordinate has no fraction and `ceil(b) − 1` rounds, so
                // `hi − tile` can reach 2 (found by fuzzing: a walk over v up to 1e16
                // overflowed its fixed-point span). Clamping keeps every piece in [0, 1];
                // at such coordinates the texture position is meaningless anyway.
                let (l, h) = ((lo - tile).clamp(0.0, 1.0), (hi - tile).clamp(0.0, 1.0));
                let odd = mirror && tile.rem_euclid(2.0) == 1.0;
                if odd {
                    Piece1d {
                        lo: 1.0 - h,
                        hi: 1.0 - l,
                        scale: 1.0,
                    }
                } else {
                    Piece1d {
                        lo: l,
                        hi: h,
                        scale: 1.0,
                    }
                }
            };
            if first == last {
                out.push(local(first, a, b));
            } else {
                // Partial (or whole) first period.
                out.push(local(first, a, first + 1.0));
                let whole = last - first - 1.0;
                if whole > 0.0 {
                    out.push(Piece1d {
                        lo: 0.0,
                        hi: 1.0,
                        scale: whole,
                    });
                }
                out.push(local(last, last, b));
            }
        }
    }
    out
}

/// Up to three [`Piece1d`]s, without a heap allocation (this runs once per fragment).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Pieces1d {
    items: [Piece1d; 3],
    len: usize,
}

impl Default for Piece1d {
    fn default() -> Self {
        Self {
            lo: 0.0,
            hi: 0.0,
            scale: 0.0,
        }
    }
}

impl Pieces1d {
    /// Appends a piece; empty pieces are dropped because they integrate to zero.
    fn push(&mut self, p: Piece1d) {
        if p.hi > p.lo && p.scale > 0.0 {
            self.items[self.len] = p;
            self.len += 1;
        }
    }

    /// The pieces, in order along the axis.
    pub fn as_slice(&self) -> &[Piece1d] {
        &self.items[..self.len]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn period_shift_down_puts_the_coordinate_in_the_first_period() {
        use PeriodRounding::Down;
        assert_eq!(WrapMode::Repeat.period_shift(3.75, Down), 3.0);
        assert_eq!(WrapMode::Repeat.period_shift(-0.25, Down), -1.0);
        assert_eq!(WrapMode::MirroredRepeat.period_shift(3.75, Down), 2.0);
        assert_eq!(WrapMode::MirroredRepeat.period_shift(-0.25, Down), -2.0);
        assert_eq!(WrapMode::ClampToEdge.period_shift(3.75, Down), 0.0);
        for x in [-7.3, -0.5, 0.0, 0.999, 1.0, 12.6] {
            let r = x - WrapMode::Repeat.period_shift(x, Down);
            assert!((0.0..1.0).contains(&r), "{x} -> {r}");
            let m = x - WrapMode::MirroredRepeat.period_shift(x, Down);
            assert!((0.0..2.0).contains(&m), "{x} -> {m}");
        }
    }

    #[test]
    fn period_shift_nearest_brings_the_coordinate_within_half_a_period() {
        use PeriodRounding::Nearest;
        assert_eq!(WrapMode::Repeat.period_shift(3.75, Nearest), 4.0);
        assert_eq!(WrapMode::Repeat.period_shift(-0.25, Nearest), 0.0);
        assert_eq!(WrapMode::MirroredRepeat.period_shift(3.75, Nearest), 4.0);
        assert_eq!(WrapMode::MirroredRepeat.period_shift(2.9, Nearest), 2.0);
        assert_eq!(WrapMode::ClampToEdge.period_shift(3.75, Nearest), 0.0);
        for x in [-7.3, -0.5, 0.0, 0.999, 1.0, 12.6] {
            let r = x - WrapMode::Repeat.period_shift(x, Nearest);
            assert!(r.abs() <= 0.5 && r.abs() <= x.abs(), "{x} -> {r}");
            let m = x - WrapMode::MirroredRepeat.period_shift(x, Nearest);
            assert!(m.abs() <= 1.0 && m.abs() <= x.abs(), "{x} -> {m}");
        }
        // The shift is exact: a tiny offset from a far point survives to the last bit.
        let tiny = (2.0f64).powi(-30);
        let far = 1.0e6 + tiny;
        assert_eq!(far - WrapMode::Repeat.period_shift(far, Nearest), tiny);
    }

    #[test]
    fn period_shift_leaves_non_finite_coordinates_alone_and_keeps_the_texture() {
        for rounding in [PeriodRounding::Down, PeriodRounding::Nearest] {
            for wrap in [
                WrapMode::Repeat,
                WrapMode::MirroredRepeat,
                WrapMode::ClampToEdge,
            ] {
                for x in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                    assert_eq!(wrap.period_shift(x, rounding), 0.0);
                }
                for x in [-5.3, -0.7, 0.2, 2.6, 9.1] {
                    let shifted = x - wrap.period_shift(x, rounding);
                    assert!((wrap.wrap_coord(shifted) - wrap.wrap_coord(x)).abs() < 1e-12);
                }
            }
        }
    }

    fn total(pieces: &[Piece1d]) -> f64 {
        pieces.iter().map(|p| (p.hi - p.lo) * p.scale).sum()
    }

    #[test]
    fn index_wrapping() {
        assert_eq!(WrapMode::Repeat.wrap_index(-1.0, 4), 3);
        assert_eq!(WrapMode::Repeat.wrap_index(4.0, 4), 0);
        assert_eq!(WrapMode::MirroredRepeat.wrap_index(-1.0, 4), 0);
        assert_eq!(WrapMode::MirroredRepeat.wrap_index(4.0, 4), 3);
        assert_eq!(WrapMode::MirroredRepeat.wrap_index(8.0, 4), 0);
        assert_eq!(WrapMode::ClampToEdge.wrap_index(-7.0, 4), 0);
        assert_eq!(WrapMode::ClampToEdge.wrap_index(70.0, 4), 3);
        assert_eq!(WrapMode::Repeat.wrap_index(f64::NAN, 4), 0);
        assert_eq!(
            WrapMode::Repeat.wrap_index(1e300, 4),
            WrapMode::Repeat.wrap_index(1e300, 4)
        );
    }

    #[test]
    fn pieces_stay_in_the_unit_interval_beyond_2_pow_53() {
        // The fuzzer's input: v from 0.55 to 1.0276e16 under repeat.
        for mode in [WrapMode::Repeat, WrapMode::MirroredRepeat] {
            for b in [1.0276049799610366e16, 2f64.powi(53) + 2.0, 1e300] {
                let pieces = split_interval(0.5546870827707071, b, mode, 0.125);
                for p in pieces.as_slice() {
                    assert!(
                        0.0 <= p.lo && p.lo < p.hi && p.hi <= 1.0,
                        "{mode:?} {b}: {p:?}"
                    );
                }
            }
        }
    }

    #[test]
    fn pieces_preserve_length() {
        for mode in [WrapMode::Repeat, WrapMode::MirroredRepeat] {
            for (a, b) in [
                (0.2, 0.7),
                (-0.3, 0.4),
                (0.5, 3.25),
                (-1000.5, 1000.25),
                (1.0, 2.0),
            ] {
                let p = split_interval(a, b, mode, 0.25);
                let p = p.as_slice();
                assert!((total(p) - (b - a)).abs() < 1e-9, "{mode:?} {a} {b} {p:?}");
                for q in p {
                    assert!(0.0 <= q.lo && q.hi <= 1.0 && q.lo < q.hi, "{q:?}");
                }
            }
        }
    }

    #[test]
    fn mirror_flips_odd_tiles() {
        let p = split_interval(1.25, 1.5, WrapMode::MirroredRepeat, 0.25);
        assert_eq!(
            p.as_slice(),
            &[Piece1d {
                lo: 0.5,
                hi: 0.75,
                scale: 1.0
            }]
        );
        let p = split_interval(-0.25, 0.0, WrapMode::MirroredRepeat, 0.25);
        assert_eq!(
            p.as_slice(),
            &[Piece1d {
                lo: 0.0,
                hi: 0.25,
                scale: 1.0
            }]
        );
    }

    #[test]
    fn clamp_overhang_uses_edge_cell() {
        let p = split_interval(-0.5, 1.25, WrapMode::ClampToEdge, 0.125);
        let p = p.as_slice();
        assert_eq!(p.len(), 3);
        assert_eq!(
            p[0],
            Piece1d {
                lo: 0.0,
                hi: 0.125,
                scale: 4.0
            }
        );
        assert_eq!(
            p[1],
            Piece1d {
                lo: 0.0,
                hi: 1.0,
                scale: 1.0
            }
        );
        assert_eq!(
            p[2],
            Piece1d {
                lo: 0.875,
                hi: 1.0,
                scale: 2.0
            }
        );
        assert!((total(p) - 1.75).abs() < 1e-12);
    }
}
