//! What a texture's pixels are, found once per texture: the coarsest level whose cells are
//! uniform and whether those cells form a checkerboard ([`analyze`]). The closed-form filter
//! ([`crate::filter::closed_form`]) integrates checkerboards analytically and clips other
//! textures on the uniform level; the analysis reads only the pyramid, so it lives with it.

use glam::{DVec4, Vec4};

use crate::texture::pyramid::Pyramid;

/// A checkerboard found in a texture's pixels: level-`level` cells of two colours
/// alternating like a chessboard.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Checker {
    /// L: the pyramid level whose cells are the checks (2^L checks per side, L ≥ 1).
    pub level: u32,
    /// N: the texture's finest level (2^N texels per side), so a check is 2^(N−L) texels.
    pub finest_level: u32,
    /// The colour (linear premultiplied) of the checks whose row + column is even, among
    /// them the top-left one.
    pub even: Vec4,
    /// The colour (linear premultiplied) of the checks whose row + column is odd.
    pub odd: Vec4,
}

impl Checker {
    /// Checks per side of the texture, 2^L.
    pub fn checks_per_side(&self) -> u32 {
        1 << self.level
    }

    /// The side of one check in texels, 2^(N−L).
    pub fn check_size_texels(&self) -> u32 {
        1 << (self.finest_level - self.level)
    }

    /// The texture's mean colour, ½(even + odd) (the two colours cover equal areas).
    pub fn mean(&self) -> DVec4 {
        (self.even.as_dvec4() + self.odd.as_dvec4()) * 0.5
    }
}

/// What the closed-form filter knows about a texture's pixels (computed once per texture by
/// [`analyze`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TextureStructure {
    /// N: the pyramid's finest level.
    pub finest_level: u32,
    /// The coarsest level on which every cell is uniform (all its texels equal): 0 for a
    /// constant texture, N when neighbouring texels differ somewhere.
    pub uniform_level: u32,
    /// The checkerboard, when the uniform level's cells alternate between two colours.
    pub checker: Option<Checker>,
}

/// Finds the coarsest level whose cells are uniform at full resolution and whether its cells
/// form a checkerboard. Reads the pyramid's finest level (the texels; non-power-of-two images
/// are first resampled onto 2^N × 2^N area-exactly, as every filter sees them). Colours are
/// compared exactly, so a single changed texel (or a blurred edge) is not a checkerboard.
/// Cost: one pass over the texels at most, and it stops at the first level that is not
/// uniform (a photograph is rejected almost at once).
pub fn analyze(pyramid: &Pyramid) -> TextureStructure {
    let n = pyramid.finest_level();
    let texels = pyramid.level(n);
    let side = 1usize << n;
    // A cell's representative colour is its top-left texel; a uniform cell equals it
    // everywhere. The parent is uniform when its four children are and their colours agree.
    let rep = |level: u32, row: usize, col: usize| {
        let shift = n - level;
        texels[(row << shift) * side + (col << shift)]
    };
    let mut uniform_level = n;
    // Uniformity of the level below the one being tested; every texel is uniform, so the
    // finest level needs no flags.
    let mut flags: Option<Vec<bool>> = None;
    while uniform_level > 0 {
        let level = uniform_level - 1;
        let s = 1usize << level;
        let mut next = vec![false; s * s];
        let mut all = true;
        'cells: for row in 0..s {
            for col in 0..s {
                let fine = s * 2;
                let kids = [
                    (2 * row, 2 * col),
                    (2 * row, 2 * col + 1),
                    (2 * row + 1, 2 * col),
                    (2 * row + 1, 2 * col + 1),
                ];
                let first = rep(level + 1, kids[0].0, kids[0].1);
                let ok = kids.iter().all(|&(r, c)| {
                    flags.as_ref().is_none_or(|f| f[r * fine + c]) && rep(level + 1, r, c) == first
                });
                if !ok {
                    all = false;
                    break 'cells;
                }
                next[row * s + col] = true;
            }
        }
        if !all {
            break;
        }
        flags = Some(next);
        uniform_level = level;
    }
    let checker = (uniform_level >= 1)
        .then(|| {
            let s = 1usize << uniform_level;
            let even = rep(uniform_level, 0, 0);
            let odd = rep(uniform_level, 0, 1);
            let alternates = even != odd
                && (0..s).all(|row| {
                    (0..s).all(|col| {
                        let want = if (row + col).is_multiple_of(2) {
                            even
                        } else {
                            odd
                        };
                        rep(uniform_level, row, col) == want
                    })
                });
            alternates.then_some(Checker {
                level: uniform_level,
                finest_level: n,
                even,
                odd,
            })
        })
        .flatten();
    TextureStructure {
        finest_level: n,
        uniform_level,
        checker,
    }
}
