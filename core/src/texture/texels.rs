//! How a texture's texels are stored: as the linear premultiplied `f32` values every filter
//! averages, or, for an 8-bit image at its own size, as the image's own straight-alpha bytes
//! with a 256-entry decode table per channel kind.
//!
//! The 8-bit form is exact, not an approximation: the f32 texel the old conversion made from
//! a byte quadruple `(r, g, b, a)` was `(C[r]·A[a], C[g]·A[a], C[b]·A[a], A[a])`, with `C` the
//! sRGB (or identity) decode of `byte / 255` and `A` the alpha `byte / 255`, each a function
//! of one byte. [`Decode8`] holds `C` and `A` as computed by that very conversion, and
//! [`Texels::get`] does the same one multiplication per channel, so every texel read from
//! the 8-bit form is the same float, bit for bit. A 16384² RGBA8 image then takes 1 GiB
//! instead of 4 GiB (docs/benchmarks.md, *Memory*).

use glam::Vec4;

use crate::texture::ColorSpace;

/// How a texture stores its texels, and so how many bytes each one takes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum TexelStorage {
    /// Linear premultiplied RGBA `f32`: 16 bytes a texel (float and 16-bit images, textures
    /// reduced to fit, procedural and generated ones).
    LinearF32,
    /// The source's straight-alpha RGBA bytes, decoded on read through [`Decode8`]: 4 bytes a
    /// texel (8-bit images at their own size; grey and RGB are widened to RGBA on load).
    Rgba8,
}

impl TexelStorage {
    /// Bytes one texel takes in this storage.
    pub const fn bytes_per_texel(self) -> u64 {
        match self {
            TexelStorage::LinearF32 => std::mem::size_of::<Vec4>() as u64,
            TexelStorage::Rgba8 => 4,
        }
    }
}

/// The two 256-entry tables that turn a straight-alpha byte quadruple into the linear
/// premultiplied texel the f32 conversion gives: `colour[b]` for a colour byte, `alpha[b]`
/// for the alpha byte.
#[derive(Debug)]
pub struct Decode8 {
    /// The linear value of a colour byte: [`super::srgb_to_linear_fast`] of `b / 255` for
    /// sRGB, `b / 255` itself for linear data, cleaned as every decoded value is.
    pub colour: [f32; 256],
    /// The alpha of an alpha byte, `b / 255` (alpha is always linear).
    pub alpha: [f32; 256],
}

impl Decode8 {
    /// The table of `space`, built once from the same per-value conversion
    /// (the module's `decode_rgb`) that f32 textures go through.
    pub fn of(space: ColorSpace) -> &'static Decode8 {
        static SRGB: std::sync::OnceLock<Decode8> = std::sync::OnceLock::new();
        static LINEAR: std::sync::OnceLock<Decode8> = std::sync::OnceLock::new();
        let cell = match space {
            ColorSpace::Srgb => &SRGB,
            ColorSpace::Linear => &LINEAR,
        };
        cell.get_or_init(|| {
            let mut colour = [0.0f32; 256];
            let mut alpha = [0.0f32; 256];
            for b in 0..256 {
                let v = b as f32 / 255.0;
                let d = super::decode_rgb(&[v, v, v, v], space);
                colour[b] = d.x;
                alpha[b] = d.w;
            }
            Decode8 { colour, alpha }
        })
    }

    /// The linear premultiplied texel of straight-alpha bytes `p`: the premultiply of
    /// [`super::premultiply`], one multiplication per colour channel.
    #[inline]
    pub fn texel(&self, p: [u8; 4]) -> Vec4 {
        let a = self.alpha[p[3] as usize];
        Vec4::new(
            self.colour[p[0] as usize] * a,
            self.colour[p[1] as usize] * a,
            self.colour[p[2] as usize] * a,
            a,
        )
    }
}

/// A texture's texel buffer in one of its two forms.
#[derive(Clone, Debug)]
pub(crate) enum TexelBuffer {
    /// Linear premultiplied texels.
    Linear(Vec<Vec4>),
    /// Straight-alpha RGBA bytes (four a texel; the length is a multiple of four) and the
    /// table of the colour space their colour bytes are in.
    Rgba8(Vec<u8>, &'static Decode8),
}

impl TexelBuffer {
    pub(crate) fn view(&self) -> Texels<'_> {
        match self {
            TexelBuffer::Linear(t) => Texels::Linear(t),
            TexelBuffer::Rgba8(b, table) => Texels::Rgba8(b.as_chunks::<4>().0, table),
        }
    }
}

/// A read-only run of texels (a whole texture, a row, a level), whatever their storage: each
/// read gives the linear premultiplied `f32` texel. Equality compares those values.
#[derive(Clone, Copy)]
pub enum Texels<'a> {
    /// Linear premultiplied texels, read as they are.
    Linear(&'a [Vec4]),
    /// Straight-alpha RGBA bytes, read through their table.
    Rgba8(&'a [[u8; 4]], &'static Decode8),
}

impl<'a> Texels<'a> {
    /// The number of texels.
    #[inline]
    pub fn len(&self) -> usize {
        match self {
            Texels::Linear(t) => t.len(),
            Texels::Rgba8(b, _) => b.len(),
        }
    }

    /// Whether there are none.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The storage these texels are in.
    pub fn storage(&self) -> TexelStorage {
        match self {
            Texels::Linear(_) => TexelStorage::LinearF32,
            Texels::Rgba8(..) => TexelStorage::Rgba8,
        }
    }

    /// Texel `i` as linear premultiplied RGBA.
    ///
    /// # Panics
    /// If `i` is out of range, like a slice index.
    #[inline]
    pub fn get(&self, i: usize) -> Vec4 {
        match self {
            Texels::Linear(t) => t[i],
            Texels::Rgba8(b, table) => table.texel(b[i]),
        }
    }

    /// The texels in `range`.
    pub fn slice(&self, range: std::ops::Range<usize>) -> Texels<'a> {
        match *self {
            Texels::Linear(t) => Texels::Linear(&t[range]),
            Texels::Rgba8(b, table) => Texels::Rgba8(&b[range], table),
        }
    }

    /// Writes the texels into `out` (of the same length) as linear premultiplied RGBA: a
    /// level or a row read as f32 in one call.
    ///
    /// # Panics
    /// If the lengths differ.
    pub fn copy_into(&self, out: &mut [Vec4]) {
        match self {
            Texels::Linear(t) => out.copy_from_slice(t),
            Texels::Rgba8(b, table) => {
                assert_eq!(b.len(), out.len(), "texel run lengths differ");
                for (o, &p) in out.iter_mut().zip(b.iter()) {
                    *o = table.texel(p);
                }
            }
        }
    }

    /// The texels as a new vector of linear premultiplied RGBA.
    pub fn to_vec(&self) -> Vec<Vec4> {
        let mut out = vec![Vec4::ZERO; self.len()];
        self.copy_into(&mut out);
        out
    }

    /// The texels in order, as linear premultiplied RGBA.
    pub fn iter(&self) -> impl ExactSizeIterator<Item = Vec4> + 'a {
        let this = *self;
        (0..this.len()).map(move |i| this.get(i))
    }
}

impl<'a> IntoIterator for Texels<'a> {
    type Item = Vec4;
    type IntoIter = Box<dyn ExactSizeIterator<Item = Vec4> + 'a>;

    fn into_iter(self) -> Self::IntoIter {
        Box::new(self.iter())
    }
}

impl PartialEq for Texels<'_> {
    fn eq(&self, other: &Self) -> bool {
        self.len() == other.len() && self.iter().zip(other.iter()).all(|(a, b)| a == b)
    }
}

impl std::fmt::Debug for Texels<'_> {
    /// The storage, the count and the first few texels: a texture can hold 2^28 of them.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        const SHOWN: usize = 8;
        let head: Vec<Vec4> = self.iter().take(SHOWN).collect();
        write!(f, "{:?} × {} {head:?}", self.storage(), self.len())?;
        if self.len() > SHOWN {
            write!(f, " …")?;
        }
        Ok(())
    }
}
