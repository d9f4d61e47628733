//! Decoded textures: linear-light, premultiplied RGBA images.
//!
//! Every texture in Footprint is read in linear light with premultiplied alpha, because
//! averaging (box filters, pyramid parents, bilinear taps) is only meaningful on linear,
//! premultiplied values: averaging sRGB-encoded bytes darkens edges, and averaging straight
//! alpha bleeds the colour of transparent texels into opaque ones. An 8-bit image keeps its
//! bytes and is decoded on read through 256-entry tables, to the same floats
//! ([`texels`]).

pub mod levels;
pub mod pyramid;
pub mod structure;
pub mod texels;
pub mod wrap;

use std::path::{Path, PathBuf};

use glam::Vec4;

use crate::texture::texels::TexelBuffer;
pub use crate::texture::texels::{Decode8, TexelStorage, Texels};
use crate::texture::wrap::WrapMode;

/// The largest width or height of a stored texture, in pixels.
///
/// [`Texture::decode`] and the constructors refuse a larger image with
/// [`TextureError::TooLarge`]; [`Texture::decode_fitted`] (which the glTF loader uses)
/// instead reduces it area-exactly to fit, up to [`MAX_DECODE_SIDE_PX`].
pub const MAX_TEXTURE_SIDE_PX: u32 = 16384;

/// The largest width or height of an image the decoder is asked to read, in pixels.
///
/// Checked on the header, before any pixel is allocated; the decoder is also given it as
/// `image::Limits::max_image_width` and `max_image_height`.
pub const MAX_DECODE_SIDE_PX: u32 = 65536;

/// The most memory the image decoder may allocate for one image, in bytes
/// (`image::Limits::max_alloc`): 4 GiB, half of [`MAX_TEXTURE_MEMORY_BYTES`], so that a
/// decoded image and the texture made from it fit in the budget together. The image crate's
/// default of 512 MiB would refuse a 16384² RGBA8 texture.
pub const MAX_DECODE_ALLOC_BYTES: u64 = 4 << 30;

/// The texture-memory budget of one scene, in bytes: the texels of every texture plus its
/// pyramid ([`texture_memory_bytes`]), 8 GiB. The glTF loader checks it as textures are
/// loaded, before each one is decoded, and refuses a scene that exceeds it.
pub const MAX_TEXTURE_MEMORY_BYTES: u64 = 8 << 30;

/// The bytes a `width_px × height_px` texture holds once loaded and prepared for filtering:
/// its texels in `storage` ([`TexelStorage::bytes_per_texel`]: 4 for an 8-bit image at its
/// own size, 16 otherwise) plus its full pyramid of f32 RGBA cells
/// ([`crate::texture::pyramid::Pyramid::build`]). The summed-area tables, built lazily per
/// level, are not counted.
pub fn texture_memory_bytes(width_px: u32, height_px: u32, storage: TexelStorage) -> u64 {
    let cell = std::mem::size_of::<Vec4>() as u64;
    let n = levels::finest_level_for(width_px, height_px);
    let pyramid_cells = levels::level_offset(n + 1) as u64;
    width_px as u64 * height_px as u64 * storage.bytes_per_texel() + pyramid_cells * cell
}

/// The deepest pyramid level among `textures` (each one's [`levels::finest_level_for`] of
/// its size), or [`levels::MAX_LEVEL`] when there are none: the levels a fixed k can be
/// chosen from for a scene's textures (the viewer's k slider).
pub fn finest_level_of<T: std::borrow::Borrow<Texture>>(textures: &[T]) -> u32 {
    textures
        .iter()
        .map(|t| levels::finest_level_for(t.borrow().width_px(), t.borrow().height_px()))
        .max()
        .unwrap_or(levels::MAX_LEVEL)
}

/// The size [`Texture::decode_fitted`] gives an image of `width_px × height_px`: each side
/// above [`MAX_TEXTURE_SIDE_PX`] becomes the cap, a side within it is kept. The aspect of
/// the texels may change, which is harmless: everything samples in uv, not in texels.
pub fn fitted_size(width_px: u32, height_px: u32) -> (u32, u32) {
    (
        width_px.min(MAX_TEXTURE_SIDE_PX),
        height_px.min(MAX_TEXTURE_SIDE_PX),
    )
}

/// How the stored numbers of an image relate to light.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum ColorSpace {
    /// sRGB-encoded colour (glTF base colour, most PNG/JPEG files): decoded to linear on load.
    Srgb,
    /// Values are already linear (data textures, float images): used as they are.
    Linear,
}

/// Errors from loading or building a texture.
#[derive(Debug, thiserror::Error)]
pub enum TextureError {
    /// The file could not be read.
    #[error("cannot read texture {path}: {cause}")]
    Io {
        /// The file that failed.
        path: PathBuf,
        /// The underlying I/O error (part of the message, so it is not also a `source`).
        cause: std::io::Error,
    },
    /// The bytes are not an image the decoder understands.
    #[error("cannot decode texture {name}: {cause}")]
    Decode {
        /// The file name or description of the image.
        name: String,
        /// The decoder's error (part of the message, so it is not also a `source`).
        cause: image::ImageError,
    },
    /// The image has a zero side.
    #[error("texture {name} is empty ({width_px}x{height_px})")]
    Empty {
        /// The file name or description of the image.
        name: String,
        /// Width in pixels.
        width_px: u32,
        /// Height in pixels.
        height_px: u32,
    },
    /// The image is larger than the limit on a side ([`MAX_TEXTURE_SIDE_PX`] for
    /// [`Texture::decode`] and the constructors, [`MAX_DECODE_SIDE_PX`] for
    /// [`Texture::decode_fitted`]).
    #[error(
        "texture {name} is too large ({width_px}x{height_px}; the limit is {limit_px} per side)"
    )]
    TooLarge {
        /// The file name or description of the image.
        name: String,
        /// Width in pixels.
        width_px: u32,
        /// Height in pixels.
        height_px: u32,
        /// The limit that was exceeded, in pixels per side.
        limit_px: u32,
    },
    /// The image decoder panicked on these bytes (a bug in the decoder, caught so that the
    /// program stays up).
    #[error("cannot decode texture {name}: the decoder panicked: {message}")]
    Panic {
        /// The file name or description of the image.
        name: String,
        /// The panic's message.
        message: String,
    },
    /// The pixel buffer does not match the stated size.
    #[error("texture {name}: expected {expected} values, got {actual}")]
    BadBuffer {
        /// The description of the image.
        name: String,
        /// The number of values expected (width × height × channels).
        expected: usize,
        /// The number of values supplied.
        actual: usize,
    },
}

/// sRGB transfer function, encoded value → linear light (IEC 61966-2-1).
#[inline]
pub fn srgb_to_linear(encoded: f32) -> f32 {
    if encoded <= 0.04045 {
        encoded / 12.92
    } else {
        ((encoded + 0.055) / 1.055).powf(2.4)
    }
}

/// Entries of the table behind [`srgb_to_linear_fast`].
const SRGB_TABLE_STEPS: usize = 4096;

/// [`srgb_to_linear`] through a 4097-entry table with linear interpolation: within 3e-7 of
/// the exact curve on [0, 1] (a few f32 ulps; its curvature is small), and far cheaper than
/// `powf`, which dominated loading large textures. Values outside [0, 1] use the exact curve.
#[inline]
pub fn srgb_to_linear_fast(encoded: f32) -> f32 {
    static TABLE: std::sync::OnceLock<Vec<f32>> = std::sync::OnceLock::new();
    if !(0.0..=1.0).contains(&encoded) {
        return srgb_to_linear(encoded);
    }
    let table = TABLE.get_or_init(|| {
        (0..=SRGB_TABLE_STEPS)
            .map(|i| srgb_to_linear(i as f32 / SRGB_TABLE_STEPS as f32))
            .collect()
    });
    let x = encoded * SRGB_TABLE_STEPS as f32;
    let i = (x as usize).min(SRGB_TABLE_STEPS - 1);
    let f = x - i as f32;
    table[i] + (table[i + 1] - table[i]) * f
}

/// sRGB transfer function, linear light → encoded value (IEC 61966-2-1).
#[inline]
pub fn linear_to_srgb(linear: f32) -> f32 {
    let l = linear.clamp(0.0, 1.0);
    if l <= 0.003_130_8 {
        l * 12.92
    } else {
        1.055 * l.powf(1.0 / 2.4) - 0.055
    }
}

/// Converts a premultiplied linear colour into straight-alpha sRGB bytes for display or PNG.
pub fn encode_srgb8(premultiplied_linear: Vec4) -> [u8; 4] {
    let a = premultiplied_linear.w.clamp(0.0, 1.0);
    let straight = if a > 0.0 {
        premultiplied_linear.truncate() / a
    } else {
        glam::Vec3::ZERO
    };
    let q = |x: f32| (x.clamp(0.0, 1.0) * 255.0 + 0.5) as u8;
    [
        q(linear_to_srgb(straight.x)),
        q(linear_to_srgb(straight.y)),
        q(linear_to_srgb(straight.z)),
        q(a),
    ]
}

/// The smallest linear value whose 8-bit sRGB code is at least `i`, for `i` in 1..=255
/// (index 0 unused), found by bisection on the bits of positive `f32`s (which order like the
/// values): with these, [`encode_srgb8_fast`] gives exactly [`encode_srgb8`]'s codes.
fn srgb8_thresholds() -> &'static [f32; 256] {
    static TABLE: std::sync::OnceLock<[f32; 256]> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| {
        let code = |x: f32| (linear_to_srgb(x).clamp(0.0, 1.0) * 255.0 + 0.5) as u8;
        let mut t = [0.0f32; 256];
        for (i, slot) in t.iter_mut().enumerate().skip(1) {
            // Invariant: code(lo) < i <= code(hi), with lo and hi as f32 bit patterns.
            let (mut lo, mut hi) = (0u32, 1.0f32.to_bits());
            while hi - lo > 1 {
                let mid = lo + (hi - lo) / 2;
                if (code(f32::from_bits(mid)) as usize) < i {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            *slot = f32::from_bits(hi);
        }
        t
    })
}

/// Buckets of the linear range [0, 1) in the fast encoder's table: 2^16, so no bucket holds
/// more than one threshold (the closest two, near black, are 1/(255 · 12.92) ≈ 3e-4 apart,
/// twenty buckets).
const SRGB8_BUCKETS: usize = 1 << 16;

/// The fast encoder's tables, in one place so that an encode checks one `OnceLock`.
struct Srgb8Tables {
    /// [`srgb8_thresholds`] with +∞ as a 257th entry, so that code 255 needs no test
    /// before its next threshold is read.
    thresholds: [f32; 257],
    /// For each bucket, the 8-bit code of its lower edge (the count of thresholds at or
    /// below it). A fixed-size array: the masked index needs no bounds check.
    buckets: Box<[u8; SRGB8_BUCKETS]>,
}

fn srgb8_tables() -> &'static Srgb8Tables {
    static TABLES: std::sync::OnceLock<Srgb8Tables> = std::sync::OnceLock::new();
    TABLES.get_or_init(|| {
        let t = srgb8_thresholds();
        let mut thresholds = [f32::INFINITY; 257];
        thresholds[..256].copy_from_slice(t);
        let mut buckets = Box::new([0u8; SRGB8_BUCKETS]);
        let mut code = 0usize;
        for (i, slot) in buckets.iter_mut().enumerate() {
            let x = i as f32 / SRGB8_BUCKETS as f32;
            while code < 255 && t[code + 1] <= x {
                code += 1;
            }
            *slot = code as u8;
        }
        Srgb8Tables {
            thresholds,
            buckets,
        }
    })
}

/// [`encode_srgb8`] without a `powf` per channel: the code of the value's bucket in a table
/// of 2^16, then at most one comparison with the next code's threshold, which makes it exact
/// (the count of thresholds at or below the value). The viewer encodes whole framebuffers
/// with it while the tracer runs (a 1280 × 720 image in a few milliseconds instead of tens).
#[inline]
pub fn encode_srgb8_fast(premultiplied_linear: Vec4) -> [u8; 4] {
    let Srgb8Tables {
        thresholds: t,
        buckets,
    } = srgb8_tables();
    let a = premultiplied_linear.w.clamp(0.0, 1.0);
    let straight = if a == 1.0 {
        premultiplied_linear.truncate()
    } else if a > 0.0 {
        premultiplied_linear.truncate() / a
    } else {
        glam::Vec3::ZERO
    };
    let q = |x: f32| -> u8 {
        // NaN and negatives encode as 0, like the clamp in `encode_srgb8`.
        if x.is_nan() || x <= 0.0 {
            return 0;
        }
        if x >= 1.0 {
            return 255;
        }
        // x · 2^16 is exact and below 2^16, so the cast is the floor and the mask changes
        // nothing (it only spares the bounds check). A bucket holds at most one threshold:
        // one comparison finds the code (the table's +∞ ends it at 255).
        let code = buckets[(x * SRGB8_BUCKETS as f32) as u32 as usize & (SRGB8_BUCKETS - 1)];
        code + (t[code as usize + 1] <= x) as u8
    };
    [
        q(straight.x),
        q(straight.y),
        q(straight.z),
        (a * 255.0 + 0.5) as u8,
    ]
}

/// A decoded image, read in linear light with premultiplied alpha, row-major, row 0 at the
/// top (v = 0 is the image's top edge, as in glTF). Stored as f32 texels, or as an 8-bit
/// image's own bytes that every read decodes to the same floats ([`TexelStorage`]).
#[derive(Clone, Debug)]
pub struct Texture {
    width_px: u32,
    height_px: u32,
    texels: TexelBuffer,
    name: String,
}

impl Texture {
    /// Builds a texture from straight-alpha RGBA values in `[0, 1]` (or beyond, for float
    /// images), row-major from the top. `space` says whether RGB is sRGB-encoded; alpha is
    /// always linear.
    pub fn from_straight_rgba(
        name: impl Into<String>,
        width_px: u32,
        height_px: u32,
        rgba: &[f32],
        space: ColorSpace,
    ) -> Result<Self, TextureError> {
        let name = name.into();
        check_rgba_buffer(&name, width_px, height_px, rgba.len())?;
        let texels = rgba
            .chunks_exact(4)
            .map(|p| premultiply(decode_rgb(p, space)))
            .collect();
        Ok(Self {
            width_px,
            height_px,
            texels: TexelBuffer::Linear(texels),
            name,
        })
    }

    /// Builds a texture from already linear, premultiplied texels.
    pub fn from_linear_premultiplied(
        name: impl Into<String>,
        width_px: u32,
        height_px: u32,
        texels: Vec<Vec4>,
    ) -> Result<Self, TextureError> {
        let name = name.into();
        check_size(&name, width_px, height_px)?;
        let expected = width_px as usize * height_px as usize;
        if texels.len() != expected {
            return Err(TextureError::BadBuffer {
                name,
                expected,
                actual: texels.len(),
            });
        }
        Ok(Self {
            width_px,
            height_px,
            texels: TexelBuffer::Linear(texels),
            name,
        })
    }

    /// Builds a texture from straight-alpha RGBA bytes (four a texel), row-major from the
    /// top, kept as they are ([`TexelStorage::Rgba8`]): each read decodes them through
    /// [`Decode8`] to exactly the texel [`Texture::from_straight_rgba`] makes of
    /// `byte / 255`. `space` says whether the colour bytes are sRGB-encoded; alpha is always
    /// linear.
    pub fn from_straight_rgba8(
        name: impl Into<String>,
        width_px: u32,
        height_px: u32,
        rgba: Vec<u8>,
        space: ColorSpace,
    ) -> Result<Self, TextureError> {
        let name = name.into();
        check_rgba_buffer(&name, width_px, height_px, rgba.len())?;
        Ok(Self {
            width_px,
            height_px,
            texels: TexelBuffer::Rgba8(rgba, Decode8::of(space)),
            name,
        })
    }

    /// Decodes an image file (PNG or JPEG with 8 or 16 bits per channel, grey, grey+alpha, RGB
    /// or RGBA; OpenEXR and Radiance HDR as float). With [`ColorSpace::Srgb`] the colour
    /// channels of integer formats are decoded to linear light.
    pub fn load(path: &Path, space: ColorSpace) -> Result<Self, TextureError> {
        let bytes = std::fs::read(path).map_err(|cause| TextureError::Io {
            path: path.to_owned(),
            cause,
        })?;
        Self::decode(&path.display().to_string(), &bytes, space)
    }

    /// Decodes an image from bytes in memory; `name` is used in errors. An image larger than
    /// [`MAX_TEXTURE_SIDE_PX`] on a side is refused with [`TextureError::TooLarge`] before
    /// its pixels are allocated (use [`Texture::decode_fitted`] to reduce it instead).
    pub fn decode(name: &str, bytes: &[u8], space: ColorSpace) -> Result<Self, TextureError> {
        let (w, h) = Self::peek_dimensions(name, bytes)?;
        check_size(name, w, h)?;
        Ok(Self::decode_fitted(name, bytes, space)?.texture)
    }

    /// Reads the width and height from an image's header, and the storage
    /// [`Texture::decode_fitted`] will give its texels ([`TexelStorage::Rgba8`] for an 8-bit
    /// image within [`MAX_TEXTURE_SIDE_PX`], whose bytes are kept; f32 otherwise), without
    /// decoding its pixels: what the texture budget needs.
    pub fn peek_header(name: &str, bytes: &[u8]) -> Result<(u32, u32, TexelStorage), TextureError> {
        use image::ImageDecoder as _;
        guarded(name, || {
            let mut reader = limited_reader(name, bytes)?;
            // As in `peek_dimensions`: the side limits are the caller's to check.
            let mut limits = image::Limits::default();
            limits.max_alloc = Some(MAX_DECODE_ALLOC_BYTES);
            reader.limits(limits);
            let decoder = reader
                .into_decoder()
                .map_err(|cause| TextureError::Decode {
                    name: name.to_owned(),
                    cause,
                })?;
            let (w, h) = decoder.dimensions();
            Ok((w, h, storage_for(decoder.color_type(), w, h)))
        })
    }

    /// Reads the width and height from an image's header without decoding its pixels.
    pub fn peek_dimensions(name: &str, bytes: &[u8]) -> Result<(u32, u32), TextureError> {
        guarded(name, || {
            let mut reader = limited_reader(name, bytes)?;
            // Reading a header allocates nothing in proportion to the size it states, so
            // the side limits are lifted here: the caller checks the sides itself and
            // can then say which limit a huge image exceeds (the decoder would only say
            // "Image size exceeds limit"). The allocation limit stays.
            let mut limits = image::Limits::default();
            limits.max_alloc = Some(MAX_DECODE_ALLOC_BYTES);
            reader.limits(limits);
            reader
                .into_dimensions()
                .map_err(|cause| TextureError::Decode {
                    name: name.to_owned(),
                    cause,
                })
        })
    }

    /// Decodes an image like [`Texture::decode`], but an image above [`MAX_TEXTURE_SIDE_PX`]
    /// on a side (up to [`MAX_DECODE_SIDE_PX`]) is reduced to [`fitted_size`] instead of
    /// refused: each new texel is the area-weighted mean of the source texels it covers, in
    /// linear light with premultiplied alpha, so the image's mean is kept.
    ///
    /// The decoder runs with explicit `image::Limits` ([`MAX_DECODE_SIDE_PX`],
    /// [`MAX_DECODE_ALLOC_BYTES`]), and a panic inside it becomes [`TextureError::Panic`].
    pub fn decode_fitted(
        name: &str,
        bytes: &[u8],
        space: ColorSpace,
    ) -> Result<FittedTexture, TextureError> {
        // The header is read first so that a huge image is refused before its pixels are
        // allocated; the limits given to the decoder are the second line.
        let (w, h) = Self::peek_dimensions(name, bytes)?;
        check_decode_size(name, w, h)?;
        let img = guarded(name, || {
            limited_reader(name, bytes)?
                .decode()
                .map_err(|cause| TextureError::Decode {
                    name: name.to_owned(),
                    cause,
                })
        })?;
        let (w, h) = (img.width(), img.height());
        check_decode_size(name, w, h)?;
        let (tw, th) = fitted_size(w, h);
        let texture = match img {
            // The decoded buffer becomes the texture's (no second full-size copy).
            image::DynamicImage::ImageRgba8(buffer) if (tw, th) == (w, h) => {
                let mut rgba = buffer.into_raw();
                rgba.truncate(w as usize * h as usize * 4);
                Texture::from_straight_rgba8(name, w, h, rgba, space)?
            }
            img => match ((tw, th) == (w, h)).then(|| rgba8_bytes(&img)).flatten() {
                // Grey and RGB are widened to RGBA bytes, the decoded image then dropped.
                Some(rgba) => {
                    drop(img);
                    Texture::from_straight_rgba8(name, w, h, rgba, space)?
                }
                None => convert_and_fit(name, &img, space, tw, th)?,
            },
        };
        Ok(FittedTexture {
            texture,
            source_width_px: w,
            source_height_px: h,
        })
    }

    /// Converts an already decoded image. Float images (EXR, HDR, 32-bit float) hold linear
    /// values by definition, so they are never sRGB-decoded whatever `space` says.
    pub fn from_dynamic_image(
        name: &str,
        img: &image::DynamicImage,
        space: ColorSpace,
    ) -> Result<Self, TextureError> {
        check_size(name, img.width(), img.height())?;
        match rgba8_bytes(img) {
            Some(rgba) => {
                Texture::from_straight_rgba8(name, img.width(), img.height(), rgba, space)
            }
            None => convert_and_fit(name, img, space, img.width(), img.height()),
        }
    }

    /// A one-texel texture of the given straight-alpha linear colour (glTF materials without a
    /// texture use their base colour factor this way).
    pub fn solid(name: impl Into<String>, straight_linear: Vec4) -> Self {
        Self {
            width_px: 1,
            height_px: 1,
            texels: TexelBuffer::Linear(vec![premultiply(straight_linear)]),
            name: name.into(),
        }
    }

    /// Width in pixels.
    pub fn width_px(&self) -> u32 {
        self.width_px
    }

    /// Height in pixels.
    pub fn height_px(&self) -> u32 {
        self.height_px
    }

    /// The name given on load (usually the file path), for messages and the inspector.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// All texels, row-major from the top, each read as linear premultiplied RGBA.
    pub fn texels(&self) -> Texels<'_> {
        self.texels.view()
    }

    /// How the texels are stored (and so the bytes each takes).
    pub fn storage(&self) -> TexelStorage {
        self.texels().storage()
    }

    /// Bytes held by the texels.
    pub fn size_bytes(&self) -> u64 {
        self.width_px as u64 * self.height_px as u64 * self.storage().bytes_per_texel()
    }

    /// The texel at column `x`, row `y` (from the top).
    // Always inlined, with the 8-bit decode out of line: `bilinear` reads four texels a
    // pixel through here, and as a call it cost bilinear renders 3 % more instructions
    // (docs/benchmarks.md, "Memory").
    #[inline(always)]
    pub fn texel(&self, x: u32, y: u32) -> Vec4 {
        let i = y as usize * self.width_px as usize + x as usize;
        match &self.texels {
            TexelBuffer::Linear(t) => t[i],
            TexelBuffer::Rgba8(b, table) => rgba8_texel(b, table, i),
        }
    }

    /// The mean of all texels (premultiplied linear), in f64.
    pub fn mean(&self) -> glam::DVec4 {
        let texels = self.texels();
        let sum: glam::DVec4 = texels.iter().map(|t| t.as_dvec4()).sum();
        sum / texels.len() as f64
    }

    /// Nearest-texel lookup at `uv` (texel i covers [i, i+1)/size), with the given wrap modes.
    pub fn nearest(&self, uv: glam::DVec2, wrap_u: WrapMode, wrap_v: WrapMode) -> Vec4 {
        let x = wrap_u.wrap_index((uv.x * self.width_px as f64).floor(), self.width_px);
        let y = wrap_v.wrap_index((uv.y * self.height_px as f64).floor(), self.height_px);
        self.texel(x, y)
    }

    /// Bilinear lookup at `uv` (texel i centred at (i + 0.5)/size), with the given wrap modes.
    pub fn bilinear(&self, uv: glam::DVec2, wrap_u: WrapMode, wrap_v: WrapMode) -> Vec4 {
        if !uv.is_finite() {
            return Vec4::ZERO;
        }
        let x = uv.x * self.width_px as f64 - 0.5;
        let y = uv.y * self.height_px as f64 - 0.5;
        let x0 = x.floor();
        let y0 = y.floor();
        let fx = (x - x0) as f32;
        let fy = (y - y0) as f32;
        let xa = wrap_u.wrap_index(x0, self.width_px);
        let xb = wrap_u.wrap_index(x0 + 1.0, self.width_px);
        let ya = wrap_v.wrap_index(y0, self.height_px);
        let yb = wrap_v.wrap_index(y0 + 1.0, self.height_px);
        let top = self.texel(xa, ya).lerp(self.texel(xb, ya), fx);
        let bottom = self.texel(xa, yb).lerp(self.texel(xb, yb), fx);
        top.lerp(bottom, fy)
    }
}

/// A texture from [`Texture::decode_fitted`] and the size of the image it was made from.
#[derive(Clone, Debug)]
pub struct FittedTexture {
    /// The texture, at most [`MAX_TEXTURE_SIDE_PX`] on a side.
    pub texture: Texture,
    /// The decoded image's width in pixels.
    pub source_width_px: u32,
    /// The decoded image's height in pixels.
    pub source_height_px: u32,
}

impl FittedTexture {
    /// Whether the image was reduced to fit [`MAX_TEXTURE_SIDE_PX`].
    pub fn was_reduced(&self) -> bool {
        (self.texture.width_px(), self.texture.height_px())
            != (self.source_width_px, self.source_height_px)
    }
}

/// Texel `i` of an 8-bit RGBA image's bytes, decoded by `table` ([`Texture::texel`]'s
/// 8-bit arm, kept out of line so that its f32 arm inlines).
#[inline(never)]
fn rgba8_texel(bytes: &[u8], table: &Decode8, i: usize) -> Vec4 {
    table.texel([
        bytes[4 * i],
        bytes[4 * i + 1],
        bytes[4 * i + 2],
        bytes[4 * i + 3],
    ])
}

/// Checks a constructor's RGBA buffer: the size within [`MAX_TEXTURE_SIDE_PX`], then four
/// values a texel (`len` of them in all).
fn check_rgba_buffer(
    name: &str,
    width_px: u32,
    height_px: u32,
    len: usize,
) -> Result<(), TextureError> {
    check_size(name, width_px, height_px)?;
    let expected = width_px as usize * height_px as usize * 4;
    if len != expected {
        return Err(TextureError::BadBuffer {
            name: name.to_owned(),
            expected,
            actual: len,
        });
    }
    Ok(())
}

fn check_size(name: &str, width_px: u32, height_px: u32) -> Result<(), TextureError> {
    check_side_limit(name, width_px, height_px, MAX_TEXTURE_SIDE_PX)
}

fn check_decode_size(name: &str, width_px: u32, height_px: u32) -> Result<(), TextureError> {
    check_side_limit(name, width_px, height_px, MAX_DECODE_SIDE_PX)
}

fn check_side_limit(
    name: &str,
    width_px: u32,
    height_px: u32,
    limit_px: u32,
) -> Result<(), TextureError> {
    if width_px == 0 || height_px == 0 {
        return Err(TextureError::Empty {
            name: name.to_owned(),
            width_px,
            height_px,
        });
    }
    if width_px > limit_px || height_px > limit_px {
        return Err(TextureError::TooLarge {
            name: name.to_owned(),
            width_px,
            height_px,
            limit_px,
        });
    }
    Ok(())
}

/// An `ImageReader` over `bytes` with its format guessed and Footprint's explicit limits:
/// the image crate's defaults allow any width and height.
fn limited_reader<'a>(
    name: &str,
    bytes: &'a [u8],
) -> Result<image::ImageReader<std::io::Cursor<&'a [u8]>>, TextureError> {
    let mut reader = image::ImageReader::new(std::io::Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|e| TextureError::Decode {
            name: name.to_owned(),
            cause: image::ImageError::IoError(e),
        })?;
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(MAX_DECODE_SIDE_PX);
    limits.max_image_height = Some(MAX_DECODE_SIDE_PX);
    limits.max_alloc = Some(MAX_DECODE_ALLOC_BYTES);
    reader.limits(limits);
    Ok(reader)
}

/// Runs a decoder call, turning a panic inside it into [`TextureError::Panic`]: image
/// decoders have open fuzzing panics, and a hostile file must not take the program down.
fn guarded<T>(name: &str, f: impl FnOnce() -> Result<T, TextureError>) -> Result<T, TextureError> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)).unwrap_or_else(|payload| {
        Err(TextureError::Panic {
            name: name.to_owned(),
            message: panic_message(payload.as_ref()),
        })
    })
}

/// The message of a caught panic (its `&str` or `String` payload).
pub(crate) fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_owned()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "(no message)".to_owned()
    }
}

/// The storage [`Texture::decode_fitted`] gives an image of `color` and `width_px ×
/// height_px`: its own bytes for an 8-bit image that needs no reduction, f32 otherwise.
pub fn storage_for(color: image::ColorType, width_px: u32, height_px: u32) -> TexelStorage {
    use image::ColorType as C;
    let eight_bit = matches!(color, C::L8 | C::La8 | C::Rgb8 | C::Rgba8);
    if eight_bit && fitted_size(width_px, height_px) == (width_px, height_px) {
        TexelStorage::Rgba8
    } else {
        TexelStorage::LinearF32
    }
}

/// The straight-alpha RGBA bytes of an 8-bit image (grey, grey + alpha, RGB or RGBA), or
/// `None` for any other: grey is widened to r = g = b and a missing alpha to 255, exactly as
/// the f32 conversion reads them (`straight_row`), so the texels decoded from these bytes
/// are the ones it makes.
fn rgba8_bytes(img: &image::DynamicImage) -> Option<Vec<u8>> {
    use image::DynamicImage as D;
    let widen = |raw: &[u8], channels: usize| -> Vec<u8> {
        let texels = img.width() as usize * img.height() as usize;
        let mut out = Vec::with_capacity(texels * 4);
        for p in raw.chunks_exact(channels).take(texels) {
            out.extend_from_slice(&match channels {
                1 => [p[0], p[0], p[0], u8::MAX],
                2 => [p[0], p[0], p[0], p[1]],
                3 => [p[0], p[1], p[2], u8::MAX],
                _ => [p[0], p[1], p[2], p[3]],
            });
        }
        out
    };
    match img {
        D::ImageLuma8(b) => Some(widen(b.as_raw(), 1)),
        D::ImageLumaA8(b) => Some(widen(b.as_raw(), 2)),
        D::ImageRgb8(b) => Some(widen(b.as_raw(), 3)),
        D::ImageRgba8(b) => Some(widen(b.as_raw(), 4)),
        _ => None,
    }
}

/// Writes row `y` of `img` as straight-alpha RGBA into `out` (one entry per pixel), without
/// converting the whole image to f32 first: that copy is 16 bytes per texel, 4 GiB for a
/// 16384² image.
fn straight_row(img: &image::DynamicImage, y: u32, out: &mut [[f32; 4]]) {
    use image::DynamicImage as D;
    fn row_of<T: Copy>(
        raw: &[T],
        width: usize,
        channels: usize,
        y: usize,
        to_f32: impl Fn(T) -> f32,
        out: &mut [[f32; 4]],
    ) {
        let start = y * width * channels;
        let row = raw.get(start..start + width * channels).unwrap_or(&[]);
        for (o, p) in out.iter_mut().zip(row.chunks_exact(channels)) {
            let c = |i: usize| to_f32(p[i]);
            *o = match channels {
                1 => [c(0), c(0), c(0), 1.0],
                2 => [c(0), c(0), c(0), c(1)],
                3 => [c(0), c(1), c(2), 1.0],
                _ => [c(0), c(1), c(2), c(3)],
            };
        }
    }
    let w = img.width() as usize;
    let yy = y as usize;
    let u8f = |s: u8| s as f32 / 255.0;
    let u16f = |s: u16| s as f32 / 65535.0;
    let f32f = |s: f32| s;
    match img {
        D::ImageLuma8(b) => row_of(b.as_raw(), w, 1, yy, u8f, out),
        D::ImageLumaA8(b) => row_of(b.as_raw(), w, 2, yy, u8f, out),
        D::ImageRgb8(b) => row_of(b.as_raw(), w, 3, yy, u8f, out),
        D::ImageRgba8(b) => row_of(b.as_raw(), w, 4, yy, u8f, out),
        D::ImageLuma16(b) => row_of(b.as_raw(), w, 1, yy, u16f, out),
        D::ImageLumaA16(b) => row_of(b.as_raw(), w, 2, yy, u16f, out),
        D::ImageRgb16(b) => row_of(b.as_raw(), w, 3, yy, u16f, out),
        D::ImageRgba16(b) => row_of(b.as_raw(), w, 4, yy, u16f, out),
        D::ImageRgb32F(b) => row_of(b.as_raw(), w, 3, yy, f32f, out),
        D::ImageRgba32F(b) => row_of(b.as_raw(), w, 4, yy, f32f, out),
        // Layouts added to the image crate later: convert one row at a time.
        other => {
            let row = other.crop_imm(0, y, img.width(), 1).to_rgba32f();
            for (o, p) in out.iter_mut().zip(row.as_raw().chunks_exact(4)) {
                *o = [p[0], p[1], p[2], p[3]];
            }
        }
    }
}

/// For each of `dst` output cells along an axis of `src` input cells (`dst ≤ src`), the first
/// input cell it overlaps and the weights of the input cells it overlaps, which sum to one.
///
/// In units where the axis is `src · dst` long, input cell i spans [i·dst, (i+1)·dst) and
/// output cell j spans [j·src, (j+1)·src); the overlaps are integers, so the weights are the
/// exact area fractions (up to the one rounding to f64) and every input cell's weights over
/// the outputs add up to dst / src: the mean is kept.
fn box_weights(src: u32, dst: u32) -> Vec<(usize, Vec<f64>)> {
    let (src, dst) = (src as u64, dst as u64);
    (0..dst)
        .map(|j| {
            let (lo, hi) = (j * src, (j + 1) * src);
            let first = lo / dst;
            let last = (hi - 1) / dst;
            let weights = (first..=last)
                .map(|i| {
                    let overlap = hi.min((i + 1) * dst) - lo.max(i * dst);
                    overlap as f64 / src as f64
                })
                .collect();
            (first as usize, weights)
        })
        .collect()
}

/// Converts `img` to linear premultiplied texels of size `tw × th` (at most its own size):
/// row by row, each row decoded from sRGB and premultiplied, then box-reduced horizontally
/// and accumulated into the output rows it overlaps. Reducing in linear light after the
/// premultiply is what keeps the mean colour of the image.
fn convert_and_fit(
    name: &str,
    img: &image::DynamicImage,
    space: ColorSpace,
    tw: u32,
    th: u32,
) -> Result<Texture, TextureError> {
    let is_float = matches!(
        img.color(),
        image::ColorType::Rgb32F | image::ColorType::Rgba32F
    );
    let space = if is_float { ColorSpace::Linear } else { space };
    let (w, h) = (img.width(), img.height());
    let mut straight = vec![[0.0f32; 4]; w as usize];
    let mut linear = vec![Vec4::ZERO; w as usize];
    let mut decode_row = |y: u32, linear: &mut [Vec4]| {
        straight_row(img, y, &mut straight);
        for (l, s) in linear.iter_mut().zip(&straight) {
            *l = premultiply(decode_rgb(s, space));
        }
    };
    if (tw, th) == (w, h) {
        let mut texels = Vec::with_capacity(w as usize * h as usize);
        for y in 0..h {
            decode_row(y, &mut linear);
            texels.extend_from_slice(&linear);
        }
        return Texture::from_linear_premultiplied(name, w, h, texels);
    }
    let columns = box_weights(w, tw);
    let mut reduced_row = vec![glam::DVec4::ZERO; tw as usize];
    let mut texels = vec![Vec4::ZERO; tw as usize * th as usize];
    let (h64, th64) = (h as u64, th as u64);
    for y in 0..h {
        decode_row(y, &mut linear);
        for (out, (first, weights)) in reduced_row.iter_mut().zip(&columns) {
            *out = weights
                .iter()
                .zip(&linear[*first..])
                .map(|(&wt, t)| t.as_dvec4() * wt)
                .sum();
        }
        // Output row k spans [k·h, (k+1)·h) and this input row [y·th, (y+1)·th).
        let (lo, hi) = (y as u64 * th64, (y as u64 + 1) * th64);
        for k in lo / h64..=(hi - 1) / h64 {
            let overlap = hi.min((k + 1) * h64) - lo.max(k * h64);
            let wt = overlap as f64 / h64 as f64;
            let row = &mut texels[k as usize * tw as usize..(k as usize + 1) * tw as usize];
            for (t, r) in row.iter_mut().zip(&reduced_row) {
                *t += (*r * wt).as_vec4();
            }
        }
    }
    Texture::from_linear_premultiplied(name, tw, th, texels)
}

/// The largest magnitude a float image's channel keeps: far above any light a texture
/// holds (the sun's luminance is ~1.6e9 cd/m²) and far enough below f32::MAX (3.4e38) that
/// sums of 10^8 texels, the pyramid's means among them, stay finite.
const MAX_FLOAT_TEXEL: f32 = 1e30;

fn decode_rgb(p: &[f32], space: ColorSpace) -> Vec4 {
    let (r, g, b) = match space {
        ColorSpace::Srgb => (
            srgb_to_linear_fast(p[0]),
            srgb_to_linear_fast(p[1]),
            srgb_to_linear_fast(p[2]),
        ),
        ColorSpace::Linear => (p[0], p[1], p[2]),
    };
    // Non-finite values in float images would poison every average that touches them, and
    // so would finite ones near f32::MAX, whose sums overflow (four of 3e38 made a pyramid
    // cell infinite: tests/regression/texture).
    let clean = |x: f32| {
        if x.is_finite() {
            x.clamp(-MAX_FLOAT_TEXEL, MAX_FLOAT_TEXEL)
        } else {
            0.0
        }
    };
    Vec4::new(clean(r), clean(g), clean(b), clean(p[3]).clamp(0.0, 1.0))
}

/// Straight alpha → premultiplied alpha.
#[inline]
pub fn premultiply(straight: Vec4) -> Vec4 {
    Vec4::new(
        straight.x * straight.w,
        straight.y * straight.w,
        straight.z * straight.w,
        straight.w,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_finest_level_of_textures_is_the_deepest_pyramid_among_them() {
        let texture = |w: u32, h: u32| {
            Texture::from_linear_premultiplied("t", w, h, vec![Vec4::ONE; (w * h) as usize])
                .unwrap()
        };
        // The smallest N with 2^N ≥ both sides, by counting.
        let by_counting = |w: u32, h: u32| (0..).find(|n| 1u32 << n >= w.max(h)).unwrap();
        for (w, h) in [(1, 1), (2, 1), (3, 5), (211, 211), (256, 3), (257, 2)] {
            assert_eq!(
                finest_level_of(&[texture(w, h)]),
                by_counting(w, h),
                "{w} × {h}"
            );
        }
        assert_eq!(
            finest_level_of(&[texture(3, 5), texture(256, 3), texture(2, 2)]),
            8
        );
        assert_eq!(finest_level_of::<Texture>(&[]), levels::MAX_LEVEL);
        // A scene holds its textures behind `Arc`s.
        assert_eq!(finest_level_of(&[std::sync::Arc::new(texture(3, 5))]), 3);
    }

    #[test]
    fn srgb_round_trip() {
        for i in 0..=255 {
            let e = i as f32 / 255.0;
            let back = linear_to_srgb(srgb_to_linear(e));
            assert!((back - e).abs() < 1e-5, "{i}: {back}");
        }
        assert!((srgb_to_linear(0.5) - 0.214_041).abs() < 1e-5);
    }

    #[test]
    fn the_fast_srgb8_encoder_gives_the_exact_codes() {
        let t = srgb8_thresholds();
        let mut values: Vec<f32> = (0..=200_000).map(|i| i as f32 / 200_000.0).collect();
        // Each threshold and its neighbouring floats: where an off-by-one would show.
        for &x in &t[1..] {
            values.extend([
                f32::from_bits(x.to_bits() - 1),
                x,
                f32::from_bits(x.to_bits() + 1),
            ]);
        }
        values.extend([-1.0, 0.0, 1.0, 2.0, f32::NAN, f32::INFINITY]);
        for x in values {
            for a in [1.0f32, 0.5] {
                let c = Vec4::new(x * a, 0.25 * a, x * 0.5 * a, a);
                assert_eq!(encode_srgb8_fast(c), encode_srgb8(c), "x = {x}, a = {a}");
            }
        }
    }

    #[test]
    fn the_fast_srgb_curve_matches_the_exact_one() {
        let mut worst = 0.0f32;
        for i in 0..=100_000 {
            let e = i as f32 / 100_000.0;
            worst = worst.max((srgb_to_linear_fast(e) - srgb_to_linear(e)).abs());
        }
        assert!(worst < 5e-7, "{worst}");
        assert_eq!(srgb_to_linear_fast(1.5), srgb_to_linear(1.5));
    }

    #[test]
    fn premultiplied_on_load() {
        let t = Texture::from_straight_rgba("t", 1, 1, &[1.0, 0.5, 0.0, 0.5], ColorSpace::Linear)
            .unwrap();
        assert_eq!(t.texel(0, 0), Vec4::new(0.5, 0.25, 0.0, 0.5));
        assert_eq!(encode_srgb8(t.texel(0, 0))[3], 128);
    }

    #[test]
    fn empty_and_huge_are_errors() {
        assert!(matches!(
            Texture::from_straight_rgba("e", 0, 3, &[], ColorSpace::Linear),
            Err(TextureError::Empty { .. })
        ));
        assert!(matches!(
            Texture::from_straight_rgba("h", MAX_TEXTURE_SIDE_PX + 1, 1, &[], ColorSpace::Linear),
            Err(TextureError::TooLarge { .. })
        ));
    }

    #[test]
    fn a_panic_inside_the_decoder_becomes_an_error_naming_the_image() {
        let err = guarded::<()>("boom.png", || panic!("decoder bug")).unwrap_err();
        assert!(matches!(err, TextureError::Panic { .. }), "{err}");
        let msg = err.to_string();
        assert!(
            msg.contains("boom.png") && msg.contains("decoder bug"),
            "{msg}"
        );
    }

    #[test]
    fn box_weights_are_exact_area_fractions() {
        // 5 cells onto 2: each output covers 2.5 inputs.
        let w = box_weights(5, 2);
        assert_eq!(w[0], (0, vec![0.4, 0.4, 0.2]));
        assert_eq!(w[1], (2, vec![0.2, 0.4, 0.4]));
        for (src, dst) in [(20000, 16384), (7, 7), (65536, 16384), (3, 1)] {
            let w = box_weights(src, dst);
            let mut per_input = vec![0.0f64; src as usize];
            for (first, ws) in &w {
                assert!((ws.iter().sum::<f64>() - 1.0).abs() < 1e-12);
                for (k, x) in ws.iter().enumerate() {
                    per_input[first + k] += x;
                }
            }
            let expected = dst as f64 / src as f64;
            assert!(per_input.iter().all(|x| (x - expected).abs() < 1e-12));
        }
    }

    #[test]
    fn texture_memory_counts_texels_and_pyramid() {
        let f32s = TexelStorage::LinearF32;
        // 1×1: one texel and a one-cell pyramid.
        assert_eq!(texture_memory_bytes(1, 1, f32s), 32);
        assert_eq!(texture_memory_bytes(1, 1, TexelStorage::Rgba8), 20);
        // 16384²: 2^28 texels plus a pyramid capped at level 13.
        let pyramid = levels::level_offset(14) as u64;
        assert_eq!(
            texture_memory_bytes(16384, 16384, f32s),
            ((1u64 << 28) + pyramid) * 16
        );
        assert_eq!(
            texture_memory_bytes(16384, 16384, TexelStorage::Rgba8),
            (1u64 << 28) * 4 + pyramid * 16
        );
        assert!(texture_memory_bytes(16384, 16384, f32s) < MAX_TEXTURE_MEMORY_BYTES);
    }

    #[test]
    fn eight_bit_images_keep_their_bytes_and_others_are_f32() {
        let png = |img: image::DynamicImage| {
            let mut bytes = Vec::new();
            img.write_to(
                &mut std::io::Cursor::new(&mut bytes),
                image::ImageFormat::Png,
            )
            .unwrap();
            bytes
        };
        let rgb8 = png(image::DynamicImage::ImageRgb8(
            image::RgbImage::from_raw(2, 1, vec![10, 20, 30, 40, 50, 60]).unwrap(),
        ));
        let t = Texture::decode("rgb8.png", &rgb8, ColorSpace::Srgb).unwrap();
        assert_eq!(t.storage(), TexelStorage::Rgba8);
        assert_eq!(t.size_bytes(), 8);
        assert_eq!(
            Texture::peek_header("rgb8.png", &rgb8).unwrap(),
            (2, 1, TexelStorage::Rgba8)
        );
        let rgb16 = png(image::DynamicImage::ImageRgb16(
            image::ImageBuffer::from_raw(1, 1, vec![1u16, 2, 3]).unwrap(),
        ));
        let t16 = Texture::decode("rgb16.png", &rgb16, ColorSpace::Srgb).unwrap();
        assert_eq!(t16.storage(), TexelStorage::LinearF32);
        assert_eq!(
            Texture::peek_header("rgb16.png", &rgb16).unwrap(),
            (1, 1, TexelStorage::LinearF32)
        );
        // Above the side cap, an 8-bit image is reduced, and so stored as f32.
        assert_eq!(
            storage_for(image::ColorType::Rgba8, MAX_TEXTURE_SIDE_PX + 1, 1),
            TexelStorage::LinearF32
        );
    }

    #[test]
    fn decode_png_srgb_and_16_bit() {
        let mut bytes = Vec::new();
        let img = image::RgbaImage::from_raw(2, 1, vec![255, 128, 0, 255, 0, 0, 0, 0]).unwrap();
        image::DynamicImage::ImageRgba8(img)
            .write_to(
                &mut std::io::Cursor::new(&mut bytes),
                image::ImageFormat::Png,
            )
            .unwrap();
        let t = Texture::decode("mem.png", &bytes, ColorSpace::Srgb).unwrap();
        assert!((t.texel(0, 0).y - srgb_to_linear(128.0 / 255.0)).abs() < 1e-6);
        assert_eq!(t.texel(1, 0), Vec4::ZERO);
        let lin = Texture::decode("mem.png", &bytes, ColorSpace::Linear).unwrap();
        assert!((lin.texel(0, 0).y - 128.0 / 255.0).abs() < 1e-6);

        let mut bytes16 = Vec::new();
        let img16: image::ImageBuffer<image::Rgb<u16>, Vec<u16>> =
            image::ImageBuffer::from_raw(1, 1, vec![65535u16, 32768, 0]).unwrap();
        image::DynamicImage::ImageRgb16(img16)
            .write_to(
                &mut std::io::Cursor::new(&mut bytes16),
                image::ImageFormat::Png,
            )
            .unwrap();
        let t16 = Texture::decode("mem16.png", &bytes16, ColorSpace::Linear).unwrap();
        assert!((t16.texel(0, 0).y - 32768.0 / 65535.0).abs() < 1e-6);
        assert_eq!(t16.texel(0, 0).w, 1.0);
    }

    #[test]
    fn float_exr_is_linear_and_keeps_values_above_one() {
        let img: image::Rgba32FImage =
            image::ImageBuffer::from_raw(1, 1, vec![2.5f32, 0.5, 0.25, 1.0]).unwrap();
        let mut bytes = Vec::new();
        image::DynamicImage::ImageRgba32F(img)
            .write_to(
                &mut std::io::Cursor::new(&mut bytes),
                image::ImageFormat::OpenExr,
            )
            .unwrap();
        // Asked for sRGB, a float file is still read as linear.
        let t = Texture::decode("mem.exr", &bytes, ColorSpace::Srgb).unwrap();
        assert_eq!(t.texel(0, 0), Vec4::new(2.5, 0.5, 0.25, 1.0));
    }

    #[test]
    fn garbage_bytes_name_the_file() {
        let err = Texture::decode("broken.png", b"not an image", ColorSpace::Srgb).unwrap_err();
        assert!(err.to_string().contains("broken.png"), "{err}");
    }

    #[test]
    fn bilinear_centres_and_wraps() {
        let t = Texture::from_straight_rgba(
            "t",
            2,
            1,
            &[0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0, 1.0],
            ColorSpace::Linear,
        )
        .unwrap();
        let c = |u: f64, w| t.bilinear(glam::DVec2::new(u, 0.5), w, WrapMode::Repeat).x;
        assert!((c(0.25, WrapMode::Repeat) - 0.0).abs() < 1e-6);
        assert!((c(0.5, WrapMode::Repeat) - 0.5).abs() < 1e-6);
        assert!((c(0.75, WrapMode::Repeat) - 1.0).abs() < 1e-6);
        // At u = 0 the repeat neighbour is the last texel; clamp keeps the first.
        assert!((c(0.0, WrapMode::Repeat) - 0.5).abs() < 1e-6);
        assert!((c(0.0, WrapMode::ClampToEdge) - 0.0).abs() < 1e-6);
        assert!((c(0.0, WrapMode::MirroredRepeat) - 0.0).abs() < 1e-6);
    }
}
