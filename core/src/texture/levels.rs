//! The arithmetic of the pyramid's levels: how deep a texture's pyramid goes and where each
//! level starts in its one allocation. It stands apart from [`super::pyramid`] so that the
//! texture's memory budget can count a pyramid's cells without the texture depending on
//! the pyramid (which is built from a texture).

/// The deepest level a pyramid may have: 2^13 = 8192 texels per side, 1.4 GB of texels.
/// Larger images are resampled down onto this level (area-exact, so means are kept).
pub const MAX_LEVEL: u32 = 13;

/// Index of the first cell of `level` in the single allocation: Σ_{j<level} 4^j.
#[inline]
pub const fn level_offset(level: u32) -> usize {
    ((1usize << (2 * level)) - 1) / 3
}

/// The level whose grid a `width_px × height_px` image is mapped onto: the smallest N with
/// 2^N ≥ both sides, capped at [`MAX_LEVEL`].
pub fn finest_level_for(width_px: u32, height_px: u32) -> u32 {
    let side = width_px.max(height_px).max(1);
    let n = 32 - (side - 1).leading_zeros();
    n.min(MAX_LEVEL)
}
