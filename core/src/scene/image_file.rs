//! A file named as a scene: what its first bytes say it is, and an image file opened as the
//! built-in texture test scene ([`super::builtin::image_scene`]).
//!
//! A scene argument that is a path is read once and decided by its content, not its
//! extension: glTF JSON (its root object's `{`) and binary glTF (the magic `glTF`) go to the
//! glTF loader; an image the decoder reads (PNG, JPEG, WebP, OpenEXR, Radiance HDR, and TGA,
//! which has no magic and is recognised by its extension or its version-2 footer) becomes
//! the test scene with that image as its texture; anything else is refused with an error
//! that says what the file looks like ("a ZIP archive", "a GIF image", …), naming it.
//!
//! `image:WRAP:PATH` names the same test scene with a wrap mode other than the default
//! repeat ([`image_scene_spec`]), so that the wrap travels wherever a scene is named by one
//! string (the viewer's scene, bench's list of scenes).

use std::path::Path;

use super::{Scene, SceneError};
use crate::texture::wrap::WrapMode;
use crate::texture::{
    ColorSpace, MAX_DECODE_ALLOC_BYTES, MAX_DECODE_SIDE_PX, MAX_TEXTURE_MEMORY_BYTES, TexelStorage,
    Texture, TextureError, fitted_size, texture_memory_bytes,
};

/// The prefix of a scene argument that names an image's test scene with its wrap mode:
/// `image:WRAP:PATH`, WRAP one of [`WRAP_NAMES`].
pub const IMAGE_PREFIX: &str = "image:";

/// The wrap modes' names in `image:WRAP:PATH` and on the command line (`--wrap`), in the
/// order of [`WrapMode`]'s variants: repeat, mirror, clamp.
pub const WRAP_NAMES: [(&str, WrapMode); 3] = [
    ("repeat", WrapMode::Repeat),
    ("mirror", WrapMode::MirroredRepeat),
    ("clamp", WrapMode::ClampToEdge),
];

/// The image formats an image file may be in to open as a scene, for messages.
pub const OPENED_IMAGE_FORMATS: &str = "PNG, JPEG, WebP, TGA, OpenEXR and Radiance HDR";

/// The name of a wrap mode in [`WRAP_NAMES`].
pub fn wrap_name(wrap: WrapMode) -> &'static str {
    WRAP_NAMES
        .iter()
        .find(|(_, w)| *w == wrap)
        .map_or("repeat", |(name, _)| name)
}

/// The scene argument that opens the image at `path` as the test scene with `wrap`:
/// `path` itself for repeat (the default), else `image:WRAP:PATH`.
pub fn image_scene_spec(path: &str, wrap: WrapMode) -> String {
    match wrap {
        WrapMode::Repeat => path.to_owned(),
        _ => format!("{IMAGE_PREFIX}{}:{path}", wrap_name(wrap)),
    }
}

/// The file a scene argument reads, if it reads one: `None` for `builtin:NAME`, the path
/// after `image:WRAP:` for an image's spec, else the argument itself.
pub fn scene_file(spec: &str) -> Option<&Path> {
    if spec.starts_with(super::BUILTIN_PREFIX) {
        return None;
    }
    match spec.strip_prefix(IMAGE_PREFIX) {
        Some(rest) => Some(Path::new(
            rest.split_once(':').map_or(rest, |(_, path)| path),
        )),
        None => Some(Path::new(spec)),
    }
}

/// What a file's first bytes say it is.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum FileKind {
    /// glTF JSON: the first character after white space (and a byte-order mark) is `{`.
    GltfJson,
    /// Binary glTF: the magic `glTF`.
    Glb,
    /// An image the decoder reads (its format guessed from its magic, or TGA).
    Image(image::ImageFormat),
    /// Something else, as the words that end "… is *this*, not a glTF file": "a ZIP
    /// archive", "a GIF image", "an empty file", "a file of unknown content (…)".
    Other(String),
}

/// Says what `bytes`, the content of the file at `path`, are. The extension is read only
/// for TGA, the one format here without a magic number.
pub fn file_kind(path: &Path, bytes: &[u8]) -> FileKind {
    if bytes.is_empty() {
        return FileKind::Other("an empty file".to_owned());
    }
    // A file cut inside the magic is a truncated GLB, which the glTF loader reports as one.
    if bytes.starts_with(b"glTF") || b"glTF".starts_with(bytes) {
        return FileKind::Glb;
    }
    let text = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    let first = text.iter().position(|b| !b.is_ascii_whitespace());
    match first.map(|i| text[i]) {
        Some(b'{') => return FileKind::GltfJson,
        Some(b'[') => {
            return FileKind::Other("JSON whose root is an array (glTF's is an object)".into());
        }
        _ => {}
    }
    if let Ok(format) = image::guess_format(bytes) {
        // "P1" to "P7" open many a text file: a netpbm header goes on with white space.
        let netpbm_header = bytes.get(2).is_some_and(|b| b.is_ascii_whitespace());
        if format != image::ImageFormat::Pnm || netpbm_header {
            return if format.reading_enabled() {
                FileKind::Image(format)
            } else {
                FileKind::Other(format!("{} image", with_article(format_name(format))))
            };
        }
    }
    if is_tga(path, bytes) {
        return FileKind::Image(image::ImageFormat::Tga);
    }
    if let Some(what) = other_magic(bytes) {
        return FileKind::Other(what.to_owned());
    }
    if looks_like_obj(bytes) {
        return FileKind::Other("a Wavefront OBJ model".to_owned());
    }
    let head = &bytes[..bytes.len().min(16)];
    let what = match std::str::from_utf8(head) {
        Ok(s) if !s.contains('\0') => format!("a text file starting {:?}", s.trim_end()),
        _ => format!(
            "a file of unknown content (its first bytes are {})",
            head.iter()
                .take(8)
                .map(|b| format!("{b:02x}"))
                .collect::<Vec<_>>()
                .join(" ")
        ),
    };
    FileKind::Other(what)
}

/// "a" or "an" before a format's name.
fn with_article(name: &str) -> String {
    let vowel = name
        .chars()
        .next()
        .is_some_and(|c| "AEIOUaeiou".contains(c));
    format!("{} {name}", if vowel { "an" } else { "a" })
}

/// A format's usual name.
fn format_name(format: image::ImageFormat) -> &'static str {
    use image::ImageFormat as F;
    match format {
        F::Png => "PNG",
        F::Jpeg => "JPEG",
        F::Gif => "GIF",
        F::WebP => "WebP",
        F::Pnm => "netpbm",
        F::Tiff => "TIFF",
        F::Tga => "TGA",
        F::Dds => "DDS",
        F::Bmp => "BMP",
        F::Ico => "ICO",
        F::Hdr => "Radiance HDR",
        F::OpenExr => "OpenEXR",
        F::Farbfeld => "farbfeld",
        F::Avif => "AVIF",
        F::Qoi => "QOI",
        _ => "unnamed",
    }
}

/// The signature that ends a version-2 TGA file.
const TGA_FOOTER: &[u8; 18] = b"TRUEVISION-XFILE.\0";

/// TGA has no magic number: a file is taken as TGA when it carries the version-2 footer, or
/// its name ends in `.tga` and its header is one (a colour-map type of 0 or 1, an image
/// type the format defines).
fn is_tga(path: &Path, bytes: &[u8]) -> bool {
    if bytes.ends_with(TGA_FOOTER) {
        return true;
    }
    let named = path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("tga"));
    named
        && bytes.len() >= 18
        && bytes[1] <= 1
        && matches!(bytes[2], 1 | 2 | 3 | 9 | 10 | 11 | 32 | 33)
}

/// A few common formats that are neither glTF nor images, by their magic.
fn other_magic(bytes: &[u8]) -> Option<&'static str> {
    const MAGICS: &[(&[u8], &str)] = &[
        (b"PK\x03\x04", "a ZIP archive"),
        (b"PK\x05\x06", "a ZIP archive"),
        (b"\x1f\x8b", "a gzip archive"),
        (b"7z\xBC\xAF\x27\x1C", "a 7-Zip archive"),
        (b"%PDF-", "a PDF document"),
        (b"\x7fELF", "an ELF executable"),
        (b"\xABKTX 20\xBB", "a KTX2 texture"),
        (b"\xABKTX 11\xBB", "a KTX texture"),
        (b"Kaydara FBX Binary", "an FBX model"),
        (b"; FBX", "an FBX model"),
        (b"BLENDER", "a Blender file"),
        (b"PXR-USDC", "a USD file"),
        (b"#usda", "a USD file"),
        (b"ply\n", "a PLY model"),
        (b"ply\r\n", "a PLY model"),
        (b"solid ", "an STL model"),
        (b"<?xml", "an XML document"),
        (b"<!DOCTYPE html", "an HTML page"),
        (b"<!doctype html", "an HTML page"),
        (b"<html", "an HTML page"),
    ];
    MAGICS
        .iter()
        .find(|(magic, _)| bytes.starts_with(magic))
        .map(|(_, what)| *what)
}

/// Whether the first lines read as a Wavefront OBJ: comments, then a statement OBJ has.
fn looks_like_obj(bytes: &[u8]) -> bool {
    let head = &bytes[..bytes.len().min(4096)];
    let Ok(text) = std::str::from_utf8(head).or_else(|e| {
        // A cut through a multi-byte character at the 4096th byte is still text.
        std::str::from_utf8(&head[..e.valid_up_to()])
    }) else {
        return false;
    };
    let statement = text
        .lines()
        .map(str::trim_start)
        .find(|l| !l.is_empty() && !l.starts_with('#'));
    statement.is_some_and(|l| {
        [
            "v ", "vt ", "vn ", "f ", "o ", "g ", "mtllib ", "usemtl ", "s ",
        ]
        .iter()
        .any(|k| l.starts_with(k))
    })
}

/// How many bytes of a file [`load_spec`] reads to decide what it is.
const SNIFF_BYTES: usize = 4096;

/// Loads the scene argument `spec` that is not `builtin:NAME`: `image:WRAP:PATH`, or a path
/// decided by its content.
pub(super) fn load_spec(spec: &str) -> Result<Scene, SceneError> {
    if let Some(rest) = spec.strip_prefix(IMAGE_PREFIX) {
        let (wrap, path) = parse_image_spec(spec, rest)?;
        return match sniff(path)? {
            FileKind::Image(format) => load_image_scene(path, format, wrap),
            FileKind::GltfJson | FileKind::Glb => Err(SceneError::NotImage {
                path: path.to_owned(),
                what: "a glTF file".to_owned(),
            }),
            FileKind::Other(what) => Err(SceneError::NotImage {
                path: path.to_owned(),
                what,
            }),
        };
    }
    let path = Path::new(spec);
    match sniff(path)? {
        FileKind::GltfJson | FileKind::Glb => super::gltf_load::load_path(path),
        FileKind::Image(format) => load_image_scene(path, format, WrapMode::Repeat),
        FileKind::Other(what) => Err(SceneError::NotGltf {
            path: path.to_owned(),
            hint: if what.ends_with(" image") {
                format!(
                    " (an image opens as the texture test scene when it is {OPENED_IMAGE_FORMATS})"
                )
            } else {
                String::new()
            },
            what,
        }),
    }
}

/// [`file_kind`] of the file at `path` from its first [`SNIFF_BYTES`] (and, for the TGA
/// footer, its last 18), without reading the rest.
fn sniff(path: &Path) -> Result<FileKind, SceneError> {
    use std::io::{Read, Seek};
    let io = |cause| SceneError::Io {
        path: path.to_owned(),
        cause,
    };
    let mut file = std::fs::File::open(path).map_err(io)?;
    let mut head = Vec::with_capacity(SNIFF_BYTES);
    (&mut file)
        .take(SNIFF_BYTES as u64)
        .read_to_end(&mut head)
        .map_err(io)?;
    let kind = file_kind(path, &head);
    if head.len() < SNIFF_BYTES || !matches!(kind, FileKind::Other(_)) {
        return Ok(kind);
    }
    let mut tail = [0u8; TGA_FOOTER.len()];
    file.seek(std::io::SeekFrom::End(-(TGA_FOOTER.len() as i64)))
        .and_then(|_| file.read_exact(&mut tail))
        .map_err(io)?;
    Ok(if tail == *TGA_FOOTER {
        FileKind::Image(image::ImageFormat::Tga)
    } else {
        kind
    })
}

/// Splits `image:WRAP:PATH` (`rest` is what follows `image:`).
fn parse_image_spec<'a>(spec: &str, rest: &'a str) -> Result<(WrapMode, &'a Path), SceneError> {
    let bad = |reason: String| SceneError::BadImageSpec {
        spec: spec.to_owned(),
        reason,
    };
    let (wrap, path) = rest
        .split_once(':')
        .ok_or_else(|| bad("it is not image:WRAP:PATH".to_owned()))?;
    let wrap = WRAP_NAMES
        .iter()
        .find(|(name, _)| *name == wrap)
        .map(|(_, w)| *w)
        .ok_or_else(|| {
            bad(format!(
                "{wrap:?} is not a wrap mode (repeat, mirror or clamp)"
            ))
        })?;
    if path.is_empty() {
        return Err(bad("the path is empty".to_owned()));
    }
    Ok((wrap, Path::new(path)))
}

/// The test scene of the image at `path` (in `format`), named after its file.
fn load_image_scene(
    path: &Path,
    format: image::ImageFormat,
    wrap: WrapMode,
) -> Result<Scene, SceneError> {
    let bytes = &std::fs::read(path).map_err(|cause| SceneError::Io {
        path: path.to_owned(),
        cause,
    })?;
    let name = path.file_name().map_or_else(
        || path.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    );
    let texture_error = |cause: TextureError| SceneError::ImageTexture {
        path: path.to_owned(),
        cause,
    };
    let mut warnings = Vec::new();
    let texture = if format == image::ImageFormat::Tga {
        let img = decode_tga(&name, bytes).map_err(texture_error)?;
        let storage = crate::texture::storage_for(img.color(), img.width(), img.height());
        check_budget(path, img.width(), img.height(), storage)?;
        Texture::from_dynamic_image(&name, &img, ColorSpace::Srgb).map_err(texture_error)?
    } else {
        // The budget is checked from the header, before the pixels are decoded.
        let (w, h, storage) = Texture::peek_header(&name, bytes).map_err(texture_error)?;
        check_budget(path, w, h, storage)?;
        // 8-bit and 16-bit images are sRGB-decoded like a glTF base colour texture; the
        // decoder's float images (OpenEXR, Radiance HDR) are linear whatever is asked.
        let fitted =
            Texture::decode_fitted(&name, bytes, ColorSpace::Srgb).map_err(texture_error)?;
        if fitted.was_reduced() {
            warnings.push(format!(
                "{}: the {}x{} image was reduced to {}x{} (the limit is {} per side)",
                path.display(),
                fitted.source_width_px,
                fitted.source_height_px,
                fitted.texture.width_px(),
                fitted.texture.height_px(),
                crate::texture::MAX_TEXTURE_SIDE_PX
            ));
        }
        fitted.texture
    };
    let mut scene = super::builtin::image_scene(&name, texture, wrap);
    scene.warnings = warnings;
    Ok(scene)
}

/// Refuses an image whose texture (at its fitted size, in `storage`) and pyramid would
/// exceed the texture-memory budget.
fn check_budget(
    path: &Path,
    width_px: u32,
    height_px: u32,
    storage: TexelStorage,
) -> Result<(), SceneError> {
    let (w, h) = fitted_size(width_px, height_px);
    let bytes = texture_memory_bytes(w, h, storage);
    if bytes > MAX_TEXTURE_MEMORY_BYTES {
        return Err(SceneError::ImageBudget {
            path: path.to_owned(),
            width_px: w,
            height_px: h,
            total_bytes: bytes,
            budget_bytes: MAX_TEXTURE_MEMORY_BYTES,
        });
    }
    Ok(())
}

/// Decodes a TGA, which the format guess of [`Texture::decode`] cannot name, with the same
/// explicit limits and the same guard against a panicking decoder.
fn decode_tga(name: &str, bytes: &[u8]) -> Result<image::DynamicImage, TextureError> {
    let decode = || {
        let mut reader =
            image::ImageReader::with_format(std::io::Cursor::new(bytes), image::ImageFormat::Tga);
        let mut limits = image::Limits::default();
        limits.max_image_width = Some(MAX_DECODE_SIDE_PX);
        limits.max_image_height = Some(MAX_DECODE_SIDE_PX);
        limits.max_alloc = Some(MAX_DECODE_ALLOC_BYTES);
        reader.limits(limits);
        reader.decode().map_err(|cause| TextureError::Decode {
            name: name.to_owned(),
            cause,
        })
    };
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(decode)).unwrap_or_else(|payload| {
        Err(TextureError::Panic {
            name: name.to_owned(),
            message: crate::texture::panic_message(payload.as_ref()),
        })
    })
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use glam::{Vec2, Vec4};

    use super::*;
    use crate::bvh::Bvh;
    use crate::filter::FilterKind;
    use crate::render::{RenderSettings, render_blocking};

    /// A fresh folder for one test's files.
    fn scratch(test: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!(
            "footprint-image-file-{}-{test}",
            std::process::id()
        ));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn encoded(img: &image::DynamicImage, format: image::ImageFormat) -> Vec<u8> {
        let mut out = std::io::Cursor::new(Vec::new());
        img.write_to(&mut out, format).unwrap();
        out.into_inner()
    }

    fn write(dir: &Path, name: &str, bytes: &[u8]) -> String {
        let path = dir.join(name);
        std::fs::write(&path, bytes).unwrap();
        path.to_str().unwrap().to_owned()
    }

    fn grey(w: u32, h: u32, value: u8) -> image::DynamicImage {
        image::DynamicImage::ImageRgba8(image::RgbaImage::from_pixel(
            w,
            h,
            image::Rgba([value, value, value, 255]),
        ))
    }

    #[test]
    fn files_are_told_apart_by_their_content() {
        let p = Path::new("x.bin");
        let kind = |bytes: &[u8]| file_kind(p, bytes);
        let png = encoded(&grey(2, 2, 9), image::ImageFormat::Png);
        assert_eq!(kind(&png), FileKind::Image(image::ImageFormat::Png));
        // A PNG named .gltf is still a PNG.
        assert_eq!(
            file_kind(Path::new("t.gltf"), &png),
            FileKind::Image(image::ImageFormat::Png)
        );
        let jpeg = encoded(
            &image::DynamicImage::ImageRgb8(grey(2, 2, 9).to_rgb8()),
            image::ImageFormat::Jpeg,
        );
        assert_eq!(kind(&jpeg), FileKind::Image(image::ImageFormat::Jpeg));
        assert_eq!(kind(b"  {\"asset\":{}}"), FileKind::GltfJson);
        assert_eq!(kind(b"\xEF\xBB\xBF\n{}"), FileKind::GltfJson);
        assert_eq!(kind(b"glTF\x02\0\0\0"), FileKind::Glb);
        assert_eq!(kind(b"gl"), FileKind::Glb);
        let other = |bytes: &[u8]| match kind(bytes) {
            FileKind::Other(what) => what,
            k => panic!("{k:?}"),
        };
        assert_eq!(other(b"PK\x03\x04rest"), "a ZIP archive");
        assert_eq!(other(b"GIF89a...."), "a GIF image");
        assert_eq!(other(b"BMxxxxxxxx"), "a BMP image");
        assert_eq!(other(b""), "an empty file");
        assert_eq!(
            other(b"# Blender\nmtllib a.mtl\nv 1 2 3\n"),
            "a Wavefront OBJ model"
        );
        assert_eq!(other(b"ply\nformat ascii 1.0\n"), "a PLY model");
        assert_eq!(
            other(b"[1, 2]"),
            "JSON whose root is an array (glTF's is an object)"
        );
        assert_eq!(
            other(b"hello there, reader"),
            "a text file starting \"hello there, rea\""
        );
        // "P1" opens a netpbm header only when white space follows.
        assert_eq!(
            other(b"P1x is text"),
            "a text file starting \"P1x is text\""
        );
        assert_eq!(other(b"P1\n2 2\n0 1 1 0\n"), "a netpbm image");
        assert!(other(&[0, 1, 2, 3, 200, 201]).contains("00 01 02 03 c8 c9"));
    }

    #[test]
    fn tga_is_known_by_its_extension_and_header_or_its_footer() {
        let tga = encoded(&grey(3, 2, 9), image::ImageFormat::Tga);
        assert_eq!(
            file_kind(Path::new("a.TGA"), &tga),
            FileKind::Image(image::ImageFormat::Tga)
        );
        // The image crate writes no footer: without the extension, nothing says TGA.
        assert!(matches!(
            file_kind(Path::new("a.bin"), &tga),
            FileKind::Other(_)
        ));
        let with_footer = [&tga[..], &[0; 8], TGA_FOOTER].concat();
        assert_eq!(
            file_kind(Path::new("a.bin"), &with_footer),
            FileKind::Image(image::ImageFormat::Tga)
        );
        // A text file named .tga is not taken for one.
        assert!(matches!(
            file_kind(Path::new("notes.tga"), b"hello, this is not a targa file"),
            FileKind::Other(_)
        ));
        let dir = scratch("tga");
        let spec = write(&dir, "texture.tga", &tga);
        let scene = Scene::load(&spec).unwrap();
        assert_eq!(scene.name, "texture.tga");
        assert_eq!(
            (scene.textures[0].width_px(), scene.textures[0].height_px()),
            (3, 2)
        );
        // A footer past the first bytes read is found too.
        // Noise, so that the encoder's run-length coding cannot make it small.
        let noise = image::RgbaImage::from_fn(64, 64, |x, y| {
            let v = (crate::fastmath::splitmix64((y * 64 + x) as u64) & 0xff) as u8;
            image::Rgba([v, v / 2, 255 - v, 255])
        });
        let big = encoded(
            &image::DynamicImage::ImageRgba8(noise),
            image::ImageFormat::Tga,
        );
        let big = [&big[..], &[0; 8], TGA_FOOTER].concat();
        assert!(big.len() > SNIFF_BYTES);
        let spec = write(&dir, "texture.targa-without-extension", &big);
        assert_eq!(Scene::load(&spec).unwrap().textures[0].width_px(), 64);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn an_image_opens_as_the_test_scene_with_its_size_name_and_wrap() {
        let dir = scratch("scene");
        let spec = write(
            &dir,
            "photo.png",
            &encoded(&grey(64, 32, 128), image::ImageFormat::Png),
        );
        let scene = Scene::load(&spec).unwrap();
        assert_eq!(scene.name, "photo.png");
        assert!(scene.warnings.is_empty());
        assert_eq!(scene.textures.len(), 1);
        let t = &scene.textures[0];
        assert_eq!((t.width_px(), t.height_px()), (64, 32));
        assert_eq!(t.name(), "photo.png");
        // 8-bit values are sRGB-decoded to linear light.
        let linear = crate::texture::srgb_to_linear(128.0 / 255.0);
        assert!((t.texel(3, 5).x - linear).abs() < 1e-6, "{}", t.texel(3, 5));
        assert_eq!(
            scene
                .cameras
                .iter()
                .map(|c| c.name.as_str())
                .collect::<Vec<_>>(),
            ["grazing", "facing"]
        );
        // Five rotated strips and the facing quad, all bound to the image, repeating.
        assert_eq!(scene.meshes.len(), 6);
        for m in &scene.materials {
            let b = m.base_color_texture.as_ref().unwrap();
            assert_eq!(
                (b.texture, b.wrap_u, b.wrap_v),
                (0, WrapMode::Repeat, WrapMode::Repeat)
            );
            assert!(m.name.starts_with("photo.png "), "{}", m.name);
        }
        let rotations: Vec<f32> = scene
            .materials
            .iter()
            .map(|m| {
                m.base_color_texture
                    .as_ref()
                    .unwrap()
                    .transform
                    .rotation_rad
                    .to_degrees()
            })
            .collect();
        for (got, want) in rotations.iter().zip([0.0, 15.0, 30.0, 45.0, 60.0, 0.0]) {
            assert!((got - want).abs() < 1e-4, "{rotations:?}");
        }
        // The facing quad has the image's aspect (2:1) and carries it once.
        let facing = scene
            .meshes
            .iter()
            .find(|m| m.name == "facing quad")
            .unwrap();
        let (lo, hi) = facing
            .positions
            .iter()
            .fold((glam::Vec3::MAX, glam::Vec3::MIN), |(lo, hi), p| {
                (lo.min(*p), hi.max(*p))
            });
        let size = hi - lo;
        assert!((size.x / size.y - 2.0).abs() < 1e-5, "{size}");
        assert_eq!(size.z, 0.0);
        assert_eq!(facing.tex_coords[0][2], Vec2::ONE);
        // The strips: one repeat is 4 m by 2 m (the image's aspect), so texels are square.
        let strip = &scene.meshes[0];
        let p = strip.positions[2] - strip.positions[0];
        let uv = strip.tex_coords[0][2] - strip.tex_coords[0][0];
        assert!(
            (p.x / uv.x - 4.0).abs() < 1e-4 && (p.z / uv.y - 2.0).abs() < 1e-4,
            "{p} {uv}"
        );
        // Each strip's rotation turns about the image's centre, which sits on the strip's
        // centre line at IMAGE_STRIP_CENTRE_Z_M: there the uv is (0.5, 0.5) at every rotation.
        for m in &scene.meshes[..5] {
            let binding = scene.materials[m.material]
                .base_color_texture
                .as_ref()
                .unwrap();
            let [p0, p1, p3] = [m.positions[0], m.positions[1], m.positions[3]];
            let (s, t) = (
                0.5,
                (super::super::builtin::IMAGE_STRIP_CENTRE_Z_M - p0.z) / (p3.z - p0.z),
            );
            assert!((p1.x - p0.x) > 0.0);
            let uv0 = m.tex_coords[0][0].as_dvec2();
            let span = (m.tex_coords[0][2] - m.tex_coords[0][0]).as_dvec2();
            let uv = uv0 + span * glam::DVec2::new(s, t as f64);
            let turned = binding.transform.apply(uv);
            assert!(
                (turned - glam::DVec2::splat(0.5)).abs().max_element() < 1e-4,
                "{}: {turned}",
                m.name
            );
        }

        for (name, wrap) in WRAP_NAMES {
            let s = Scene::load(&image_scene_spec(&spec, wrap)).unwrap();
            assert_eq!(s.name, "photo.png");
            assert!(
                s.materials.iter().all(|m| {
                    let b = m.base_color_texture.as_ref().unwrap();
                    b.wrap_u == wrap && b.wrap_v == wrap
                }),
                "{name}"
            );
            assert_eq!(
                scene_file(&image_scene_spec(&spec, wrap)),
                Some(Path::new(&spec))
            );
        }
        assert_eq!(
            image_scene_spec("a.png", WrapMode::ClampToEdge),
            "image:clamp:a.png"
        );
        assert_eq!(scene_file("builtin:room"), None);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn float_images_are_linear_and_sixteen_bit_ones_srgb() {
        let dir = scratch("float");
        let exr = image::DynamicImage::ImageRgba32F(image::Rgba32FImage::from_pixel(
            4,
            4,
            image::Rgba([0.5, 0.25, 2.0, 1.0]),
        ));
        let spec = write(
            &dir,
            "half.exr",
            &encoded(&exr, image::ImageFormat::OpenExr),
        );
        let t = Scene::load(&spec).unwrap().textures[0].clone();
        assert_eq!(t.texel(1, 1), Vec4::new(0.5, 0.25, 2.0, 1.0));
        let hdr = image::DynamicImage::ImageRgb32F(image::Rgb32FImage::from_pixel(
            4,
            2,
            image::Rgb([0.5, 0.5, 0.5]),
        ));
        let spec = write(&dir, "sky.hdr", &encoded(&hdr, image::ImageFormat::Hdr));
        let t = Scene::load(&spec).unwrap().textures[0].clone();
        assert!((t.texel(0, 0).x - 0.5).abs() < 0.01, "{}", t.texel(0, 0));
        let png16 = image::DynamicImage::ImageRgba16(image::ImageBuffer::from_pixel(
            2,
            2,
            image::Rgba([32768u16, 0, 65535, 65535]),
        ));
        let spec = write(&dir, "deep.png", &encoded(&png16, image::ImageFormat::Png));
        let t = Scene::load(&spec).unwrap().textures[0].clone();
        let want = crate::texture::srgb_to_linear(32768.0 / 65535.0);
        assert!((t.texel(0, 0).x - want).abs() < 1e-4, "{}", t.texel(0, 0));
        let webp = encoded(&grey(8, 8, 200), image::ImageFormat::WebP);
        let spec = write(&dir, "leaf.webp", &webp);
        let t = Scene::load(&spec).unwrap().textures[0].clone();
        let want = crate::texture::srgb_to_linear(200.0 / 255.0);
        assert!((t.texel(4, 4).x - want).abs() < 1e-4, "{}", t.texel(4, 4));
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn other_files_say_what_they_are_and_name_the_file() {
        let dir = scratch("other");
        let zip = write(&dir, "model.zip", b"PK\x03\x04 and more");
        let e = Scene::load(&zip).unwrap_err().to_string();
        assert_eq!(e, format!("{zip} is a ZIP archive, not a glTF file"));
        let gif = write(&dir, "anim.gif", b"GIF89a\x01\0\x01\0");
        let e = Scene::load(&gif).unwrap_err().to_string();
        assert!(
            e.starts_with(&format!("{gif} is a GIF image, not a glTF file (")),
            "{e}"
        );
        assert!(e.contains(OPENED_IMAGE_FORMATS), "{e}");
        let empty = write(&dir, "empty.gltf", b"");
        let e = Scene::load(&empty).unwrap_err().to_string();
        assert_eq!(e, format!("{empty} is an empty file, not a glTF file"));
        // An image named so but not decodable names the file and the decoder's problem.
        let broken = write(&dir, "broken.png", b"\x89PNG\r\n\x1a\nthis is not a png");
        let e = Scene::load(&broken).unwrap_err().to_string();
        assert!(
            e.starts_with(&format!("cannot open image {broken} as a texture: ")),
            "{e}"
        );
        // glTF JSON still goes to the glTF loader, with its own message.
        let json = write(&dir, "bad.gltf", b"{\"asset\": [1, 2");
        let e = Scene::load(&json).unwrap_err().to_string();
        assert!(e.starts_with(&format!("invalid glTF file {json}")), "{e}");
        assert!(matches!(
            Scene::load(&dir.join("absent.png").display().to_string()),
            Err(SceneError::Io { .. })
        ));
        // image:WRAP:PATH wants a wrap it knows and an image.
        let e = Scene::load("image:wobble:a.png").unwrap_err().to_string();
        assert!(e.contains("\"wobble\" is not a wrap mode"), "{e}");
        let e = Scene::load("image:clamp:").unwrap_err().to_string();
        assert!(e.contains("the path is empty"), "{e}");
        let e = Scene::load(&format!("image:clamp:{json}"))
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with(&format!("{json} is a glTF file, not an image")),
            "{e}"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn the_facing_quad_minified_shows_the_image_s_mean() {
        // A one-texel checkerboard of two colours: any footprint many texels wide integrates
        // to their mean in linear light, whatever its position.
        let (a, b) = ([230u8, 20, 40], [10u8, 90, 250]);
        let img = image::RgbImage::from_fn(256, 256, |x, y| {
            image::Rgb(if (x + y) % 2 == 0 { a } else { b })
        });
        let dir = scratch("mean");
        let spec = write(
            &dir,
            "checks.png",
            &encoded(
                &image::DynamicImage::ImageRgb8(img),
                image::ImageFormat::Png,
            ),
        );
        let scene = Arc::new(Scene::load(&spec).unwrap());
        let bvh = Arc::new(Bvh::build(&scene));
        let camera = scene.camera(1, 32.0 / 18.0).unwrap();
        let (fb, _) = render_blocking(
            Arc::clone(&scene),
            bvh,
            RenderSettings::new(32, 18, camera),
            FilterKind::Quadtree.build_with(&Default::default()),
        );
        let facing = scene
            .meshes
            .iter()
            .position(|m| m.name == "facing quad")
            .unwrap();
        let hit = fb.hit(16, 9);
        assert_eq!(hit.mesh as usize, facing);
        assert!(
            (hit.uv - Vec2::splat(0.5)).abs().max_element() < 0.05,
            "{}",
            hit.uv
        );
        let lin = |c: u8| crate::texture::srgb_to_linear(c as f32 / 255.0);
        let got = fb.color(16, 9);
        for c in 0..3 {
            let want = (lin(a[c]) + lin(b[c])) / 2.0;
            assert!(
                (got[c] - want).abs() < 2e-3,
                "channel {c}: {got} against {want}"
            );
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}
