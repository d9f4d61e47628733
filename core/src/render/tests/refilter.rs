//! The G-buffer: a re-filter's preview and centre pass read from it and give, bit for bit,
//! a fresh render's image; reused buffers and kept finished images change nothing.

use super::*;

/// The first tile of a re-filter's preview pass, read from `gbuffer`.
fn preview_tile(
    scene: &Scene,
    bvh: &Bvh,
    settings: &RenderSettings,
    filters: &[Arc<dyn TextureFilter>],
    gbuffer: &GBuffer,
) -> TileResult {
    let pass = Pass {
        block_px: REFILTER_PREVIEW_BLOCK_PX,
        sample_index: 0,
        part: PassPart::Whole,
    };
    render_tile(
        &TileJob {
            scene,
            bvh,
            settings,
            filters,
            gbuffer: Some(gbuffer),
            shown: &everything(settings, filters.len()),
            keep: &[],
        },
        pass,
        UVec2::ZERO,
    )
}

#[test]
fn a_refilter_preview_reads_the_gbuffer_not_the_scene() {
    // A G-buffer that says every pixel missed, for a camera that sees the ground: the
    // preview pass shows the background everywhere, so its hits came from the G-buffer.
    // One pixel holds a hit: the block around it shows it, taken from the pixel nearest
    // the block's centre.
    let (scene, bvh) = setup("builtin:checker");
    let cam = scene.camera(0, 1.0).unwrap();
    // Four by four preview blocks, in one tile.
    let b = REFILTER_PREVIEW_BLOCK_PX;
    let (w, h) = (4 * b, 4 * b);
    let mut settings = RenderSettings::new(w, h, cam);
    settings.tile_blocks = 4;
    let rays = settings.camera.rays(w, h);
    let (px, py) = (b + b / 2, 2 * b + b / 2);
    let hit = bvh
        .closest_hit(&scene, &rays.ray(px as f32 + 0.5, py as f32 + 0.5))
        .expect("the ground is seen");
    let mut hits = vec![None; (w * h) as usize];
    hits[(py * w + px) as usize] = Some(hit);
    let gbuffer = GBuffer {
        camera: settings.camera.clone(),
        width_px: w,
        height_px: h,
        hits,
    };
    let filters = vec![FilterKind::Nearest.build()];
    let t = preview_tile(&scene, &bvh, &settings, &filters, &gbuffer);
    assert_eq!(t.layers[0].len(), 16);
    for (i, s) in t.layers[0].iter().enumerate() {
        // Block (1, 2) is centred on pixel (px, py).
        if i == 2 * 4 + 1 {
            assert!(s.hit.is_hit());
            assert_eq!(s.hit.barycentric, hit.barycentric);
        } else {
            assert!(!s.hit.is_hit(), "block {i}");
            assert_eq!(s.color, scene.background);
        }
    }
}

/// Regression test for a preview block filtering the block's footprint (16 times the
/// cells at a fixed fine k): each block shows, bit for bit, the value its centre pixel
/// gets in the full-resolution pass.
#[test]
fn a_refilter_preview_block_shows_its_centre_pixels_final_value() {
    use crate::filter::FilterOptions;
    use crate::footprint::lod::LodChoice;
    let (scene, bvh) = setup("builtin:checker");
    let cam = scene.camera(0, 1.0).unwrap();
    let mut settings = RenderSettings::new(96, 48, cam);
    settings.tile_blocks = 16;
    let fixed = FilterOptions {
        lod: LodChoice::Fixed(6),
        ..FilterOptions::default()
    };
    let filters = vec![
        FilterKind::Quadtree.build_with(&fixed),
        FilterKind::Ewa.build(),
    ];
    let renderer = Renderer::new(scene.clone(), bvh.clone());
    renderer.start_filters(settings.clone(), filters.clone());
    assert!(renderer.wait().finished);
    let full = renderer.with_framebuffers(<[Framebuffer]>::to_vec);
    let gbuffer = renderer.gbuffer().unwrap();
    let b = REFILTER_PREVIEW_BLOCK_PX;
    let t = preview_tile(&scene, &bvh, &settings, &filters, &gbuffer);
    let blocks_x = t.size.x.div_ceil(b);
    let mut hits = 0;
    for (layer, fb) in t.layers.iter().zip(&full) {
        for (i, sample) in layer.iter().enumerate() {
            let (bx, by) = (i as u32 % blocks_x, i as u32 / blocks_x);
            let px = (bx * b + b / 2).min(settings.width_px - 1);
            let py = (by * b + b / 2).min(settings.height_px - 1);
            let at = (py * settings.width_px + px) as usize;
            assert_eq!(sample.color, fb.colors()[at], "block ({bx}, {by})");
            assert_eq!(sample.stats, fb.stats()[at], "block ({bx}, {by})");
            hits += sample.hit.is_hit() as u32;
        }
    }
    assert!(hits > 20, "the ground is seen: {hits} hits");
}

/// The filters the G-buffer tests switch between, with non-default options so that the
/// re-filter is seen to honour them.
fn refilter_filters() -> Vec<Arc<dyn TextureFilter>> {
    use crate::filter::{FilterOptions, PixelFilter};
    use crate::footprint::lod::LodChoice;
    let gauss = FilterOptions {
        pixel_filter: PixelFilter::Gauss,
        ..FilterOptions::default()
    };
    let fixed = FilterOptions {
        lod: LodChoice::Fixed(3),
        ..FilterOptions::default()
    };
    vec![
        FilterKind::Quadtree.build(),
        FilterKind::Quadtree.build_with(&gauss),
        FilterKind::Quadtree.build_with(&fixed),
        FilterKind::Ewa.build(),
        FilterKind::Nearest.build(),
        FilterKind::ClosedForm.build(),
    ]
}

/// Regression test for reusing an earlier job's buffers without clearing them: every
/// job on one renderer, whatever ran before it (more samples, other filters, another
/// size, a job cancelled in its full-resolution pass), equals a fresh renderer's image and
/// G-buffer bit for bit.
#[test]
fn a_renderer_reusing_its_buffers_renders_what_a_fresh_one_does() {
    let (scene, bvh) = setup("builtin:checker");
    let cam = scene.camera(0, 2.0).unwrap();
    let settings = |w: u32, h: u32, spp: u32| {
        let mut s = RenderSettings::new(w, h, cam.clone().with_aspect(w as f32 / h as f32));
        s.tile_blocks = 16;
        s.samples_per_pixel = spp;
        s
    };
    // (settings, filters, cancelled in its full-resolution pass)
    type Job = (RenderSettings, Vec<Arc<dyn TextureFilter>>, bool);
    let jobs: Vec<Job> = vec![
        (
            settings(96, 48, 3),
            vec![FilterKind::Quadtree.build()],
            false,
        ),
        (
            settings(96, 48, 2),
            vec![FilterKind::Nearest.build(), FilterKind::Ewa.build()],
            false,
        ),
        // Cancelled while its full-resolution pass runs; the next job of its size reuses
        // what it half filled.
        (
            settings(96, 48, 1),
            vec![FilterKind::ClosedForm.build()],
            true,
        ),
        (
            settings(96, 48, 1),
            vec![FilterKind::Bilinear.build()],
            false,
        ),
        (
            settings(64, 40, 2),
            vec![FilterKind::Trilinear.build()],
            false,
        ),
        (settings(96, 48, 1), vec![FilterKind::Sat.build()], false),
    ];
    let renderer = Renderer::new(scene.clone(), bvh.clone());
    for (i, (settings, filters, cancel)) in jobs.into_iter().enumerate() {
        renderer.forget_gbuffer();
        renderer.start_filters(settings.clone(), filters.clone());
        if cancel {
            while renderer.with_framebuffers_and_progress(|_, p| p.block_px != 1) {
                std::thread::yield_now();
            }
            renderer.cancel();
            renderer.wait();
            continue;
        }
        let report = renderer.wait();
        assert!(report.finished && !report.refiltered, "job {i}");
        let reused = renderer.with_framebuffers(<[Framebuffer]>::to_vec);
        let fresh = Renderer::new(scene.clone(), bvh.clone());
        fresh.start_filters(settings.clone(), filters.clone());
        assert!(fresh.wait().finished);
        let expected = fresh.with_framebuffers(<[Framebuffer]>::to_vec);
        assert_eq!(reused.len(), expected.len());
        for (a, b) in reused.iter().zip(&expected) {
            assert!(same_pixels(a, b), "job {i}: the image differs");
        }
        assert_eq!(
            renderer.gbuffer().unwrap().hits,
            fresh.gbuffer().unwrap().hits,
            "job {i}: the G-buffer differs"
        );
    }
}

#[test]
fn refiltering_the_gbuffer_equals_a_fresh_render_bit_for_bit() {
    for name in ["builtin:checker", "builtin:room"] {
        let (scene, bvh) = setup(name);
        let cam = scene.camera(0, 2.0).unwrap();
        let mut settings = RenderSettings::new(96, 48, cam);
        settings.tile_blocks = 16;
        let renderer = Renderer::new(scene.clone(), bvh.clone());
        renderer.start(settings.clone(), FilterKind::Bilinear.build());
        let first = renderer.wait();
        assert!(first.finished && !first.refiltered);
        let gbuffer = renderer
            .gbuffer()
            .expect("a finished centre pass keeps its hits");
        assert!(gbuffer.matches(&settings));
        assert_eq!(gbuffer.hits.len(), 96 * 48);
        for filter in refilter_filters() {
            renderer.start(settings.clone(), filter.clone());
            let report = renderer.wait();
            assert!(
                report.finished && report.refiltered,
                "{name} {}",
                filter.name()
            );
            // Only the preview and the centre pass ran, both from the G-buffer: no
            // coarse pass, no trace.
            let passes: Vec<u32> = report.passes.iter().map(|p| p.pass.block_px).collect();
            assert_eq!(passes, [REFILTER_PREVIEW_BLOCK_PX, 1]);
            let refiltered = renderer.with_framebuffer(Clone::clone);
            let (fresh, fresh_report) =
                render_blocking(scene.clone(), bvh.clone(), settings.clone(), filter.clone());
            assert!(!fresh_report.refiltered);
            assert!(
                same_pixels(&refiltered, &fresh),
                "{name}: {} differs after re-filtering",
                filter.name()
            );
        }
        // Shading is applied after the hit too: Lambert re-filters.
        settings.shading = Shading::Lambert;
        renderer.start(settings.clone(), FilterKind::Quadtree.build());
        assert!(renderer.wait().refiltered);
        let lit = renderer.with_framebuffer(Clone::clone);
        let (fresh, _) = render_blocking(
            scene.clone(),
            bvh.clone(),
            settings.clone(),
            FilterKind::Quadtree.build(),
        );
        assert!(same_pixels(&lit, &fresh));
        // Settings without coarse passes get no preview either.
        let mut plain = settings.clone();
        plain.coarse_blocks_px.clear();
        renderer.start(plain.clone(), FilterKind::Bilinear.build());
        let report = renderer.wait();
        assert!(report.refiltered);
        assert_eq!(report.passes.len(), 1);
        // A camera move traces again.
        settings.camera = crate::camera::orbit(&settings.camera, 0.1, 0.0);
        renderer.start(settings.clone(), FilterKind::Quadtree.build());
        let moved = renderer.wait();
        assert!(moved.finished && !moved.refiltered);
        assert_eq!(moved.passes.len(), 4);
    }
}

#[test]
fn a_refilter_keeps_the_finished_image_of_an_unchanged_filter_and_equals_a_fresh_render() {
    use crate::filter::FilterOptions;
    use crate::footprint::lod::LodChoice;
    let (scene, bvh) = setup("builtin:checker");
    let mut settings = RenderSettings::new(48, 32, scene.camera(0, 1.5).unwrap());
    settings.samples_per_pixel = 2;
    settings.tile_blocks = 8;
    let quadtree = |lod| {
        FilterKind::Quadtree.build_with(&FilterOptions {
            lod,
            ..FilterOptions::default()
        })
    };
    let fixed = LodChoice::Fixed(4);
    let renderer = Renderer::new(scene.clone(), bvh.clone());
    let (a, b) = (
        Counting::new(quadtree(LodChoice::default())),
        Counting::new(FilterKind::Bilinear.build()),
    );
    renderer.start_filters(settings.clone(), vec![a.clone(), b.clone()]);
    assert!(renderer.wait().finished);
    assert!(a.take() > 0 && b.take() > 0);
    // k changes: bilinear does not read it, so B's finished image is kept, unsampled.
    let before = renderer.version();
    let a = Counting::new(quadtree(fixed));
    renderer.start_filters(settings.clone(), vec![a.clone(), b.clone()]);
    assert!(renderer.wait().finished);
    assert!(a.take() > 0);
    assert_eq!(b.take(), 0, "the kept image was filtered again");
    // Its rows are not listed as changed (a viewer copies and encodes none), A's are.
    renderer.with_framebuffers(|fbs| {
        assert_eq!(fbs[0].rows_changed_since(before), Some(0..32));
        assert_eq!(fbs[1].rows_changed_since(before), None);
    });
    // Filter B changes: A's image is kept.
    let b = Counting::new(FilterKind::Ewa.build());
    renderer.start_filters(settings.clone(), vec![a.clone(), b.clone()]);
    assert!(renderer.wait().finished);
    assert_eq!(a.take(), 0, "the kept image was filtered again");
    assert!(b.take() > 0);
    // Both images equal a fresh renderer's, bit for bit.
    let fresh = Renderer::new(scene.clone(), bvh.clone());
    fresh.start_filters(
        settings.clone(),
        vec![quadtree(fixed), FilterKind::Ewa.build()],
    );
    assert!(fresh.wait().finished);
    let same = |x: &Framebuffer, y: &Framebuffer| {
        x.colors() == y.colors() && x.hits() == y.hits() && x.stats() == y.stats()
    };
    renderer.with_framebuffers(|kept| {
        fresh.with_framebuffers(|new| {
            assert!(same(&kept[0], &new[0]), "A");
            assert!(same(&kept[1], &new[1]), "B");
        })
    });
    // Other render settings keep nothing.
    let mut other = settings.clone();
    other.samples_per_pixel = 1;
    renderer.start_filters(other.clone(), vec![a.clone(), b.clone()]);
    assert!(renderer.wait().finished);
    assert!(a.take() > 0 && b.take() > 0);
    // Nor does a job after `forget_gbuffer` (`footprint bench` times full renders so).
    let bilinear = Counting::new(FilterKind::Bilinear.build());
    renderer.start_filters(other.clone(), vec![a.clone(), bilinear.clone()]);
    assert!(renderer.wait().finished);
    assert_eq!(a.take(), 0);
    renderer.forget_gbuffer();
    renderer.start_filters(other, vec![a.clone(), b.clone()]);
    assert!(renderer.wait().finished);
    assert!(a.take() > 0 && b.take() > 0);
}

#[test]
fn a_cancelled_jobs_images_are_not_kept() {
    let (scene, bvh) = setup("builtin:checker");
    let renderer = one_worker_renderer(&scene, bvh);
    let mut settings = RenderSettings::new(48, 32, scene.camera(0, 1.5).unwrap());
    settings.coarse_blocks_px = Vec::new();
    settings.tile_blocks = 8;
    let b = Counting::new(FilterKind::Bilinear.build());
    renderer.start_filters(
        settings.clone(),
        vec![FilterKind::Nearest.build(), b.clone()],
    );
    assert!(renderer.wait().finished);
    // A job that changes A is cancelled inside its first tile: B was kept by it, so
    // the next job keeps B still.
    let stuck = StuckFirstSample::new();
    b.take();
    renderer.start_filters(settings.clone(), vec![stuck.clone(), b.clone()]);
    stuck.gate.wait_entered();
    renderer.start_filters(
        settings.clone(),
        vec![FilterKind::Quadtree.build(), b.clone()],
    );
    stuck.gate.release();
    assert!(renderer.wait().finished);
    assert_eq!(b.take(), 0);
    // A job that changes B is cancelled: B's image is half done, so it is rendered
    // again even though the next job asks for the filter it held before.
    let stuck_b = StuckFirstSample::new();
    renderer.start_filters(
        settings.clone(),
        vec![FilterKind::Quadtree.build(), stuck_b.clone()],
    );
    stuck_b.gate.wait_entered();
    renderer.start_filters(
        settings.clone(),
        vec![FilterKind::Quadtree.build(), b.clone()],
    );
    stuck_b.gate.release();
    assert!(renderer.wait().finished);
    assert!(b.take() > 0, "a half-done image was kept");
}
