//! The picture: the inspector's texture view as an image (a window of one pyramid level,
//! magnified, with the overlay and its labels drawn in), and the colours the viewer's legend
//! shares with it.

use super::InspectorOverlay;
use crate::raster;
use crate::texture::wrap::WrapMode;

/// A distinct colour per pyramid level for the cells the walk read (the viewer's legend and
/// [`draw_overlay`] use the same).
pub fn level_color(level: u32) -> [u8; 3] {
    const PALETTE: [[u8; 3]; 14] = [
        [230, 25, 75],
        [245, 130, 48],
        [255, 225, 25],
        [210, 245, 60],
        [60, 180, 75],
        [70, 240, 240],
        [0, 130, 200],
        [145, 30, 180],
        [240, 50, 230],
        [250, 190, 212],
        [170, 110, 40],
        [128, 0, 0],
        [0, 0, 128],
        [128, 128, 128],
    ];
    PALETTE[(level as usize).min(PALETTE.len() - 1)]
}

/// The inspector's texture view as an image: the level window `window` (covering
/// `window_uv`) magnified `scale` times (nearest: cells stay squares, 1 to 64 output pixels
/// per cell), with the cells the walk read (whole cells tinted, partial cells outlined, in
/// their level's colour), the fragments (white outlines; where the bilinear reconstruction
/// widened them, the cut's rectangles inside in [`CUT_FRAGMENT_COLOR`]), the neighbours'
/// footprints (cyan), the Gaussian kernel's squares ([`GAUSS_PART_COLOR`]), the exact mode's
/// widened quad ([`INTEGRATED_QUAD_COLOR`]), the quad (yellow), and with `aniso` its probes
/// on the major axis ([`PROBE_COLOR`]), with `stf` its sample's point and cell
/// ([`STF_SAMPLE_COLOR`]).
pub fn draw_overlay(
    window: &image::RgbaImage,
    window_uv: [f64; 4],
    overlay: &InspectorOverlay,
    neighbours: &[[[f64; 2]; 4]],
    scale: u32,
) -> image::RgbaImage {
    let scale = scale.clamp(1, 64);
    let (w, h) = (window.width() * scale, window.height() * scale);
    let mut img = image::RgbaImage::from_fn(w, h, |x, y| *window.get_pixel(x / scale, y / scale));
    let du = (window_uv[2] - window_uv[0]).max(1e-300);
    let dv = (window_uv[3] - window_uv[1]).max(1e-300);
    let to = |u: f64, v: f64| {
        (
            (u - window_uv[0]) / du * w as f64,
            (v - window_uv[1]) / dv * h as f64,
        )
    };
    let blend = |img: &mut image::RgbaImage, x: i64, y: i64, c: [u8; 3], a: f32| {
        if x < 0 || y < 0 || x >= w as i64 || y >= h as i64 {
            return;
        }
        let p = img.get_pixel_mut(x as u32, y as u32);
        for k in 0..3 {
            p[k] = (p[k] as f32 * (1.0 - a) + c[k] as f32 * a).round() as u8;
        }
    };
    let rect = |img: &mut image::RgbaImage, r: [f64; 4], c: [u8; 3], fill: bool| {
        let (x0, y0) = to(r[0], r[1]);
        let (x1, y1) = to(r[2], r[3]);
        let (x0, y0, x1, y1) = (
            x0.floor() as i64,
            y0.floor() as i64,
            x1.ceil() as i64 - 1,
            y1.ceil() as i64 - 1,
        );
        // Off-window shapes are skipped whole: a shape far outside would only cost time.
        if x1 < 0 || y1 < 0 || x0 >= w as i64 || y0 >= h as i64 {
            return;
        }
        for y in y0.max(0)..=y1.min(h as i64 - 1) {
            for x in x0.max(0)..=x1.min(w as i64 - 1) {
                let edge = x == x0 || x == x1 || y == y0 || y == y1;
                if edge {
                    blend(img, x, y, c, 1.0);
                } else if fill {
                    blend(img, x, y, c, 0.35);
                }
            }
        }
    };
    for (_, cell) in &overlay.cells {
        rect(&mut img, cell.rect, level_color(cell.level), cell.whole);
    }
    // Under the bilinear reconstruction the cut's rectangles (grey) lie inside the widened
    // ones that were integrated (white).
    if overlay.widened {
        for f in &overlay.cut_fragments {
            rect(&mut img, *f, CUT_FRAGMENT_COLOR, false);
        }
    }
    for f in &overlay.fragments {
        rect(&mut img, *f, [255, 255, 255], false);
    }
    let line = |img: &mut image::RgbaImage, a: (f64, f64), b: (f64, f64), c: [u8; 3]| {
        let n = ((b.0 - a.0).abs().max((b.1 - a.1).abs()).ceil() as usize).clamp(1, 1 << 16);
        for i in 0..=n {
            let t = i as f64 / n as f64;
            let (x, y) = (a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t);
            if x.is_finite() && y.is_finite() {
                blend(img, x.floor() as i64, y.floor() as i64, c, 1.0);
            }
        }
    };
    let polygon = |img: &mut image::RgbaImage, q: &[[f64; 2]; 4], c: [u8; 3]| {
        for i in 0..4 {
            let (p, r) = (q[i], q[(i + 1) % 4]);
            line(img, to(p[0], p[1]), to(r[0], r[1]), c);
        }
    };
    // The labels the viewer writes, in the project's own 5×7 font: each fragment's number,
    // each Gaussian square's weight, and a boundary cell's weight where the cell is wide
    // enough on the picture to hold it. They go under the outlines drawn next, so that no
    // label hides the quad.
    let label_at = |img: &mut image::RgbaImage, (x, y): (f64, f64), text: &str, c: [u8; 3]| {
        if x.is_finite() && y.is_finite() {
            draw_label(img, x.floor() as i64, y.floor() as i64, text, c);
        }
    };
    for (i, f) in overlay.fragments.iter().enumerate() {
        label_at(
            &mut img,
            to(f[0], f[1]),
            &format!("{}", i + 1),
            [255, 255, 255],
        );
    }
    for g in &overlay.gauss_parts {
        let corner = g.quad[0];
        let text = format!("W {:.3}", g.weight);
        label_at(&mut img, to(corner[0], corner[1]), &text, GAUSS_PART_COLOR);
    }
    let label_px = |text: &str| (raster::text_width_px(text, 1) as f64 + 1.0) * LABEL_GLYPH_PX;
    for (_, cell) in overlay.cells.iter().filter(|(_, c)| !c.whole) {
        let text = format!("{:.2}", cell.weight);
        let (x0, y0) = to(cell.rect[0], cell.rect[1]);
        let (x1, _) = to(cell.rect[2], cell.rect[3]);
        if x1 - x0 >= label_px(&text) + 4.0 {
            label_at(&mut img, (x0 + 2.0, y0 + 2.0), &text, [255, 255, 255]);
        }
    }
    for n in neighbours {
        polygon(&mut img, n, [0, 220, 255]);
    }
    for g in &overlay.gauss_parts {
        polygon(&mut img, &g.quad, GAUSS_PART_COLOR);
    }
    if let Some(q) = &overlay.integrated_quad {
        polygon(&mut img, q, INTEGRATED_QUAD_COLOR);
    }
    polygon(&mut img, &overlay.quad, [255, 200, 0]);
    // A point as a small cross of `r` picture pixels, clipped like everything else.
    let cross = |img: &mut image::RgbaImage, (x, y): (f64, f64), r: f64, c: [u8; 3]| {
        line(img, (x - r, y), (x + r, y), c);
        line(img, (x, y - r), (x, y + r), c);
    };
    if let Some(p) = &overlay.probes {
        let [a, b] = p.axis;
        line(&mut img, to(a[0], a[1]), to(b[0], b[1]), PROBE_COLOR);
        for c in &p.centres {
            cross(&mut img, to(c[0], c[1]), 3.0, PROBE_COLOR);
        }
    }
    if let Some(s) = &overlay.stf_sample {
        rect(&mut img, s.cell, STF_SAMPLE_COLOR, false);
        cross(&mut img, to(s.point[0], s.point[1]), 4.0, STF_SAMPLE_COLOR);
    }
    img
}

/// The side of one font pixel of [`draw_overlay`]'s labels, in picture pixels: 5×7 glyphs
/// drawn at 2× read at any export scale.
pub(super) const LABEL_GLYPH_PX: f64 = 2.0;

/// Writes `text` with its top-left at (`x`, `y`) in the 5×7 font at [`LABEL_GLYPH_PX`], on a
/// dark box so that it reads over any texture; what falls outside the picture is clipped.
pub(super) fn draw_label(img: &mut image::RgbaImage, x: i64, y: i64, text: &str, color: [u8; 3]) {
    let g = LABEL_GLYPH_PX as i64;
    let (w, h) = (img.width() as i64, img.height() as i64);
    let mut put = |px: i64, py: i64, c: [u8; 3]| {
        if px >= 0 && py >= 0 && px < w && py < h {
            let p = img.get_pixel_mut(px as u32, py as u32);
            p[0] = c[0];
            p[1] = c[1];
            p[2] = c[2];
        }
    };
    let box_w = raster::text_width_px(text, g as u32) as i64 + g;
    let box_h = (i64::from(raster::GLYPH_HEIGHT) + 2) * g;
    for py in y..y + box_h {
        for px in x..x + box_w {
            put(px, py, [0, 0, 0]);
        }
    }
    // The glyphs inside the box, one font pixel in from its corner.
    raster::draw_text(x + g, y + g, g as u32, text, |px, py| put(px, py, color));
}

/// The colour of the cut's rectangles where the bilinear reconstruction widened them (the
/// viewer's legend and [`draw_overlay`] use it).
pub const CUT_FRAGMENT_COLOR: [u8; 3] = [150, 150, 150];

/// The colour of the exact mode's widened quad.
pub const INTEGRATED_QUAD_COLOR: [u8; 3] = [255, 120, 0];

/// The colour of the Gaussian kernel's squares.
pub const GAUSS_PART_COLOR: [u8; 3] = [255, 80, 255];

/// The colour of `aniso`'s probes and the major axis they lie on.
pub const PROBE_COLOR: [u8; 3] = [60, 255, 120];

/// The colour of `stf`'s sample: the point drawn and the cell it read.
pub const STF_SAMPLE_COLOR: [u8; 3] = [255, 60, 60];

/// A window of one pyramid level centred on `centre_uv`, at most `max_side` cells on a side,
/// as sRGB bytes: the inspector's texture view. Returns the image and the uv rectangle
/// [u_min, v_min, u_max, v_max] it covers, in `centre_uv`'s own period: a window near an
/// edge reaches past it and shows the texture as the sampler continues it (`wrap_u`,
/// `wrap_v`), so a footprint across u = 0 is seen whole, not cut at the edge.
pub fn level_window(
    pyramid: &crate::texture::pyramid::Pyramid,
    level: u32,
    centre_uv: [f64; 2],
    max_side: u32,
    wrap_u: WrapMode,
    wrap_v: WrapMode,
) -> (image::RgbaImage, [f64; 4]) {
    let level = level.min(pyramid.finest_level());
    let cells = 1u64 << level;
    let side = (max_side.max(1) as u64).min(cells) as i64;
    // Far-away or non-finite centres are kept to a range where cell indices stay exact.
    let start = |c: f64| -> i64 {
        let cell = (c * cells as f64).floor();
        let cell = if cell.is_finite() {
            cell.clamp(-1e15, 1e15)
        } else {
            0.0
        };
        cell as i64 - side / 2
    };
    let (col0, row0) = (start(centre_uv[0]), start(centre_uv[1]));
    let n = cells as u32;
    let img = image::RgbaImage::from_fn(side as u32, side as u32, |x, y| {
        let row = wrap_v.wrap_index((row0 + i64::from(y)) as f64, n);
        let col = wrap_u.wrap_index((col0 + i64::from(x)) as f64, n);
        image::Rgba(crate::texture::encode_srgb8_fast(
            pyramid.cell(level, row, col),
        ))
    });
    let size = 1.0 / cells as f64;
    (
        img,
        [
            col0 as f64 * size,
            row0 as f64 * size,
            (col0 + side) as f64 * size,
            (row0 + side) as f64 * size,
        ],
    )
}
