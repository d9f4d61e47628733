//! Split centre passes: a re-filter told which pixels are on screen renders those first
//! and ends with the whole job's image.

use super::*;

#[test]
fn a_shown_part_renders_and_writes_only_each_filters_shown_pixels() {
    let (scene, bvh) = setup("builtin:checker");
    let cam = scene.camera(0, 2.0).unwrap();
    let (w, h) = (48u32, 32u32);
    let mut settings = RenderSettings::new(w, h, cam);
    settings.tile_blocks = 16;
    let renderer = traced(&scene, &bvh, &settings);
    let gbuffer = renderer.gbuffer().unwrap();
    let filters = vec![FilterKind::Quadtree.build(), FilterKind::Ewa.build()];
    // A shows its left 20 columns, B a box inside the rest: each tile below straddles
    // an edge of both.
    let shown = [
        PixelRect {
            x0: 0,
            y0: 0,
            x1: 20,
            y1: 32,
        },
        PixelRect {
            x0: 20,
            y0: 5,
            x1: 44,
            y1: 27,
        },
    ];
    let sentinel = Vec4::new(9.0, 9.0, 9.0, 9.0);
    let centre = |part| Pass {
        block_px: 1,
        sample_index: 0,
        part,
    };
    let tile = |part, origin| {
        let pass = centre(part);
        render_tile(
            &TileJob {
                scene: &scene,
                bvh: &bvh,
                settings: &settings,
                filters: &filters,
                gbuffer: Some(&gbuffer),
                shown: &shown,
                keep: &[],
            },
            pass,
            origin,
        )
    };
    let mut parts = test_state(w, h, 2, sentinel);
    let mut whole = test_state(w, h, 2, sentinel);
    let tiles = [UVec2::new(0, 0), UVec2::new(16, 0), UVec2::new(32, 16)];
    for origin in tiles {
        let t = tile(PassPart::Shown, origin);
        // Nothing outside a filter's shown pixels is shaded for it.
        for (i, r) in shown.iter().enumerate() {
            for (n, sample) in t.layers[i].iter().enumerate() {
                let (x, y) = (origin.x + n as u32 % 16, origin.y + n as u32 / 16);
                assert_eq!(
                    r.contains(x, y),
                    *sample != not_rendered(),
                    "filter {i} ({x}, {y})"
                );
            }
        }
        write_tile(&mut parts, &t, centre(PassPart::Shown), &shown, &[]);
        let all = tile(PassPart::Whole, origin);
        write_tile(&mut whole, &all, centre(PassPart::Whole), &shown, &[]);
        let in_tile = |x: u32, y: u32| {
            (origin.x..origin.x + 16).contains(&x) && (origin.y..origin.y + 16).contains(&y)
        };
        for (i, r) in shown.iter().enumerate() {
            for y in 0..h {
                for x in 0..w {
                    let (got, want) = (
                        parts.framebuffers[i].color(x, y),
                        whole.framebuffers[i].color(x, y),
                    );
                    if r.contains(x, y) && in_tile(x, y) {
                        assert_eq!(got, want, "filter {i} ({x}, {y}) is shown");
                    } else if in_tile(x, y) {
                        assert_eq!(got, sentinel, "filter {i} ({x}, {y}) is not shown");
                    }
                }
            }
        }
        // The rest completes the tile: every pixel as the whole pass wrote it.
        let t = tile(PassPart::Rest, origin);
        write_tile(&mut parts, &t, centre(PassPart::Rest), &shown, &[]);
    }
    for i in 0..2 {
        assert!(
            same_pixels(&parts.framebuffers[i], &whole.framebuffers[i]),
            "filter {i}"
        );
        assert_eq!(parts.accumulated[i], whole.accumulated[i], "filter {i}");
    }
    // Which tiles a part has work in.
    let tile = PixelRect {
        x0: 0,
        y0: 0,
        x1: 16,
        y1: 16,
    };
    assert!(PassPart::Shown.renders_any(shown[0], tile));
    assert!(!PassPart::Rest.renders_any(shown[0], tile));
    assert!(!PassPart::Shown.renders_any(shown[1], tile));
    assert!(PassPart::Rest.renders_any(shown[1], tile));
}

#[test]
fn a_refilter_told_what_is_shown_renders_it_first_and_ends_as_a_whole_one() {
    let (scene, bvh) = setup("builtin:room");
    let cam = scene.camera(0, 2.0).unwrap();
    let (w, h) = (96u32, 48u32);
    let mut settings = RenderSettings::new(w, h, cam);
    settings.tile_blocks = 16;
    settings.samples_per_pixel = 2;
    let renderer = traced(&scene, &bvh, &settings);
    let filters = vec![FilterKind::Quadtree.build(), FilterKind::Trilinear.build()];
    // A split compare at column 40, B's side zoomed into rows 8..40.
    let shown = [
        PixelRect {
            x0: 0,
            y0: 0,
            x1: 40,
            y1: 48,
        },
        PixelRect {
            x0: 40,
            y0: 8,
            x1: 200,
            y1: 40,
        },
    ];
    renderer.start_filters_showing(settings.clone(), filters.clone(), &shown);
    let report = renderer.wait();
    assert!(report.finished && report.refiltered);
    let parts: Vec<(u32, u32, PassPart)> = report
        .passes
        .iter()
        .map(|p| (p.pass.block_px, p.pass.sample_index, p.pass.part))
        .collect();
    assert_eq!(
        parts,
        [
            (REFILTER_PREVIEW_BLOCK_PX, 0, PassPart::Whole),
            (1, 0, PassPart::Shown),
            (1, 0, PassPart::Rest),
            (1, 1, PassPart::Whole),
        ]
    );
    // B's rectangle is clipped to the image (56 columns); the two parts share the pass.
    let shown_rays = (40 * 48 + 56 * 32u64).div_ceil(2);
    assert_eq!(report.passes[1].rays, shown_rays);
    assert_eq!(report.passes[2].rays, 96 * 48 - shown_rays);
    let got = renderer.with_framebuffers(<[Framebuffer]>::to_vec);
    let fresh = Renderer::new(scene.clone(), bvh.clone());
    fresh.start_filters(settings.clone(), filters.clone());
    assert!(fresh.wait().finished);
    let expected = fresh.with_framebuffers(<[Framebuffer]>::to_vec);
    for (i, (a, b)) in got.iter().zip(&expected).enumerate() {
        assert!(same_pixels(a, b), "filter {i} differs from a fresh render");
    }
    // Everything shown, or a traced job: one whole centre pass, as before.
    renderer.start_filters_showing(settings.clone(), filters.clone(), &everything(&settings, 2));
    assert_eq!(renderer.wait().passes.len(), 3);
    renderer.forget_gbuffer();
    renderer.start_filters_showing(settings.clone(), filters, &shown);
    let traced = renderer.wait();
    assert!(!traced.refiltered);
    assert!(traced.passes.iter().all(|p| p.pass.part == PassPart::Whole));
}

#[test]
fn jittered_passes_after_a_refilter_run_as_before() {
    let (scene, bvh) = setup("builtin:sweep");
    let cam = scene.camera(0, 1.5).unwrap();
    let mut settings = RenderSettings::new(48, 32, cam);
    settings.samples_per_pixel = 3;
    settings.seed = 5;
    let renderer = traced(&scene, &bvh, &settings);
    let quadtree = FilterKind::Quadtree.build();
    renderer.start(settings.clone(), quadtree.clone());
    let report = renderer.wait();
    assert!(report.refiltered);
    // The preview, the centre pass from the G-buffer, and two traced jittered passes.
    assert_eq!(report.passes.len(), 4);
    let refiltered = renderer.with_framebuffer(Clone::clone);
    let (fresh, _) = render_blocking(scene, bvh, settings, quadtree);
    assert!(same_pixels(&refiltered, &fresh));
}
