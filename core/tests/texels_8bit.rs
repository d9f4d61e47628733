//! The 8-bit texel storage (`TexelStorage::Rgba8`) against the f32 conversion it replaces:
//! every texel read from an image's bytes is the float the f32 path makes of `byte / 255`,
//! bit for bit, and so is every pyramid cell built from it; and the bytes a texture and its
//! pyramid take per texel are the ones docs/benchmarks.md states in its *Memory* section.

use footprint_core::texture::pyramid::Pyramid;
use footprint_core::texture::{ColorSpace, TexelStorage, Texture};
use proptest::prelude::*;

/// The texture the f32 path makes of straight-alpha bytes: each byte as `byte / 255`.
fn f32_texture(w: u32, h: u32, bytes: &[u8], space: ColorSpace) -> Texture {
    let values: Vec<f32> = bytes.iter().map(|&b| b as f32 / 255.0).collect();
    Texture::from_straight_rgba("f32", w, h, &values, space).unwrap()
}

fn bits(v: glam::Vec4) -> [u32; 4] {
    v.to_array().map(f32::to_bits)
}

fn space_strategy() -> impl Strategy<Value = ColorSpace> {
    prop_oneof![Just(ColorSpace::Srgb), Just(ColorSpace::Linear)]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn eight_bit_texels_and_pyramids_equal_the_f32_conversions(
        (w, h, bytes) in (1u32..40, 1u32..40).prop_flat_map(|(w, h)| {
            (Just(w), Just(h), proptest::collection::vec(any::<u8>(), (w * h * 4) as usize))
        }),
        space in space_strategy(),
    ) {
        let eight = Texture::from_straight_rgba8("u8", w, h, bytes.clone(), space).unwrap();
        let float = f32_texture(w, h, &bytes, space);
        prop_assert_eq!(eight.storage(), TexelStorage::Rgba8);
        prop_assert_eq!(float.storage(), TexelStorage::LinearF32);
        for y in 0..h {
            for x in 0..w {
                prop_assert_eq!(bits(eight.texel(x, y)), bits(float.texel(x, y)), "({}, {})", x, y);
            }
        }
        for (a, b) in eight.texels().iter().zip(float.texels().iter()) {
            prop_assert_eq!(bits(a), bits(b));
        }
        // The pyramid built from the bytes is the one built from the floats, cell for cell.
        let (pa, pb) = (Pyramid::build(&eight), Pyramid::build(&float));
        prop_assert_eq!(pa.finest_level(), pb.finest_level());
        for level in 0..=pa.finest_level() {
            let (la, lb) = (pa.level(level), pb.level(level));
            prop_assert!(la.iter().zip(lb).all(|(a, b)| bits(*a) == bits(*b)), "level {}", level);
        }
    }
}

#[test]
fn every_byte_decodes_to_the_f32_conversions_value() {
    // All 256 values in every channel position, alpha among them.
    let bytes: Vec<u8> = (0..=255u8).flat_map(|b| [b, 255 - b, b / 2, b]).collect();
    for space in [ColorSpace::Srgb, ColorSpace::Linear] {
        let eight = Texture::from_straight_rgba8("u8", 16, 16, bytes.clone(), space).unwrap();
        let float = f32_texture(16, 16, &bytes, space);
        let (a, b): (Vec<_>, Vec<_>) = (eight.texels().to_vec(), float.texels().to_vec());
        assert!(
            a.iter().zip(&b).all(|(x, y)| bits(*x) == bits(*y)),
            "{space:?}"
        );
        assert_eq!(eight.texels(), float.texels());
    }
}

#[test]
fn grey_grey_alpha_rgb_and_rgba_pngs_keep_their_bytes_and_decode_as_the_f32_path() {
    // The f32 path read grey as r = g = b and a missing alpha as 1; the widening to RGBA
    // bytes must give the same texels.
    let (w, h) = (23u32, 9u32);
    let byte = |x: u32, y: u32, c: u32| ((x * 37 + y * 101 + c * 71) % 256) as u8;
    let cases: Vec<(&str, image::DynamicImage, Vec<u8>)> = vec![
        (
            "grey",
            image::DynamicImage::ImageLuma8(image::GrayImage::from_fn(w, h, |x, y| {
                image::Luma([byte(x, y, 0)])
            })),
            (0..h)
                .flat_map(|y| (0..w).flat_map(move |x| [byte(x, y, 0); 3].into_iter().chain([255])))
                .collect(),
        ),
        (
            "grey-alpha",
            image::DynamicImage::ImageLumaA8(image::GrayAlphaImage::from_fn(w, h, |x, y| {
                image::LumaA([byte(x, y, 0), byte(x, y, 3)])
            })),
            (0..h)
                .flat_map(|y| {
                    (0..w).flat_map(move |x| [byte(x, y, 0); 3].into_iter().chain([byte(x, y, 3)]))
                })
                .collect(),
        ),
        (
            "rgb",
            image::DynamicImage::ImageRgb8(image::RgbImage::from_fn(w, h, |x, y| {
                image::Rgb([byte(x, y, 0), byte(x, y, 1), byte(x, y, 2)])
            })),
            (0..h)
                .flat_map(|y| {
                    (0..w).flat_map(move |x| [byte(x, y, 0), byte(x, y, 1), byte(x, y, 2), 255])
                })
                .collect(),
        ),
        (
            "rgba",
            image::DynamicImage::ImageRgba8(image::RgbaImage::from_fn(w, h, |x, y| {
                image::Rgba([byte(x, y, 0), byte(x, y, 1), byte(x, y, 2), byte(x, y, 3)])
            })),
            (0..h)
                .flat_map(|y| (0..w).flat_map(move |x| (0..4).map(move |c| byte(x, y, c))))
                .collect(),
        ),
    ];
    for (what, img, rgba) in cases {
        let mut png = Vec::new();
        img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
            .unwrap();
        for space in [ColorSpace::Srgb, ColorSpace::Linear] {
            let decoded = Texture::decode(what, &png, space).unwrap();
            assert_eq!(decoded.storage(), TexelStorage::Rgba8, "{what}");
            let from_image = Texture::from_dynamic_image(what, &img, space).unwrap();
            let float = f32_texture(w, h, &rgba, space);
            for t in [&decoded, &from_image] {
                let same = t
                    .texels()
                    .iter()
                    .zip(float.texels().iter())
                    .all(|(a, b)| bits(a) == bits(b));
                assert!(same, "{what} {space:?}");
            }
        }
    }
}

/// A number in the *Memory* section's table of docs/benchmarks.md: the row whose first cell
/// starts with `row`, column `column` (0 = the first cell).
fn documented(row: &str, column: usize) -> f64 {
    let doc = include_str!("../../docs/benchmarks.md");
    let section = doc
        .split("\n## Memory")
        .nth(1)
        .expect("docs/benchmarks.md has a Memory section");
    let line = section
        .lines()
        .find(|l| l.starts_with(&format!("| {row}")))
        .unwrap_or_else(|| panic!("no row {row:?} in the Memory table"));
    let cell = line.split('|').nth(column + 1).expect("the column").trim();
    cell.parse()
        .unwrap_or_else(|_| panic!("{cell:?} in row {row:?} is not a number"))
}

#[test]
fn bytes_per_texel_are_the_documented_ones() {
    // An 8-bit PNG at its own size keeps its bytes; a 16-bit one is f32.
    let png = |img: image::DynamicImage| {
        let mut bytes = Vec::new();
        img.write_to(
            &mut std::io::Cursor::new(&mut bytes),
            image::ImageFormat::Png,
        )
        .unwrap();
        bytes
    };
    let side = 64u32;
    let rgba8 = png(image::DynamicImage::ImageRgba8(image::RgbaImage::from_fn(
        side,
        side,
        |x, y| image::Rgba([x as u8, y as u8, (x ^ y) as u8, 200]),
    )));
    let rgba16 = png(image::DynamicImage::ImageRgba16(
        image::ImageBuffer::from_fn(side, side, |x, y| {
            image::Rgba([x as u16 * 999, y as u16, 7, 65535])
        }),
    ));
    let texels = (side * side) as f64;
    for (row, bytes) in [("8-bit", &rgba8), ("16-bit", &rgba16)] {
        let t = Texture::decode(row, bytes, ColorSpace::Srgb).unwrap();
        let p = Pyramid::build(&t);
        assert_eq!(
            t.size_bytes() as f64 / texels,
            documented(row, 1),
            "{row}: texture"
        );
        // The pyramid of a 2^N texture: its cells over its finest level's texels.
        let per_texel = p.size_bytes() as f64 / texels;
        assert!(
            (per_texel - documented(row, 2)).abs() < 0.01,
            "{row}: pyramid {per_texel}"
        );
    }
}
