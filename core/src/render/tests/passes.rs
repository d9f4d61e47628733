//! Passes and tiles: coarse to fine, the jitter, each pass's blocks, statistics and display
//! bytes as the framebuffers receive them.

use super::*;

#[test]
fn jittered_samples_get_sub_pixel_footprints() {
    let (scene, bvh) = setup("builtin:checker");
    let camera = scene.camera(0, 1.0).unwrap();
    for (spp, want) in [(1u32, 1.0f32), (4, 0.5), (9, 1.0 / 3.0)] {
        let mut settings = RenderSettings::new(16, 16, camera.clone());
        settings.samples_per_pixel = spp;
        settings.coarse_blocks_px = vec![4];
        let recorder = Arc::new(RegionRecorder(Default::default()));
        let (_, report) = render_blocking(scene.clone(), bvh.clone(), settings, recorder.clone());
        assert!(report.finished);
        let seen = recorder.0.lock().unwrap().clone();
        // The coarse pass's samples (one per 4 × 4 block) stand for their block, the
        // full-resolution passes' (one per pixel and pass) for 1/√n px; only textured
        // hits reach the filter, so the counts are at most 16 and 256 n.
        let near = |side: f32, expected: f32| (side - expected).abs() < 1e-6;
        let coarse = seen.iter().filter(|&&side| near(side, 4.0)).count();
        let fine = seen.iter().filter(|&&side| near(side, want)).count();
        assert!((1..=16).contains(&coarse), "spp {spp}: {coarse} coarse");
        assert!(
            (1..=256 * spp as usize).contains(&fine),
            "spp {spp}: {fine} fine"
        );
        assert_eq!(
            coarse + fine,
            seen.len(),
            "spp {spp}: a region of another side"
        );
    }
}

#[test]
fn passes_go_coarse_to_fine_then_jitter() {
    let cam = Camera::look_at(Vec3::Z, Vec3::ZERO, 1.0, 1.0);
    let mut s = RenderSettings::new(10, 10, cam);
    s.samples_per_pixel = 3;
    let p: Vec<(u32, u32)> = s
        .passes()
        .iter()
        .map(|p| (p.block_px, p.sample_index))
        .collect();
    assert_eq!(p, vec![(8, 0), (4, 0), (2, 0), (1, 0), (1, 1), (1, 2)]);
    assert_eq!(
        Pass {
            block_px: 4,
            sample_index: 0,
            part: PassPart::Whole,
        }
        .ray_count(10, 9),
        9
    );
    assert_eq!(jitter(1, 2, 3, 0), Vec2::splat(0.5));
    // Jitter depends on the seed, the pixel and the sample, and stays inside the pixel.
    assert_ne!(jitter(1, 2, 3, 1), jitter(2, 2, 3, 1));
    assert_ne!(jitter(1, 2, 3, 1), jitter(1, 3, 3, 1));
    assert_ne!(jitter(1, 2, 3, 1), jitter(1, 2, 3, 2));
    for s in 1..200 {
        let j = jitter(9, s, 2 * s, s);
        assert!(
            (0.0..1.0).contains(&j.x) && (0.0..1.0).contains(&j.y),
            "{j}"
        );
    }
}

#[test]
fn full_job_is_deterministic_and_matches_shade_sample() {
    let (scene, bvh) = setup("builtin:room");
    let cam = scene.camera(0, 2.0).unwrap();
    let mut settings = RenderSettings::new(64, 32, cam);
    settings.samples_per_pixel = 2;
    settings.seed = 7;
    settings.tile_blocks = 16;
    let filter = FilterKind::Bilinear.build();
    let (a, report) = render_blocking(scene.clone(), bvh.clone(), settings.clone(), filter.clone());
    assert!(report.finished);
    assert_eq!(report.passes.len(), 5);
    assert_eq!(report.rays(), 8 * 4 + 16 * 8 + 32 * 16 + 2 * 64 * 32);
    let (b, _) = render_blocking(scene.clone(), bvh.clone(), settings.clone(), filter.clone());
    assert_eq!(a.colors(), b.colors());
    // The stored hit and statistics are the pixel-centre sample's, and the colour is the
    // mean of the centre sample and the jittered one (the bilinear filter ignores the
    // region, so `shade_sample`'s whole-pixel region gives the same values).
    let shade = |sample_px: Vec2| {
        shade_sample(
            &scene,
            &bvh,
            &settings,
            filter.as_ref(),
            sample_px,
            sample_px - Vec2::splat(0.5),
            1,
        )
    };
    let pixel = Vec2::new(20.0, 10.0);
    let s = shade(pixel + Vec2::splat(0.5));
    let jittered = shade(pixel + jitter(settings.seed, 20, 10, 1));
    assert!(s.hit.is_hit());
    assert_eq!(a.hit(20, 10), s.hit);
    assert_eq!(a.stat(20, 10), s.stats);
    assert_eq!(s.stats, FilterStats::texels(4));
    assert_eq!(a.color(20, 10), (s.color + jittered.color) * 0.5);
    assert!(a.hits().iter().filter(|h| h.is_hit()).count() > 64 * 32 / 2);
    // A different seed changes the jittered average but not the hits.
    settings.seed = 8;
    let (c, _) = render_blocking(scene.clone(), bvh.clone(), settings.clone(), filter);
    assert_ne!(a.colors(), c.colors());
    assert_eq!(a.hits(), c.hits());
    // With one sample per pixel the region is the whole pixel, as `shade_sample`'s, so a
    // footprint filter's colour, hit and statistics all match it.
    settings.samples_per_pixel = 1;
    let quadtree = FilterKind::Quadtree.build();
    let (q, _) = render_blocking(
        scene.clone(),
        bvh.clone(),
        settings.clone(),
        quadtree.clone(),
    );
    for (x, y) in [(20, 10), (40, 20), (5, 28)] {
        let centre = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
        let s = shade_sample(
            &scene,
            &bvh,
            &settings,
            quadtree.as_ref(),
            centre,
            centre - Vec2::splat(0.5),
            1,
        );
        assert_eq!(q.hit(x, y), s.hit, "({x}, {y})");
        assert_eq!(q.stat(x, y), s.stats, "({x}, {y})");
        assert_eq!(q.color(x, y), s.color, "({x}, {y})");
    }
    assert!(q.stat(20, 10).cells_read > 0);
}

#[test]
fn the_statistics_of_a_coarse_pass_read_per_block_are_the_per_pixel_ones() {
    // 45 × 21 in blocks of 8: the last column and row of blocks are cut by the border
    // and weigh less.
    let (w, h, b) = (45usize, 21usize, 8usize);
    let mut fb = Framebuffer::new(w as u32, h as u32, Vec4::ZERO);
    for y in 0..h {
        for x in 0..w {
            let (bx, by) = (x / b, y / b);
            let i = y * w + x;
            if (bx + by) % 3 != 0 {
                fb.hits[i].mesh = 0;
            }
            fb.stats[i].cells_read = (7 * bx + 13 * by) as u32;
            fb.stats[i].level = Some(0.25 * bx as f32 + by as f32);
            fb.stats[i].fragments = (bx % 2) as u32;
            fb.stats[i].cells_by_level =
                crate::filter::LevelCells::single((by % 4) as u32, (bx + 1) as u64);
        }
    }
    let per_pixel = crate::metrics::frame_stat_means(&fb);
    // Read per block as a finished coarse pass stores them (the means read
    // `stats_block_px`; setting only `block_px` here once left this test reading per
    // pixel twice).
    fb.block_px = b as u32;
    fb.stats_block_px = b as u32;
    // Stored per block, only each block's top-left pixel counts: the others may hold
    // anything.
    for y in 0..h {
        for x in (0..w).filter(|x| x % b != 0 || y % b != 0) {
            fb.stats[y * w + x].cells_read = 1_000_000;
            fb.hits[y * w + x].mesh = NO_HIT;
        }
    }
    let per_block = crate::metrics::frame_stat_means(&fb);
    // Bands of any height, aligned to the blocks or not, sum to the one pass exactly.
    for stored in [1, b as u32] {
        fb.stats_block_px = stored;
        let whole = crate::metrics::frame_stat_means(&fb);
        for band in [1u32, 3, 8, 13, 21, 40] {
            let mut sums = crate::metrics::FrameStatSums::default();
            for y in (0..h as u32).step_by(band as usize) {
                sums.add_rows(&fb, y..y + band);
            }
            assert_eq!(sums.means(), whole, "stored per {stored}, bands of {band}");
        }
    }
    fb.stats_block_px = b as u32;
    assert_eq!(per_block.hit_pixels, per_pixel.hit_pixels);
    let close = |a: f64, c: f64| (a - c).abs() <= 1e-12 * c.abs().max(1.0);
    assert!(close(per_block.cells_read, per_pixel.cells_read));
    assert!(close(per_block.k, per_pixel.k));
    assert!(close(per_block.fragments, per_pixel.fragments));
    for (a, c) in per_block
        .cells_by_level
        .iter()
        .zip(&per_pixel.cells_by_level)
    {
        assert!(close(*a, *c), "{a} {c}");
    }
    assert!(per_pixel.cells_read > 0.0 && per_pixel.k > 0.0);
}

#[test]
fn the_stats_id_moves_with_the_statistics_and_not_with_jittered_samples() {
    let (scene, bvh) = setup("builtin:checker");
    let cam = scene.camera(0, 1.0).unwrap();
    let (w, h) = (40u32, 24u32);
    let mut settings = RenderSettings::new(w, h, cam);
    settings.coarse_blocks_px = vec![8];
    settings.tile_blocks = 64;
    let filters = vec![FilterKind::Nearest.build(), FilterKind::Bilinear.build()];
    let mut st = test_state(w, h, 2, Vec4::ZERO);
    st.gbuffer_filling = vec![None; (w * h) as usize];
    let ids = |st: &State| [st.framebuffers[0].stats_id(), st.framebuffers[1].stats_id()];
    let shown = everything(&settings, filters.len());
    let run = |st: &mut State, block_px, sample_index, keep: &[bool]| {
        let pass = Pass {
            block_px,
            sample_index,
            part: PassPart::Whole,
        };
        let t = render_tile(
            &TileJob {
                scene: &scene,
                bvh: &bvh,
                settings: &settings,
                filters: &filters,
                gbuffer: None,
                shown: &shown,
                keep,
            },
            pass,
            UVec2::ZERO,
        );
        write_tile(st, &t, pass, &shown, keep);
        finish_pass_blocks(st, pass, keep);
    };
    let fresh = ids(&st);
    // A coarse pass writes hits and statistics (per block).
    run(&mut st, 8, 0, &[]);
    let coarse = ids(&st);
    assert!(coarse[0] != fresh[0] && coarse[1] != fresh[1]);
    // So does the centre pass, but not into a kept image.
    st.framebuffers[0].expand_stat_blocks();
    let expanded = ids(&st);
    assert_ne!(expanded[0], coarse[0]);
    run(&mut st, 1, 0, &[true, false]);
    let centre = ids(&st);
    assert_eq!(
        centre[0], expanded[0],
        "the kept image's statistics did not change"
    );
    assert_ne!(centre[1], coarse[1]);
    // A jittered sample refines the colours only: the ids stay, and so do the means.
    let means = crate::metrics::frame_stat_means(&st.framebuffers[1]);
    let (version, colors) = (
        st.framebuffers[1].version(),
        st.framebuffers[1].colors().to_vec(),
    );
    run(&mut st, 1, 1, &[]);
    assert_eq!(ids(&st), centre);
    assert_ne!(st.framebuffers[1].version(), version);
    assert_ne!(st.framebuffers[1].colors(), &colors[..]);
    assert_eq!(crate::metrics::frame_stat_means(&st.framebuffers[1]), means);
}

#[test]
fn coarse_pass_fills_blocks_completely() {
    let (scene, bvh) = setup("builtin:checker");
    let cam = scene.camera(0, 1.0).unwrap();
    let mut settings = RenderSettings::new(40, 24, cam);
    settings.coarse_blocks_px = vec![8];
    let filters = vec![FilterKind::Nearest.build()];
    let mut st = test_state(40, 24, 1, Vec4::ZERO);
    st.gbuffer_filling = vec![None; 40 * 24];
    let pass = Pass {
        block_px: 8,
        sample_index: 0,
        part: PassPart::Whole,
    };
    // Tiles are 4 blocks of 8 pixels wide: two cover the 40-pixel width, the second
    // clipped to one block.
    settings.tile_blocks = 4;
    for tx in 0..2 {
        let t = render_tile(
            &TileJob {
                scene: &scene,
                bvh: &bvh,
                settings: &settings,
                filters: &filters,
                gbuffer: None,
                shown: &everything(&settings, filters.len()),
                keep: &[],
            },
            pass,
            UVec2::new(tx * 32, 0),
        );
        assert_eq!(t.size, UVec2::new(if tx == 0 { 32 } else { 8 }, 24));
        // Coarse passes do not fill the G-buffer.
        assert!(t.centre_hits.is_empty());
        write_tile(
            &mut st,
            &t,
            pass,
            &everything(&settings, filters.len()),
            &[],
        );
    }
    let fb = &st.framebuffers[0];
    for y in 0..24 {
        for x in 0..40 {
            assert_eq!(fb.color(x, y), fb.color(x / 8 * 8, y / 8 * 8), "({x}, {y})");
            assert_eq!(fb.color(x, y).w, 1.0);
        }
    }
    // Until the pass is marked finished the framebuffer does not claim its blocks.
    assert_eq!(fb.block_px(), 1);
    finish_pass_blocks(&mut st, pass, &[]);
    let fb = &st.framebuffers[0];
    assert_eq!((fb.block_px(), fb.stats_block_px()), (8, 8));
    for y in 0..24 {
        for x in 0..40 {
            assert_eq!(fb.hit(x, y), fb.hit(x / 8 * 8, y / 8 * 8), "({x}, {y})");
            assert_eq!(fb.stat(x, y), fb.stat(x / 8 * 8, y / 8 * 8), "({x}, {y})");
        }
    }
    // Expanded, every pixel stores its block's hit and statistics itself.
    let mut expanded = fb.clone();
    expanded.expand_stat_blocks();
    assert_eq!(expanded.stats_block_px(), 1);
    let resolved: Vec<_> = fb.pixel_hits_and_stats().map(|(h, s)| (*h, *s)).collect();
    let stored: Vec<_> = expanded
        .hits()
        .iter()
        .zip(expanded.stats())
        .map(|(h, s)| (*h, *s))
        .collect();
    assert_eq!(resolved, stored);
    assert!(resolved.iter().any(|(h, _)| h.is_hit()));
    let (bw, bh, blocks) = fb.block_colors();
    assert_eq!((bw, bh), (5, 3));
    for by in 0..3 {
        for bx in 0..5 {
            assert_eq!(blocks[(by * 5 + bx) as usize], fb.color(bx * 8, by * 8));
        }
    }
    assert_eq!(fb.rows_changed_since(0), Some(0..24));
    let version = fb.version();
    assert_eq!(fb.rows_changed_since(version), None);
    // One tile of a finer pass: its rows changed, and the blocks are the finer ones.
    let finer = Pass {
        block_px: 4,
        sample_index: 0,
        part: PassPart::Whole,
    };
    settings.tile_blocks = 2;
    let t = render_tile(
        &TileJob {
            scene: &scene,
            bvh: &bvh,
            settings: &settings,
            filters: &filters,
            gbuffer: None,
            shown: &everything(&settings, filters.len()),
            keep: &[],
        },
        finer,
        UVec2::new(8, 8),
    );
    write_tile(
        &mut st,
        &t,
        finer,
        &everything(&settings, filters.len()),
        &[],
    );
    let fb = &st.framebuffers[0];
    assert_eq!(fb.block_px(), 4);
    assert_eq!(fb.rows_changed_since(version), Some(8..16));
}

#[test]
fn the_display_encoding_is_the_export_encoding() {
    let (scene, bvh) = setup("builtin:room");
    let cam = scene.camera(0, 1.0).unwrap();
    let (fb, _) = render_blocking(
        scene,
        bvh,
        RenderSettings::new(40, 30, cam),
        FilterKind::Quadtree.build(),
    );
    // The bytes shown and exported are the exact encoding of every colour.
    let exact: Vec<u8> = fb
        .colors()
        .iter()
        .flat_map(|&c| crate::texture::encode_srgb8(c))
        .collect();
    assert_eq!(fb.srgb8().as_flattened(), exact.as_slice());
    assert_eq!(fb.to_srgb8().into_raw(), exact);
}

/// Whether every framebuffer's display bytes are the encoding of its colours.
fn srgb8_follows_colors(fbs: &[Framebuffer]) -> Result<(), String> {
    for (i, fb) in fbs.iter().enumerate() {
        let want: Vec<[u8; 4]> = fb.colors().iter().map(|&c| encode_srgb8_fast(c)).collect();
        if fb.srgb8() != want.as_slice() {
            let at = fb.srgb8().iter().zip(&want).position(|(a, b)| a != b);
            return Err(format!(
                "framebuffer {i}, version {}: pixel {at:?}",
                fb.version()
            ));
        }
    }
    Ok(())
}

#[test]
fn the_display_bytes_follow_the_colours_through_every_kind_of_pass() {
    // Coarse passes, the centre pass, jittered passes, a re-filter's preview and its
    // split shown and rest parts, and a side the re-filter keeps: after every tile the
    // bytes a viewer copies equal the encoding of the colours.
    let (scene, bvh) = setup("builtin:checker");
    let renderer = one_worker_renderer(&scene, bvh);
    let mut settings = RenderSettings::new(48, 32, scene.camera(0, 1.6).unwrap());
    settings.coarse_blocks_px = vec![8, 4];
    settings.tile_blocks = 2;
    settings.samples_per_pixel = 3;
    let watch = |what: &str| {
        let mut looks = 0;
        loop {
            let done = renderer.with_framebuffers_and_progress(|fbs, progress| {
                if let Err(e) = srgb8_follows_colors(fbs) {
                    panic!("{what}: {e}");
                }
                progress.finished
            });
            looks += 1;
            if done {
                break;
            }
            std::thread::yield_now();
        }
        assert!(renderer.wait().finished, "{what}");
        assert!(looks > 1, "{what}: the job was never seen running");
    };
    renderer.start_filters(
        settings.clone(),
        vec![FilterKind::Quadtree.build(), FilterKind::Bilinear.build()],
    );
    watch("traced job");
    let left = PixelRect {
        x0: 0,
        y0: 0,
        x1: 24,
        y1: 32,
    };
    renderer.start_filters_showing(
        settings.clone(),
        vec![FilterKind::Nearest.build(), FilterKind::Bilinear.build()],
        &[left, PixelRect::whole(48, 32)],
    );
    watch("re-filter keeping B");
}

/// The bug: a job's coarse passes ran before its full-resolution pass set up the running
/// sums, and `write_tile` zipped the framebuffers with those (still empty) sums, so no
/// coarse tile was written. The viewer showed the previous image at block resolution
/// after every camera move and as every re-filter's preview, and its "first image"
/// timings timed that stale image.
#[test]
fn coarse_passes_and_the_refilter_preview_write_their_blocks_before_the_centre_pass() {
    let (scene, bvh) = setup("builtin:checker");
    let renderer = one_worker_renderer(&scene, bvh);
    let (w, h) = (64u32, 40u32);
    let mut settings = RenderSettings::new(w, h, scene.camera(0, 1.6).unwrap());
    settings.coarse_blocks_px = vec![8, 4];
    settings.tile_blocks = 4;
    let held = Arc::new(HeldAtTheCentrePass(Gate::new()));
    // What the coarse passes must have written: every pixel whose block's sample hit the
    // textured ground holds the filter's colour, and no pixel holds it otherwise.
    let check = |what: &str, block_px: u32| {
        renderer.with_framebuffer(|fb| {
            let held_pixels = fb.colors().iter().filter(|&&c| c == HELD_COLOR).count();
            assert!(
                held_pixels > (w * h / 4) as usize,
                "{what}: {held_pixels} of {} pixels hold the coarse passes' colour",
                w * h
            );
            // The centre pass's tiles of sky ask the filter nothing and may be in
            // already (so the framebuffer need not claim its blocks); they are one colour.
            // The pass expanded the hits and statistics to every pixel before them.
            assert_eq!(fb.stats_block_px(), 1, "{what}");
            let hit_pixels = fb
                .pixel_hits_and_stats()
                .filter(|(h, _)| h.is_hit())
                .count();
            assert!(hit_pixels >= held_pixels, "{what}: {hit_pixels} hits");
            for y in 0..h {
                for x in 0..w {
                    let corner = (x / block_px * block_px, y / block_px * block_px);
                    assert_eq!(
                        fb.color(x, y),
                        fb.color(corner.0, corner.1),
                        "{what}: ({x}, {y}) is not one block of {block_px}"
                    );
                    // The hits and statistics are kept once per block, and every pixel
                    // reads its block's.
                    assert_eq!(fb.hit(x, y), fb.hit(corner.0, corner.1), "{what}");
                    assert_eq!(fb.stat(x, y), fb.stat(corner.0, corner.1), "{what}");
                }
            }
        })
    };
    // A fresh renderer's first job, and a job after a camera move (the first job's
    // buffers are spares by then): both traced, 1/8 then 1/4.
    for (job, dolly) in [("first job", 1.6f32), ("after a move", 1.7)] {
        settings.camera = scene.camera(0, dolly).unwrap();
        held.0.rearm();
        renderer.start(settings.clone(), held.clone());
        held.0.wait_entered();
        check(job, 4);
        held.0.release();
        assert!(renderer.wait().finished, "{job}");
    }
    // A re-filter from the G-buffer: its preview pass, in preview blocks. The framebuffer
    // holds the held colour already, so first re-filter with bilinear.
    renderer.start(settings.clone(), FilterKind::Bilinear.build());
    assert!(renderer.wait().finished);
    held.0.rearm();
    renderer.start(settings.clone(), held.clone());
    held.0.wait_entered();
    check("re-filter preview", REFILTER_PREVIEW_BLOCK_PX);
    held.0.release();
    assert!(renderer.wait().finished);
}
