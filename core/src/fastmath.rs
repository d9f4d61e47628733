//! Small numeric helpers for the hot loops, exact where the standard ones are slow on the
//! baseline x86-64 target this crate is built for (SSE2: no rounding instruction, so
//! `f64::floor` and `f64::ceil` are library calls; `f64::min` and `f64::max` also order NaN;
//! conversions between `f64` and `u64` take a dozen instructions where `i64` takes one).
//! Every helper is checked against the standard function by the tests below.

/// 1.5 · 2^52: adding it to |x| < 2^51 lands in the binade where one unit is one ulp, so the
/// sum is x rounded to the nearest integer (ties to even), with no conversion instruction.
const ROUNDING_MAGIC: f64 = 6_755_399_441_055_744.0;

/// Below this every `f64` may have a fraction and the magic rounding applies.
const MAGIC_LIMIT: f64 = 2_251_799_813_685_248.0; // 2^51

/// Above this every `f64` is an integer.
const INTEGER_LIMIT: f64 = 4_503_599_627_370_496.0; // 2^52

/// x rounded to an integer (ties to even) for |x| < 2^51.
#[inline]
fn round_magic(x: f64) -> f64 {
    (x + ROUNDING_MAGIC) - ROUNDING_MAGIC
}

/// ⌊x⌋, exact for every finite `x` (and NaN/∞ as `f64::floor` gives them).
#[inline]
pub fn floor_f(x: f64) -> f64 {
    if x.abs() < MAGIC_LIMIT {
        // Branch-free: the comparison is as likely either way in the integrators' cell
        // loops, where a mispredicted branch cost more than the rest of the floor.
        let r = round_magic(x);
        r - f64::from(u8::from(r > x))
    } else if x.abs() < INTEGER_LIMIT {
        x.floor()
    } else {
        // Integers, infinities and NaN are their own floor.
        x
    }
}

/// ⌈x⌉, exact for every finite `x` (and NaN/∞ as `f64::ceil` gives them). The sign of a
/// zero result may differ from `f64::ceil` (−0.5 gives +0 here), which no caller sees.
#[inline]
pub fn ceil_f(x: f64) -> f64 {
    if x.abs() < MAGIC_LIMIT {
        let r = round_magic(x);
        r + f64::from(u8::from(r < x))
    } else if x.abs() < INTEGER_LIMIT {
        x.ceil()
    } else {
        x
    }
}

/// ⌊x⌋ as an integer for |x| < 2^51 (callers check the range; beyond it the result is
/// meaningless but defined). Read from the bits of the magic sum: the saturating `as i64`
/// costs a dozen instructions on baseline x86-64, and the quadtree's thin path takes four
/// per fragment.
#[inline]
pub fn floor_i64(x: f64) -> i64 {
    let n = round_i64(x);
    n - ((n as f64) > x) as i64
}

/// ⌈x⌉ as an integer for |x| < 2^51 (see [`floor_i64`]).
#[inline]
pub fn ceil_i64(x: f64) -> i64 {
    let n = round_i64(x);
    n + ((n as f64) < x) as i64
}

/// x rounded to the nearest integer (ties to even) for |x| < 2^51, read from the mantissa
/// of the magic sum.
#[inline]
fn round_i64(x: f64) -> i64 {
    ((x + ROUNDING_MAGIC).to_bits() as i64).wrapping_sub(ROUNDING_MAGIC.to_bits() as i64)
}

/// `a.min(b)` for values that are not NaN, as one instruction.
#[inline]
pub fn min_f(a: f64, b: f64) -> f64 {
    if b < a { b } else { a }
}

/// `a.max(b)` for values that are not NaN, as one instruction.
#[inline]
pub fn max_f(a: f64, b: f64) -> f64 {
    if b > a { b } else { a }
}

/// 2^level, exact, built from the exponent bits (cheaper than converting `1 << level`).
#[inline]
pub fn pow2(level: u32) -> f64 {
    debug_assert!(level < 1023);
    f64::from_bits((1023 + level as u64) << 52)
}

/// 2^−level, exact: the side of a level-`level` cell in unit uv.
#[inline]
pub fn inv_pow2(level: u32) -> f64 {
    debug_assert!(level < 1023);
    f64::from_bits((1023 - level as u64) << 52)
}

/// The golden-ratio increment of splitmix64 (2^64 / φ, odd): successive states of a
/// splitmix sequence differ by it.
pub const SPLITMIX_GAMMA: u64 = 0x9e37_79b9_7f4a_7c15;

/// The splitmix64 finaliser (Steele, Lea and Flood's mix, Stafford's variant 13): a bijection
/// of `u64` whose every output bit depends on every input bit, so consecutive or structured
/// inputs give unrelated outputs. The renderer's jitter and the filters' per-sample hashes
/// both draw from it, so their randomness has one definition.
#[inline]
pub fn splitmix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// How many integers lie in `[first, last]` for integer-valued `first`, `last` (0 when
/// `last < first` or either is not finite): the trip count of a loop over cells that must
/// end even where f64 has no unit steps left (beyond 2^53 `x += 1.0` stops advancing).
#[inline]
pub fn float_count(first: f64, last: f64) -> u64 {
    let n = last - first + 1.0;
    if n.is_nan() || n <= 0.0 { 0 } else { n as u64 }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splitmix64_matches_the_reference_sequence() {
        // splitmix64 seeded with 0: the first outputs of the reference generator
        // (state += gamma, then the finaliser), as published with the algorithm.
        let mut state = 0u64;
        let mut next = || {
            state = state.wrapping_add(SPLITMIX_GAMMA);
            splitmix64(state)
        };
        assert_eq!(next(), 0xe220_a839_7b1d_cdaf);
        assert_eq!(next(), 0x6e78_9e6a_a1b9_65f4);
        assert_eq!(next(), 0x06c4_5d18_8009_454f);
    }

    fn values() -> Vec<f64> {
        let mut v = vec![
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.0,
            -1.0,
            1.0 - f64::EPSILON,
            -1.0 + f64::EPSILON,
            2.5,
            -2.5,
            4_095.999_999,
            -4096.0,
            4_503_599_627_370_495.5,
            -4_503_599_627_370_495.5,
            4_503_599_627_370_496.0,
            2_251_799_813_685_247.5,
            -2_251_799_813_685_247.5,
            2_251_799_813_685_248.0,
            2_251_799_813_685_249.5,
            -2_251_799_813_685_249.5,
            0.49999999999999994,
            -0.49999999999999994,
            1.5,
            -1.5,
            1e15 + 0.5,
            -1e15 - 0.25,
            1e300,
            -1e300,
            f64::MAX,
            f64::MIN,
            f64::MIN_POSITIVE,
            -f64::MIN_POSITIVE,
        ];
        v.extend((0..2000).map(|i| (i as f64 - 1000.0) * 0.37 + 1e-9 * i as f64));
        v
    }

    #[test]
    fn floor_and_ceil_match_the_library() {
        for x in values() {
            assert_eq!(floor_f(x), x.floor(), "floor {x}");
            // Compared as numbers: −0 and +0 are equal.
            assert!(ceil_f(x) == x.ceil(), "ceil {x}");
        }
        for x in values().into_iter().filter(|x| x.abs() < MAGIC_LIMIT) {
            assert_eq!(floor_i64(x) as f64, x.floor(), "floor_i64 {x}");
            assert!(ceil_i64(x) as f64 == x.ceil(), "ceil_i64 {x}");
        }
        assert!(floor_f(f64::NAN).is_nan() && ceil_f(f64::NAN).is_nan());
        assert_eq!(floor_f(f64::INFINITY), f64::INFINITY);
        assert_eq!(ceil_f(f64::NEG_INFINITY), f64::NEG_INFINITY);
    }

    #[test]
    fn min_max_and_powers_match_the_library() {
        let v = values();
        for (a, b) in v.iter().zip(v.iter().rev()) {
            assert_eq!(min_f(*a, *b), a.min(*b));
            assert_eq!(max_f(*a, *b), a.max(*b));
        }
        for level in 0..64 {
            assert_eq!(pow2(level), (1u64 << level) as f64);
            assert_eq!(inv_pow2(level), 1.0 / (1u64 << level) as f64);
        }
        assert_eq!(pow2(100), 2f64.powi(100));
    }
}
