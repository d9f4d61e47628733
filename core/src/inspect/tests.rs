//! The inspection checked against the renderer, the overlay against the walk's trace, and
//! the picture against the pixels it must hold.

use std::sync::Arc;

use super::picture::{LABEL_GLYPH_PX, draw_label};
use super::*;
use crate::bvh::Bvh;
use crate::filter::{FilterKind, FilterOptions, FilterStats, PyramidCache};
use crate::footprint::FootprintKind;
use crate::render::{RenderSettings, render_blocking};
use crate::scene::Scene;
use crate::texture::wrap::WrapMode;

fn setup() -> (Arc<Scene>, Arc<Bvh>, RenderSettings) {
    let scene = Arc::new(Scene::load("builtin:checker").unwrap());
    let bvh = Arc::new(Bvh::build(&scene));
    let camera = scene.camera(0, 2.0).unwrap();
    (scene, bvh, RenderSettings::new(160, 80, camera))
}

#[test]
fn the_inspection_is_what_the_renderer_integrated() {
    use crate::filter::Reconstruction;
    use crate::footprint::fragments::FragmentMode;
    let nearest = FilterOptions {
        reconstruction: Reconstruction::Nearest,
        ..FilterOptions::default()
    };
    let cells = FilterOptions {
        fragments: FragmentMode::CellSlabs,
        ..FilterOptions::default()
    };
    for options in [FilterOptions::default(), nearest, cells] {
        inspection_matches_the_render(options);
    }
}

fn inspection_matches_the_render(options: FilterOptions) {
    let (scene, bvh, settings) = setup();
    let cache = Arc::new(PyramidCache::default());
    let filter = FilterKind::Quadtree.build_shared(&options, &cache);
    let (fb, _) = render_blocking(scene.clone(), bvh.clone(), settings.clone(), filter);
    let mut textured = 0;
    for (x, y) in [(80, 70), (20, 60), (150, 45), (100, 42), (5, 5)] {
        let i = inspect_pixel(
            &scene,
            &bvh,
            &settings,
            FilterKind::Quadtree,
            &options,
            &cache,
            [x, y],
        )
        .unwrap();
        let stats = fb.stat(x, y);
        if let Some(s) = &i.stats {
            textured += 1;
            // Same statistics as the framebuffer's pixel: the same sample was filtered.
            assert_eq!(*s, stats, "pixel ({x}, {y})");
            assert_eq!(i.k, stats.level.map(|k| k as u32));
            let frags = i.fragments.as_ref().unwrap();
            // The exact mode integrates the quad as one detail (its pieces are counted in
            // the statistics); a cover lists each fragment.
            if options.fragments == crate::footprint::fragments::FragmentMode::Exact {
                assert_eq!(frags.len(), 1);
                // Without widening, the integrated area is the quad's.
                if options.reconstruction == crate::filter::Reconstruction::Nearest {
                    let area = i.quad_area.unwrap();
                    let got = i.fragments_area.unwrap();
                    assert!((got - area).abs() <= 1e-9 + 1e-6 * area, "{got} vs {area}");
                }
            } else {
                assert_eq!(frags.len() as u32, stats.fragments);
            }
            // The overlay's cells per level are the walk's, level by level.
            let o = i.overlay().unwrap();
            for level in 0..crate::filter::LEVEL_SLOTS {
                assert_eq!(
                    o.whole_by_level[level] + o.partial_by_level[level],
                    stats.cells_by_level.0[level] as u64,
                    "pixel ({x}, {y}) level {level}"
                );
            }
            // The listed pieces sum to the returned colour (Σ weighted / Σ area).
            let (w, a) = frags.iter().fold(([0.0f64; 4], 0.0), |(w, a), f| {
                ([0, 1, 2, 3].map(|c| w[c] + f.weighted_rgba[c]), a + f.area)
            });
            let color = i.rgba.as_ref().unwrap()["quadtree"];
            for c in 0..4 {
                assert!(
                    (w[c] / a - color[c] as f64).abs() < 1e-5,
                    "pixel ({x}, {y}) channel {c}"
                );
            }
        }
    }
    assert!(textured >= 3);
    assert!(
        inspect_pixel(
            &scene,
            &bvh,
            &settings,
            FilterKind::Quadtree,
            &options,
            &cache,
            [160, 0]
        )
        .is_none()
    );
}

/// Pixels of the 160 × 80 checker view on the ground, from near to the horizon.
const GROUND: [(u32, u32); 4] = [(80, 70), (20, 60), (150, 45), (100, 42)];

fn inspect_with(options: &FilterOptions, x: u32, y: u32) -> (PixelInspection, Arc<Scene>) {
    let (scene, bvh, settings) = setup();
    let cache = Arc::new(PyramidCache::default());
    let i = inspect_pixel(
        &scene,
        &bvh,
        &settings,
        FilterKind::Quadtree,
        options,
        &cache,
        [x, y],
    )
    .unwrap();
    (i, scene)
}

fn shoelace(q: &[[f64; 2]; 4]) -> f64 {
    (0..4)
        .map(|k| {
            let (p, r) = (q[k], q[(k + 1) % 4]);
            p[0] * r[1] - r[0] * p[1]
        })
        .sum::<f64>()
        .abs()
        * 0.5
}

/// Whether `p` lies inside the convex quad `q` (either winding).
fn inside_convex(q: &[[f64; 2]; 4], p: [f64; 2]) -> bool {
    let side = |k: usize| {
        let (a, b) = (q[k], q[(k + 1) % 4]);
        (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0])
    };
    let s: Vec<f64> = (0..4).map(side).collect();
    s.iter().all(|&v| v > 0.0) || s.iter().all(|&v| v < 0.0)
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs()) + 1e-300
}

#[test]
fn the_gauss_parts_are_the_squares_the_filter_weighted() {
    use crate::filter::PixelFilter;
    let (scene, bvh, settings) = setup();
    let cache = Arc::new(PyramidCache::default());
    let mut checked = 0;
    for fragments in [
        crate::footprint::fragments::FragmentMode::Exact,
        crate::footprint::fragments::FragmentMode::CellSlabs,
    ] {
        let options = FilterOptions {
            pixel_filter: PixelFilter::Gauss,
            fragments,
            ..FilterOptions::default()
        };
        let filter = FilterKind::Quadtree.build_shared(&options, &cache);
        let (fb, _) = render_blocking(scene.clone(), bvh.clone(), settings.clone(), filter);
        for (x, y) in GROUND {
            let i = inspect_pixel(
                &scene,
                &bvh,
                &settings,
                FilterKind::Quadtree,
                &options,
                &cache,
                [x, y],
            )
            .unwrap();
            let parts = i.gauss_parts.as_ref().expect("Gaussian kernel");
            assert_eq!(parts.len(), 3);
            // The kernel's weights, and the pixel's colour is exactly their weighted sum
            // of the parts' colours (accumulated as the filter does, in f64).
            let mut color = glam::DVec4::ZERO;
            let mut stats = FilterStats::default();
            for (part, (half, weight)) in parts.iter().zip(crate::filter::GAUSS_SQUARES) {
                assert_eq!((part.half_width_px, part.weight), (half, weight));
                color += glam::Vec4::from_array(part.rgba).as_dvec4() * part.weight;
                stats.level = Some(
                    stats.level.unwrap_or(0.0)
                        + part.stats.level.unwrap_or(0.0) * part.weight as f32,
                );
                stats.fragments += part.stats.fragments;
                stats.cells_read += part.stats.cells_read;
                stats.cells_by_level.merge(&part.stats.cells_by_level);
            }
            assert_eq!(
                color.as_vec4().to_array(),
                i.rgba.as_ref().unwrap()["quadtree"]
            );
            // What the parts read is what the renderer's pixel read.
            assert_eq!(stats, fb.stat(x, y), "pixel ({x}, {y})");
            assert_eq!(i.stats, Some(stats));
            // Nested squares about one centre: each area grows with the square's, and
            // each smaller square lies inside the next.
            for pair in parts.windows(2) {
                let ratio = pair[1].area_uv / pair[0].area_uv;
                let expect = (pair[1].half_width_px / pair[0].half_width_px).powi(2);
                assert!(close(ratio, expect, 0.2), "{ratio} vs {expect}");
                for p in pair[0].uv {
                    assert!(inside_convex(&pair[1].uv, p), "pixel ({x}, {y})");
                }
            }
            // The overlay draws them, moved with the quad.
            let o = i.overlay().unwrap();
            assert_eq!(o.gauss_parts.len(), 3);
            assert!(close(
                shoelace(&o.gauss_parts[0].quad),
                parts[0].area_uv,
                1e-6
            ));
            checked += 1;
        }
    }
    assert_eq!(checked, 8);
    // The box kernel has none.
    let (i, _) = inspect_with(&FilterOptions::default(), 80, 70);
    assert!(i.gauss_parts.is_none());
    assert!(i.overlay().unwrap().gauss_parts.is_empty());
}

#[test]
fn widened_fragments_are_what_was_integrated_and_hold_the_cut_ones() {
    use crate::filter::Reconstruction;
    use crate::footprint::fragments::FragmentMode;
    for reconstruction in [Reconstruction::Bilinear, Reconstruction::Nearest] {
        let options = FilterOptions {
            fragments: FragmentMode::CellSlabs,
            reconstruction,
            ..FilterOptions::default()
        };
        for (x, y) in GROUND {
            let (i, _) = inspect_with(&options, x, y);
            let frags = i.fragments.as_ref().unwrap();
            let fp = i.footprint.as_ref().unwrap();
            // The cut rectangles are the cut of the quad, in order.
            let mut cut = Vec::new();
            crate::footprint::fragments::cut(
                &fp.uv.map(glam::DVec2::from_array),
                FragmentMode::CellSlabs,
                i.k.unwrap(),
                &mut cut,
            );
            assert_eq!(cut.len(), frags.len());
            for (f, c) in frags.iter().zip(&cut) {
                let c = [c.u_min, c.v_min, c.u_max, c.v_max];
                // What was integrated is `rect`: its area is the integral's.
                let area = (f.rect[2] - f.rect[0]) * (f.rect[3] - f.rect[1]);
                assert!(close(area, f.area, 1e-12), "{area} vs {}", f.area);
                match reconstruction {
                    Reconstruction::Nearest => {
                        assert_eq!(f.cut_rect, None);
                        assert_eq!(f.rect, c);
                    }
                    Reconstruction::Bilinear => {
                        assert_eq!(f.cut_rect, Some(c));
                        // Widened on every side the stack allows, never narrowed.
                        assert!(f.rect[0] <= c[0] && f.rect[1] <= c[1]);
                        assert!(f.rect[2] >= c[2] && f.rect[3] >= c[3]);
                        assert!(f.rect != c);
                    }
                }
            }
            let o = i.overlay().unwrap();
            assert_eq!(o.widened, reconstruction == Reconstruction::Bilinear);
            for (w, c) in o.fragments.iter().zip(&o.cut_fragments) {
                assert!(w[0] <= c[0] && w[1] <= c[1] && w[2] >= c[2] && w[3] >= c[3]);
            }
        }
    }
    // The exact mode integrates the quad itself under the nearest reconstruction, and
    // under the bilinear one on a level coarser than N the widened quad, whose area is
    // the integral's.
    let mut widened = 0;
    // The checker's texture is 128² (N = 7): near pixels integrate on the texels, so a
    // fixed coarser level is tried too.
    let coarse = FilterOptions {
        lod: crate::footprint::lod::LodChoice::Fixed(5),
        ..FilterOptions::default()
    };
    for ((x, y), options) in GROUND
        .into_iter()
        .flat_map(|p| [(p, FilterOptions::default()), (p, coarse)])
    {
        let (i, _) = inspect_with(&options, x, y);
        let f = &i.fragments.as_ref().unwrap()[0];
        let finest = i.texture.as_ref().unwrap().as_ref().unwrap().finest_level;
        if i.k.unwrap() < finest {
            let q = f.integrated_quad.expect("widened");
            assert!(
                close(shoelace(&q), f.area, 1e-9),
                "{} vs {}",
                shoelace(&q),
                f.area
            );
            assert!(shoelace(&q) > i.quad_area.unwrap());
            assert!(i.overlay().unwrap().integrated_quad.is_some());
            widened += 1;
        } else {
            assert!(f.integrated_quad.is_none());
        }
        let nearest = FilterOptions {
            reconstruction: Reconstruction::Nearest,
            ..FilterOptions::default()
        };
        let (i, _) = inspect_with(&nearest, x, y);
        assert!(i.fragments.as_ref().unwrap()[0].integrated_quad.is_none());
        assert!(i.overlay().unwrap().integrated_quad.is_none());
    }
    assert!(widened >= 5, "{widened}");
}

#[test]
fn the_exact_modes_boundary_cells_and_whole_cells_sum_to_the_quad() {
    use crate::filter::Reconstruction;
    let nearest = FilterOptions {
        reconstruction: Reconstruction::Nearest,
        ..FilterOptions::default()
    };
    let cache = PyramidCache::default();
    let mut boundary = 0;
    for (x, y) in GROUND {
        let (i, scene) = inspect_with(&nearest, x, y);
        let o = i.overlay().unwrap();
        let k = i.k.unwrap();
        let tex = &scene.textures[i.texture.as_ref().unwrap().as_ref().unwrap().index];
        let prepared = cache.get(tex);
        let area: f64 = o.cells.iter().map(|(_, c)| c.overlap_area).sum();
        let quad_area = i.quad_area.unwrap();
        // The cells add up to the integral's area; that is the quad's to rounding (the
        // integral sums per-row strip areas, the quad's area is one shoelace).
        let integrated = i.fragments.as_ref().unwrap()[0].area;
        assert!(close(area, integrated, 1e-12), "{area} vs {integrated}");
        assert!(close(area, quad_area, 1e-7), "{area} vs {quad_area}");
        // Σ whole cells' colour × area + Σ boundary cells' colour × exact overlap is the
        // quad's integral: divided by its area, the pixel's colour.
        let mut weighted = glam::DVec4::ZERO;
        for (_, c) in &o.cells {
            let color = match c.rgba {
                Some(rgba) => {
                    assert!(!c.whole && c.level == k);
                    assert!(c.weight > 0.0 && c.weight <= 1.0 + 1e-12, "{}", c.weight);
                    let size = 1.0 / (1u64 << k) as f64;
                    assert!(close(c.weight * size * size, c.overlap_area, 1e-12));
                    boundary += 1;
                    glam::Vec4::from_array(rgba)
                }
                None => prepared.pyramid().cell(c.level, c.row, c.col),
            };
            weighted += color.as_dvec4() * c.overlap_area;
        }
        let color = i.rgba.as_ref().unwrap()["quadtree"];
        for ch in 0..4 {
            let got = weighted[ch] / quad_area;
            assert!((got - color[ch] as f64).abs() < 1e-5, "channel {ch}: {got}");
        }
    }
    assert!(boundary > 8);
    // Under the bilinear reconstruction on a level coarser than N the cells sum to the
    // widened quad that was integrated. (On the texels, k = N, the exact bilinear
    // integral's reads are weighted by the tent's moments, not by areas.)
    let coarse = FilterOptions {
        lod: crate::footprint::lod::LodChoice::Fixed(5),
        ..FilterOptions::default()
    };
    for (x, y) in GROUND {
        let (i, _) = inspect_with(&coarse, x, y);
        let area: f64 = i
            .overlay()
            .unwrap()
            .cells
            .iter()
            .map(|(_, c)| c.overlap_area)
            .sum();
        let integrated = i.fragments.as_ref().unwrap()[0].area;
        assert!(close(area, integrated, 1e-9), "{area} vs {integrated}");
    }
}

#[test]
fn the_drawn_overlay_marks_the_cells_and_the_quad() {
    let (scene, bvh, settings) = setup();
    let options = FilterOptions::default();
    let cache = Arc::new(PyramidCache::default());
    let i = inspect_pixel(
        &scene,
        &bvh,
        &settings,
        FilterKind::Quadtree,
        &options,
        &cache,
        [80, 70],
    )
    .unwrap();
    let o = i.overlay().unwrap();
    let tex = &scene.textures[i.texture.as_ref().unwrap().as_ref().unwrap().index];
    let k = i.k.unwrap();
    let centre = o
        .quad
        .iter()
        .fold([0.0, 0.0], |a, p| [a[0] + p[0] / 4.0, a[1] + p[1] / 4.0]);
    let (window, rect) = level_window(
        cache.get(tex).pyramid(),
        k,
        centre,
        64,
        WrapMode::Repeat,
        WrapMode::Repeat,
    );
    let img = draw_overlay(&window, rect, &o, &[], 4);
    assert_eq!(img.dimensions(), (window.width() * 4, window.height() * 4));
    let count = |c: [u8; 3]| img.pixels().filter(|p| p.0[..3] == c).count();
    // The quad's outline is drawn (yellow), and the level-k cells' edges in their colour.
    assert!(count([255, 200, 0]) > 4);
    assert!(count(level_color(k)) > 4);
    // The first fragment's number is written at its corner, as the viewer labels it.
    let f = o.fragments[0];
    let x = ((f[0] - rect[0]) / (rect[2] - rect[0]) * img.width() as f64).floor() as i64;
    let y = ((f[1] - rect[1]) / (rect[3] - rect[1]) * img.height() as f64).floor() as i64;
    let mut expected = image::RgbaImage::from_pixel(img.width(), img.height(), image::Rgba([9; 4]));
    draw_label(&mut expected, x, y, "1", [255, 255, 255]);
    // The quad's outline is drawn over the labels: every label pixel is the label's or
    // an outline's.
    let outlines = [[255, 200, 0], INTEGRATED_QUAD_COLOR, GAUSS_PART_COLOR];
    let mut written = 0;
    for (px, py, p) in expected.enumerate_pixels() {
        if p.0[..3] != [9, 9, 9] {
            let got: [u8; 3] = img.get_pixel(px, py).0[..3].try_into().unwrap();
            assert!(
                got == p.0[..3] || outlines.contains(&got),
                "({px}, {py}): {got:?}"
            );
            written += (got == p.0[..3]) as usize;
        }
    }
    assert!(
        written > 0,
        "the label at ({x}, {y}) falls outside the picture"
    );
}

#[test]
fn a_label_is_its_glyphs_on_a_dark_box() {
    let mut img = image::RgbaImage::from_pixel(40, 30, image::Rgba([100, 100, 100, 255]));
    draw_label(&mut img, 3, 4, "1.5", [255, 0, 0]);
    let lit = img.pixels().filter(|p| p.0[..3] == [255, 0, 0]).count();
    let bits: u32 = ['1', '.', '5']
        .iter()
        .map(|&c| {
            crate::raster::glyph(c)
                .iter()
                .map(|r| r.count_ones())
                .sum::<u32>()
        })
        .sum();
    let g = LABEL_GLYPH_PX as u32;
    assert_eq!(lit as u32, bits * g * g);
    // The box is dark where no glyph pixel is: its corner, and nothing outside it.
    assert_eq!(img.get_pixel(3, 4).0[..3], [0, 0, 0]);
    assert_eq!(img.get_pixel(2, 4).0[..3], [100, 100, 100]);
    // A label across the edge is clipped, not a panic.
    draw_label(&mut img, 35, 27, "123", [255, 0, 0]);
    draw_label(&mut img, -50, -50, "9", [255, 0, 0]);
}

#[test]
fn an_exact_footprint_maps_back_onto_its_pixel_square() {
    let (scene, bvh, settings) = setup();
    let options = FilterOptions {
        reconstruction: crate::filter::Reconstruction::Nearest,
        ..FilterOptions::default()
    };
    let cache = Arc::new(PyramidCache::default());
    let mut checked = 0;
    for (x, y) in [(80, 70), (20, 60), (150, 45), (100, 42)] {
        let i = inspect_pixel(
            &scene,
            &bvh,
            &settings,
            FilterKind::Quadtree,
            &options,
            &cache,
            [x, y],
        )
        .unwrap();
        let (Some(hit), Some(fp)) = (&i.hit, &i.footprint) else {
            continue;
        };
        if fp.kind != FootprintKind::Exact {
            continue;
        }
        let map = UvToPixel::new(&scene, &settings, hit.mesh, hit.triangle).unwrap();
        let corners: Vec<[f64; 2]> = fp.uv.iter().map(|&p| map.map(p).unwrap()).collect();
        let square = [
            [x as f64, y as f64],
            [x as f64 + 1.0, y as f64],
            [x as f64 + 1.0, y as f64 + 1.0],
            [x as f64, y as f64 + 1.0],
        ];
        for (c, s) in corners.iter().zip(square) {
            assert!(
                (c[0] - s[0]).abs() < 1e-3 && (c[1] - s[1]).abs() < 1e-3,
                "{c:?} vs {s:?}"
            );
        }
        // The quad (the exact mode's one fragment) covers the pixel: area 1 px². To 1e-5,
        // not 1e-6: the footprint comes from f32 corner rays (measured 4.1e-6 px² off at
        // pixel (80, 70)).
        let area: f64 = (0..4)
            .map(|k| {
                let (p, q) = (corners[k], corners[(k + 1) % 4]);
                p[0] * q[1] - q[0] * p[1]
            })
            .sum::<f64>()
            .abs()
            * 0.5;
        assert!((area - 1.0).abs() < 1e-5, "pixel ({x}, {y}): {area} px²");
        checked += 1;
    }
    assert!(checked >= 2);
}

#[test]
fn neighbouring_footprints_tile_the_pixel_grid() {
    // Under the nearest reconstruction the footprints of a pixel and its right neighbour
    // share an edge: the right edge of one is the left edge of the other, once both are
    // placed in the same period.
    let (scene, bvh, settings) = setup();
    let options = FilterOptions {
        reconstruction: crate::filter::Reconstruction::Nearest,
        reference_samples_per_axis: 1,
        ..FilterOptions::default()
    };
    let cache = Arc::new(PyramidCache::default());
    let at = |x, y| {
        inspect_pixel(
            &scene,
            &bvh,
            &settings,
            FilterKind::Nearest,
            &options,
            &cache,
            [x, y],
        )
        .unwrap()
    };
    let (a, b) = (at(80, 70), at(81, 70));
    let overlay = a.overlay().unwrap();
    let other = overlay.place_near(b.footprint.unwrap().uv);
    let q = overlay.quad;
    for (p, r) in [(q[1], other[0]), (q[2], other[3])] {
        assert!(
            (p[0] - r[0]).abs() < 1e-9 && (p[1] - r[1]).abs() < 1e-9,
            "{p:?} vs {r:?}"
        );
    }
}

#[test]
fn the_level_window_shows_the_pyramid_cells_around_the_centre() {
    let texture = Arc::new(crate::texture::Texture::solid(
        "grey",
        glam::Vec4::splat(0.5),
    ));
    let cache = PyramidCache::default();
    let p = cache.get(&texture);
    let (r, c) = (WrapMode::Repeat, WrapMode::ClampToEdge);
    let (img, rect) = level_window(p.pyramid(), 0, [0.3, -0.7], 64, r, r);
    assert_eq!(img.dimensions(), (1, 1));
    // The window is in the centre's own period.
    assert_eq!(rect, [0.0, -1.0, 1.0, 0.0]);
    let (scene, _, _) = setup();
    let big = cache.get(&scene.textures[1]);
    let n = big.pyramid().finest_level();
    let cells = 1u64 << n;
    let expect = |img: &image::RgbaImage, x: u32, row: u32, col: u32| {
        let cell = big.pyramid().cell(n, row, col);
        assert_eq!(
            img.get_pixel(x, 0).0,
            crate::texture::encode_srgb8_fast(cell)
        );
    };
    // regression: the inspector's export clamped its window at the texture's edge, so a
    // footprint across u = 1 showed half. The window now reaches past it, wrapped.
    let (img, rect) = level_window(big.pyramid(), n, [0.999, 0.5], 32, r, r);
    assert_eq!(img.dimensions(), (32, 32));
    assert!(rect[0] < 0.999 && rect[2] > 1.0, "{rect:?}");
    let row0 = (rect[1] * cells as f64).round() as u32;
    let col_of = |x: u32| (rect[0] * cells as f64).round() as i64 + i64::from(x);
    expect(&img, 31, row0, (col_of(31) - cells as i64) as u32);
    expect(&img, 0, row0, col_of(0) as u32);
    // Clamp to edge repeats the last column past the edge.
    let (img, _) = level_window(big.pyramid(), n, [0.999, 0.5], 32, c, c);
    expect(&img, 31, row0, (cells - 1) as u32);
}

/// `aniso`'s probes as the inspector has them: min(⌈P_max / P_min⌉, max) of them (the axes
/// recomputed here from the quad's edge midpoints, in level-N texels), each on the major
/// axis through the footprint's centre and inside the quad, the overlay's the same moved by
/// its period shift, and their level the one the filter reports. Over the grazing plane
/// some pixels take several probes and some hit the clamp.
#[test]
fn aniso_probes_lie_on_the_major_axis_inside_the_quad_and_their_count_is_the_specs() {
    let scene = Arc::new(Scene::load("builtin:grazing").unwrap());
    let bvh = Arc::new(Bvh::build(&scene));
    let settings = RenderSettings::new(160, 90, scene.camera(0, 160.0 / 90.0).unwrap());
    let cache = Arc::new(PyramidCache::default());
    let (mut several, mut clamped) = (0, 0);
    for max_anisotropy in crate::filter::ANISO_MAX_ANISOTROPY_CHOICES {
        let options = FilterOptions {
            max_anisotropy,
            ..FilterOptions::default()
        };
        for y in (50..90).step_by(6) {
            for x in (0..160).step_by(23) {
                let i = inspect_pixel(
                    &scene,
                    &bvh,
                    &settings,
                    FilterKind::Aniso,
                    &options,
                    &cache,
                    [x, y],
                )
                .unwrap();
                let Some(footprint) = &i.footprint else {
                    assert!(i.aniso_probes.is_none());
                    continue;
                };
                let probes = i.aniso_probes.as_ref().expect("aniso's probes");
                let texels = (1u64 << i.texture.clone().flatten().unwrap().finest_level) as f64;
                let [tl, tr, br, bl] = footprint.uv;
                let mid = |a: [f64; 2], b: [f64; 2]| [(a[0] + b[0]) * 0.5, (a[1] + b[1]) * 0.5];
                let sub = |a: [f64; 2], b: [f64; 2]| [a[0] - b[0], a[1] - b[1]];
                let ax = sub(mid(tr, br), mid(tl, bl));
                let ay = sub(mid(bl, br), mid(tl, tr));
                let len = |v: [f64; 2]| v[0].hypot(v[1]) * texels;
                let (p_max, p_min, major) = if len(ax) >= len(ay) {
                    (len(ax), len(ay), ax)
                } else {
                    (len(ay), len(ax), ay)
                };
                let ratio = (p_max / p_min).ceil();
                let want = ratio.min(max_anisotropy as f64) as usize;
                assert_eq!(
                    probes.centres_uv.len(),
                    want,
                    "({x}, {y}) max {max_anisotropy}"
                );
                several += (want > 1) as u32;
                clamped += (ratio > max_anisotropy as f64 && max_anisotropy > 1) as u32;
                assert_eq!(probes.major_uv, major);
                // On one line along the major axis, to rounding, and that line through the
                // hit's uv (stored in f32) to a thousandth of the footprint's width.
                let hit_uv = i.hit.as_ref().unwrap().uv.unwrap();
                let scale = major[0].hypot(major[1]);
                let width = footprint.area_uv / scale;
                let first = probes.centres_uv[0];
                let off_axis = |from: [f64; 2], c: [f64; 2]| {
                    let d = sub(c, from);
                    (d[0] * major[1] - d[1] * major[0]).abs() / scale
                };
                let f32_ulps = 4.0 * f32::EPSILON as f64 * hit_uv[0].abs().max(hit_uv[1].abs());
                assert!(
                    off_axis(hit_uv, first) <= 1e-3 * width + f32_ulps,
                    "({x}, {y}): {} vs width {width}",
                    off_axis(hit_uv, first)
                );
                for c in &probes.centres_uv {
                    assert!(off_axis(first, *c) <= 1e-9 * scale, "({x}, {y})");
                    assert!(
                        inside_convex(&footprint.uv, *c),
                        "({x}, {y}): probe {c:?} outside {:?}",
                        footprint.uv
                    );
                }
                assert_eq!(probes.k, i.stats.unwrap().level_read());
                let o = i.overlay().unwrap();
                let shown = o.probes.expect("the overlay's probes");
                assert_eq!(shown.centres.len(), want);
                for (s, c) in shown.centres.iter().zip(&probes.centres_uv) {
                    let back = [s[0] + o.period_shift[0], s[1] + o.period_shift[1]];
                    assert!((back[0] - c[0]).abs() < 1e-12 && (back[1] - c[1]).abs() < 1e-12);
                }
                assert_eq!(shown.level, probes.k);
            }
        }
    }
    assert!(several > 0 && clamped > 0, "{several} {clamped}");
}

/// `stf`'s sample as the inspector has it: a point of the quad (the box kernel), and the
/// cell it names is the one the renderer's sample read (its colour is the pixel's).
#[test]
fn the_stf_sample_is_a_point_of_the_quad_and_its_cell_is_what_was_read() {
    let scene = Arc::new(Scene::load("builtin:grazing").unwrap());
    let bvh = Arc::new(Bvh::build(&scene));
    let settings = RenderSettings::new(160, 90, scene.camera(0, 160.0 / 90.0).unwrap());
    let cache = Arc::new(PyramidCache::default());
    let options = FilterOptions::default();
    let mut seen = 0;
    for y in (50..90).step_by(5) {
        for x in (0..160).step_by(17) {
            let i = inspect_pixel(
                &scene,
                &bvh,
                &settings,
                FilterKind::Stf,
                &options,
                &cache,
                [x, y],
            )
            .unwrap();
            let Some(footprint) = &i.footprint else {
                continue;
            };
            let s = i.stf_sample.as_ref().expect("stf's sample");
            assert!(inside_convex(&footprint.uv, s.uv), "({x}, {y})");
            let binding = &scene.materials
                [scene.meshes[i.hit.as_ref().unwrap().mesh as usize].material]
                .base_color_texture;
            let texture = &scene.textures[binding.as_ref().unwrap().texture];
            let read = cache.get(texture).pyramid().cell(s.k, s.cell[0], s.cell[1]);
            assert_eq!(
                read.to_array(),
                i.rgba.as_ref().unwrap()["stf"],
                "({x}, {y})"
            );
            let o = i.overlay().unwrap();
            let shown = o.stf_sample.unwrap();
            assert_eq!(shown.level, s.k);
            // The jittered position lies in the cell drawn as read.
            let j = shown.jittered;
            assert!(j[0] >= shown.cell[0] && j[0] < shown.cell[2], "({x}, {y})");
            assert!(j[1] >= shown.cell[1] && j[1] < shown.cell[3], "({x}, {y})");
            seen += 1;
        }
    }
    assert!(seen > 10, "{seen}");
}

#[test]
fn the_alpha_share_by_level_is_each_levels_part_of_the_fragments_alpha() {
    use crate::geometry::Rect;
    use crate::integrate::{PartialCell, PieceTrace, Trace, WholeStrip};
    let strip = |level, alpha_sum| WholeStrip {
        level,
        row: 0,
        col_start: 0,
        col_end: 2,
        color_sum: [0.0, 0.0, 0.0, alpha_sum],
    };
    let partial = |level, alpha, overlap_area| PartialCell {
        level,
        row: 0,
        col: 0,
        overlap_area,
        color: [0.0, 0.0, 0.0, alpha],
    };
    let fragment = |alpha, scale, whole_strips, partial_cells| InspectedFragment {
        rect: [0.0, 0.0, 1.0, 1.0],
        area: 1.0,
        weighted_rgba: [0.0, 0.0, 0.0, alpha],
        cells_read: 0,
        case: "hand-made",
        trace: Trace {
            pieces: vec![PieceTrace {
                rect: Rect::new(0.0, 0.0, 1.0, 1.0),
                scale,
                whole_strips,
                partial_cells,
            }],
        },
        cut_rect: None,
        integrated_quad: None,
    };
    // By hand: the first fragment reads two whole level-1 cells of alpha 1 (2 × 1/4 = 0.5)
    // and a level-2 cell of alpha 0.5 over 0.125 (0.0625); the second, counted twice, a
    // level-2 cell of alpha 1 over 0.0625 (0.125). Level 1 holds 0.5 of 0.6875 = 8/11, level 2
    // 0.1875 of it = 3/11.
    let fragments = vec![
        fragment(
            0.5625,
            1.0,
            vec![strip(1, 2.0)],
            vec![partial(2, 0.5, 0.125)],
        ),
        fragment(0.125, 2.0, vec![], vec![partial(2, 1.0, 0.0625)]),
    ];
    let mut i = PixelInspection {
        pixel: [0, 0],
        filter: "quadtree".to_owned(),
        hit: None,
        texture: None,
        footprint: None,
        k: Some(2),
        fragments: Some(fragments),
        fragments_area: None,
        quad_area: None,
        rgba: None,
        stats: None,
        gauss_parts: None,
        aniso_probes: None,
        stf_sample: None,
    };
    let shares = i.alpha_share_by_level().expect("positive alpha");
    assert_eq!(shares.len(), crate::filter::LEVEL_SLOTS);
    assert!((shares[1] - 8.0 / 11.0).abs() < 1e-15, "{shares:?}");
    assert!((shares[2] - 3.0 / 11.0).abs() < 1e-15, "{shares:?}");
    for (level, share) in shares.iter().enumerate() {
        if level != 1 && level != 2 {
            assert_eq!(*share, 0.0, "level {level}");
        }
    }
    // No alpha to divide, or no fragments: no shares.
    for f in i.fragments.iter_mut().flatten() {
        f.weighted_rgba[3] = 0.0;
    }
    assert_eq!(i.alpha_share_by_level(), None);
    i.fragments = None;
    assert_eq!(i.alpha_share_by_level(), None);
}
