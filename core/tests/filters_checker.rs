//! The footprint filters on `builtin:checker` and on random textures: the whole-texture mean,
//! SAT against the walk, the closed-form box integral of the checkerboard, no NaN.

use std::sync::Arc;

use footprint_core::bvh::Bvh;
use footprint_core::filter::FilterKind;
use footprint_core::filter::{
    FilterOptions, FootprintFilter, GAUSS_RADIUS_PX, GAUSS_SIGMA_PX, GAUSS_SQUARES, PixelFilter,
    PreparedTexture, Reconstruction,
};
use footprint_core::footprint::Footprint;
use footprint_core::footprint::fragments::{FragmentMode, cut, exact_polygon_integral, total_area};
use footprint_core::footprint::lod::LodChoice;
use footprint_core::integrate::WrappedLevel;
use footprint_core::render::{RenderSettings, render_blocking};
use footprint_core::scene::Scene;
use footprint_core::testing::mesh_pixel_footprints;
use footprint_core::texture::Texture;
use footprint_core::texture::wrap::WrapMode;
use glam::{DVec2, Vec4};
use proptest::prelude::*;

const ALL_METHODS: [FilterKind; 5] = [
    FilterKind::Quadtree,
    FilterKind::Sat,
    FilterKind::Trilinear,
    FilterKind::Ewa,
    FilterKind::Reference,
];

fn random_texture(seed: u64, w: u32, h: u32) -> Arc<Texture> {
    Arc::new(footprint_core::testing::random_texture(w, h, seed))
}

fn checker_scene() -> (Arc<Scene>, Arc<Bvh>) {
    let scene = Arc::new(Scene::load("builtin:checker").unwrap());
    let bvh = Arc::new(Bvh::build(&scene));
    (scene, bvh)
}

/// The ground's checkerboard texture (128² texels, 8×8 checks).
fn checkerboard(scene: &Scene) -> Arc<Texture> {
    let t = scene
        .textures
        .iter()
        .find(|t| t.name().contains("checkerboard"))
        .expect("builtin:checker has a checkerboard");
    assert_eq!((t.width_px(), t.height_px()), (128, 128));
    Arc::clone(t)
}

#[test]
fn every_filter_returns_the_mean_over_the_whole_texture() {
    let (scene, _) = checker_scene();
    for (texture, reference_tolerance) in [
        // Stratified jitter near the check edges, where bilinear blends two checks: ~1e-2.
        (checkerboard(&scene), 0.02),
        // Random texels: 16 × 16 samples of white noise average to the mean only roughly.
        (random_texture(7, 64, 64), 0.05),
    ] {
        let prepared = PreparedTexture::new(Arc::clone(&texture));
        let mean = texture.mean().as_vec4();
        let whole = Footprint::parallelogram(DVec2::splat(0.5), DVec2::X, DVec2::Y);
        for method in ALL_METHODS {
            for (fragments, reconstruction) in [
                (FragmentMode::BoundingBox, Reconstruction::Nearest),
                (FragmentMode::Slabs(4), Reconstruction::Nearest),
                (FragmentMode::CellSlabs, Reconstruction::Nearest),
                (FragmentMode::Slabs(4), Reconstruction::Bilinear),
                (FragmentMode::CellSlabs, Reconstruction::Bilinear),
            ] {
                let options = FilterOptions {
                    fragments,
                    reconstruction,
                    ..FilterOptions::default()
                };
                let f = FootprintFilter::new(method, options);
                let s = f.filter_footprint(&prepared, &whole, WrapMode::Repeat, WrapMode::Repeat);
                let err = (s.color - mean).abs().max_element();
                let tol = match (method, reconstruction) {
                    (FilterKind::Reference, _) => reference_tolerance,
                    // Widening the whole texture to √(1 + texel²) adds a frame of wrapped
                    // edge texels ~texel²/2 wide: ~1e-4 of the area for 64².
                    (FilterKind::Quadtree | FilterKind::Sat, Reconstruction::Bilinear) => 1e-4,
                    _ => 1e-5,
                };
                assert!(
                    err <= tol,
                    "{method:?} {fragments:?}: {} vs {mean} ({err})",
                    s.color
                );
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn sat_and_quadtree_agree_on_the_same_fragments(
        seed in 1u64..500, w in 1u32..70, h in 1u32..70,
        cx in -1.5f64..2.5, cy in -1.5f64..2.5,
        ax in -0.6f64..0.6, ay in -0.6f64..0.6, bx in -0.6f64..0.6, by in -0.6f64..0.6,
        k in prop_oneof![Just(LodChoice::default()), (0u32..8).prop_map(LodChoice::Fixed)],
        fragments in prop_oneof![Just(FragmentMode::BoundingBox), (1u32..9).prop_map(FragmentMode::Slabs), Just(FragmentMode::CellSlabs)],
        wrap in prop_oneof![Just(WrapMode::Repeat), Just(WrapMode::MirroredRepeat), Just(WrapMode::ClampToEdge)],
    ) {
        let prepared = PreparedTexture::new(random_texture(seed, w, h));
        let fp = Footprint::parallelogram(DVec2::new(cx, cy), DVec2::new(ax, ay), DVec2::new(bx, by));
        let options = FilterOptions { lod: k, fragments, ..FilterOptions::default() };
        let q = FootprintFilter::new(FilterKind::Quadtree, options).filter_footprint(&prepared, &fp, wrap, wrap);
        let s = FootprintFilter::new(FilterKind::Sat, options).filter_footprint(&prepared, &fp, wrap, wrap);
        prop_assert!(q.color.is_finite());
        prop_assert_eq!(q.stats.level, s.stats.level);
        prop_assert_eq!(q.stats.fragments, s.stats.fragments);
        let err = (q.color - s.color).abs().max_element();
        prop_assert!(err <= 1e-5, "{} vs {} ({err})", q.color, s.color);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    /// With bilinear reconstruction, a vanishing footprint is the one-texel box around its
    /// centre: exactly the bilinear value.
    #[test]
    fn bilinear_reconstruction_of_a_tiny_footprint_is_bilinear(
        seed in 1u64..500, u in -1.0f64..2.0, v in -1.0f64..2.0,
        wrap in prop_oneof![Just(WrapMode::Repeat), Just(WrapMode::MirroredRepeat), Just(WrapMode::ClampToEdge)],
    ) {
        let texture = random_texture(seed, 32, 32);
        let prepared = PreparedTexture::new(Arc::clone(&texture));
        let fp = Footprint::parallelogram(DVec2::new(u, v), DVec2::new(1e-9, 0.0), DVec2::new(0.0, 1e-9));
        let q = FootprintFilter::new(FilterKind::Quadtree, FilterOptions::default()).filter_footprint(&prepared, &fp, wrap, wrap);
        let b = texture.bilinear(DVec2::new(u, v), wrap, wrap);
        prop_assert!((q.color - b).abs().max_element() < 1e-5, "{} vs {b}", q.color);
    }
}

/// The closed form: each level-3 cell of the 8×8 checkerboard is one check of one colour, so
/// the exact box integral over the quad is Σ check colour × area(check ∩ quad).
///
/// The decomposition error the test allows: fragments cover the quad (area A) plus an excess
/// E, and the filter returns (A·exact + E·outside) / (A + E), so it differs from the exact
/// mean by at most E / (A + E) × (brightest − darkest check), plus f32 noise.
#[test]
fn quadtree_pixels_match_the_checkerboard_closed_form_within_the_cut_error() {
    let (scene, bvh) = checker_scene();
    let texture = checkerboard(&scene);
    let prepared = PreparedTexture::new(Arc::clone(&texture));
    let (lo, hi) = texture.texels().iter().fold(
        (Vec4::splat(f32::MAX), Vec4::splat(f32::MIN)),
        |(lo, hi), t| (lo.min(t), hi.max(t)),
    );
    let range = (hi - lo).max_element() as f64;
    let footprints = mesh_pixel_footprints(&scene, &bvh, "ground", 64, 36);
    assert!(footprints.len() > 600, "{} ground pixels", footprints.len());
    for fragments in [
        FragmentMode::BoundingBox,
        FragmentMode::Slabs(8),
        FragmentMode::CellSlabs,
    ] {
        let options = FilterOptions {
            lod: LodChoice::Fixed(7),
            fragments,
            // The paper's exact box over the checks (the bilinear widening blurs by design).
            reconstruction: Reconstruction::Nearest,
            ..FilterOptions::default()
        };
        let filter = FootprintFilter::new(FilterKind::Quadtree, options);
        let (mut checked, mut worst_excess) = (0, 0.0f64);
        let mut rects = Vec::new();
        for fp in &footprints {
            let Some((weighted, area)) = exact_polygon_integral(
                WrappedLevel::new(prepared.pyramid(), 3, WrapMode::Repeat, WrapMode::Repeat),
                &fp.uv,
                1 << 18,
            ) else {
                continue;
            };
            if area <= 0.0 {
                continue;
            }
            let exact = (weighted / area).as_vec4();
            let q = filter.filter_footprint(&prepared, fp, WrapMode::Repeat, WrapMode::Repeat);
            cut(&fp.uv, fragments, 7, &mut rects);
            let total = total_area(&rects);
            let excess = (total - area) / total;
            worst_excess = worst_excess.max(excess);
            let bound = excess * range + 2e-5;
            let err = (q.color - exact).abs().max_element() as f64;
            assert!(
                err <= bound,
                "{fragments:?} {fp:?}: {} vs {exact}: {err} > {bound}",
                q.color
            );
            checked += 1;
        }
        assert!(
            checked > 500,
            "{fragments:?}: only {checked} footprints checked"
        );
        // The cut matters: the box loses visibly more than slabs on a receding plane.
        eprintln!("{fragments:?}: worst excess area {worst_excess:.4} over {checked} footprints");
    }
}

#[test]
fn rendering_with_every_filter_gives_finite_colors_and_fills_stats() {
    let (scene, bvh) = checker_scene();
    for cam in 0..scene.cameras.len() {
        let camera = scene.camera(cam, 16.0 / 9.0).unwrap();
        // `gpu` where an adapter exists (its own tests say when it is skipped).
        for &kind in FilterKind::ALL
            .iter()
            .filter(|k| k.unavailable_reason().is_none())
        {
            let mut settings = RenderSettings::new(48, 27, camera.clone());
            settings.coarse_blocks_px = vec![4];
            let options = FilterOptions {
                reference_samples_per_axis: 3,
                ..FilterOptions::default()
            };
            let (fb, report) = render_blocking(
                Arc::clone(&scene),
                Arc::clone(&bvh),
                settings,
                kind.build_with(&options),
            );
            assert!(report.finished);
            assert!(fb.colors().iter().all(|c| c.is_finite()), "{kind:?}: NaN");
            let hits = fb.hits().iter().filter(|h| h.is_hit()).count();
            assert!(hits > 48 * 27 / 3);
            if kind == FilterKind::Quadtree {
                for (h, s) in fb.hits().iter().zip(fb.stats()) {
                    if h.is_hit() {
                        assert!(
                            s.fragments >= 1
                                && s.cells_read >= 1
                                && s.level.is_some_and(|k| k <= 9.0),
                            "{s:?}"
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn grazing_and_degenerate_footprints_never_give_nan() {
    let prepared = PreparedTexture::new(random_texture(3, 100, 37));
    let cases = [
        Footprint::point(DVec2::new(0.3, 0.9)),
        Footprint::parallelogram(
            DVec2::new(0.5, 0.5),
            DVec2::new(1e5, 0.0),
            DVec2::new(0.0, 1e-9),
        ),
        Footprint::parallelogram(
            DVec2::new(-7.5, 3.25),
            DVec2::new(300.0, 200.0),
            DVec2::new(300.0, 200.0),
        ),
        Footprint::parallelogram(
            DVec2::new(0.5, 0.5),
            DVec2::new(1e-12, 0.0),
            DVec2::new(0.0, 1e-12),
        ),
        Footprint::parallelogram(DVec2::NAN, DVec2::X, DVec2::Y),
        Footprint {
            uv: [DVec2::NAN; 4],
            centre_uv: DVec2::new(0.1, 0.1),
            kind: footprint_core::footprint::FootprintKind::Exact,
        },
    ];
    for method in ALL_METHODS {
        let f = FootprintFilter::new(method, FilterOptions::default());
        for fp in &cases {
            for wrap in [
                WrapMode::Repeat,
                WrapMode::MirroredRepeat,
                WrapMode::ClampToEdge,
            ] {
                let s = f.filter_footprint(&prepared, fp, wrap, wrap);
                assert!(s.color.is_finite(), "{method:?} {fp:?}: {}", s.color);
            }
        }
    }
}

/// The nested squares approximate the truncated Gaussian as documented: unit mass, and a
/// relative L2 error of 0.255 (computed here on a fine grid, independently of the fit).
#[test]
fn gauss_squares_fit_the_truncated_gaussian() {
    let total: f64 = GAUSS_SQUARES.iter().map(|(_, w)| w).sum();
    assert!((total - 1.0).abs() < 1e-9);
    let m = 300;
    let r = GAUSS_RADIUS_PX;
    let h = 2.0 * r / m as f64;
    let xs: Vec<f64> = (0..m).map(|i| -r + (i as f64 + 0.5) * h).collect();
    let g1: Vec<f64> = xs
        .iter()
        .map(|x| (-x * x / (2.0 * GAUSS_SIGMA_PX * GAUSS_SIGMA_PX)).exp())
        .collect();
    let z: f64 = g1.iter().sum::<f64>() * h;
    let (mut err2, mut norm2) = (0.0, 0.0);
    for (i, x) in xs.iter().enumerate() {
        for (j, y) in xs.iter().enumerate() {
            let g = g1[i] * g1[j] / (z * z);
            // Each box weighted by its exact overlap with the grid cell, so its edges are
            // not aliased by the grid.
            let overlap = |c: f64, half: f64| {
                ((c + h / 2.0).min(half) - (c - h / 2.0).max(-half)).max(0.0) / h
            };
            let k: f64 = GAUSS_SQUARES
                .iter()
                .map(|(half, w)| w * overlap(*x, *half) * overlap(*y, *half) / (4.0 * half * half))
                .sum();
            err2 += (g - k) * (g - k);
            norm2 += g * g;
        }
    }
    let rel = (err2 / norm2).sqrt();
    assert!(rel < 0.26, "relative L2 error {rel}");
}

#[test]
fn gauss_pixel_filter_renders_finite_and_reads_three_footprints() {
    let (scene, bvh) = checker_scene();
    let camera = scene.camera(0, 16.0 / 9.0).unwrap();
    let mut settings = RenderSettings::new(48, 27, camera);
    settings.coarse_blocks_px = vec![];
    let frames: Vec<_> = [PixelFilter::Box, PixelFilter::Gauss]
        .into_iter()
        .map(|pixel_filter| {
            let options = FilterOptions {
                pixel_filter,
                ..FilterOptions::default()
            };
            render_blocking(
                Arc::clone(&scene),
                Arc::clone(&bvh),
                settings.clone(),
                FilterKind::Quadtree.build_with(&options),
            )
            .0
        })
        .collect();
    let (bx, gs) = (&frames[0], &frames[1]);
    assert!(gs.colors().iter().all(|c| c.is_finite()));
    assert_ne!(bx.colors(), gs.colors());
    for ((h, b), g) in bx.hits().iter().zip(bx.stats()).zip(gs.stats()) {
        if h.is_hit() {
            // Three squares, each cut into at least one fragment.
            assert!(
                g.fragments >= 3 && g.cells_read >= b.cells_read.min(3),
                "{b:?} {g:?}"
            );
        }
    }
    // The reference honours the kernel too.
    let refs: Vec<_> = [PixelFilter::Box, PixelFilter::Gauss]
        .into_iter()
        .map(|pixel_filter| {
            let options = FilterOptions {
                pixel_filter,
                reference_samples_per_axis: 6,
                ..FilterOptions::default()
            };
            render_blocking(
                Arc::clone(&scene),
                Arc::clone(&bvh),
                settings.clone(),
                FilterKind::Reference.build_with(&options),
            )
            .0
        })
        .collect();
    assert!(refs[1].colors().iter().all(|c| c.is_finite()));
    assert_ne!(refs[0].colors(), refs[1].colors());
}
