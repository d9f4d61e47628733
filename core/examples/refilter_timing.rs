//! Times what the viewer does after a k or filter change, without a window: a 1280 × 720
//! job with filters A (quadtree) and B (bilinear) traced once, then re-filtered from the
//! kept G-buffer with another k (B, which reads no k, keeps its image), then with B changed
//! to nearest (A keeps its image), then with k switched back, told what a split compare at
//! the middle shows (A left, B right), whose pixels on screen are done after its `shown`
//! pass. Prints milliseconds per pass.
//!
//! `cargo run --release -p footprint-core --example refilter_timing [SCENE] [WIDTHxHEIGHT]`
//! (default 1280x720; a small size for callgrind)

use std::sync::Arc;

use footprint_core::bvh::Bvh;
use footprint_core::filter::FilterKind;
use footprint_core::filter::{FilterOptions, PyramidCache};
use footprint_core::footprint::lod::LodChoice;
use footprint_core::render::{PassPart, PixelRect, RenderSettings, Renderer};
use footprint_core::scene::Scene;

fn main() {
    let spec = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "builtin:checker".into());
    let scene = Arc::new(Scene::load(&spec).expect("scene"));
    let bvh = Arc::new(Bvh::build(&scene));
    let cache = Arc::new(PyramidCache::default());
    for t in &scene.textures {
        let _ = cache.get(t);
    }
    let camera = scene.camera(0, 16.0 / 9.0).unwrap();
    let (w, h) = std::env::args()
        .nth(2)
        .and_then(|s| {
            let (a, b) = s.split_once('x')?;
            Some((a.parse::<u32>().ok()?, b.parse::<u32>().ok()?))
        })
        .unwrap_or((1280, 720));
    let settings = RenderSettings::new(w, h, camera.with_aspect(w as f32 / h as f32));
    let renderer = Renderer::new(scene.clone(), bvh.clone());
    let filters = |options: &FilterOptions, b: FilterKind| {
        vec![
            FilterKind::Quadtree.build_shared(options, &cache),
            b.build_shared(options, &cache),
        ]
    };
    let auto = FilterOptions::default();
    let fixed = FilterOptions {
        lod: LodChoice::Fixed(6),
        ..FilterOptions::default()
    };
    for round in 0..3 {
        // A trace, not a re-filter of the last round's G-buffer (same camera).
        renderer.forget_gbuffer();
        renderer.start_filters(settings.clone(), filters(&auto, FilterKind::Bilinear));
        let traced = renderer.wait();
        // What the viewer's k switch does: A re-filtered, B (bilinear reads no k) kept.
        renderer.start_filters(settings.clone(), filters(&fixed, FilterKind::Bilinear));
        let refiltered = renderer.wait();
        assert!(refiltered.refiltered);
        // A change of filter B: B re-filtered, A (the same quadtree) kept.
        renderer.start_filters(settings.clone(), filters(&fixed, FilterKind::Nearest));
        let alone = renderer.wait();
        // A k switch back, told what the viewer's default compare shows: A the left half,
        // B the right one (B kept again).
        let shown = [
            PixelRect::whole(w / 2, h),
            PixelRect {
                x0: w / 2,
                ..PixelRect::whole(w, h)
            },
        ];
        renderer.start_filters_showing(
            settings.clone(),
            filters(&auto, FilterKind::Nearest),
            &shown,
        );
        let split = renderer.wait();
        let secs = |r: &footprint_core::render::JobReport| {
            r.passes
                .iter()
                .map(|p| {
                    let part = match p.pass.part {
                        PassPart::Whole => "",
                        PassPart::Shown => " shown",
                        PassPart::Rest => " rest",
                    };
                    format!(
                        "1/{}{part}: {:.1} ms",
                        p.pass.block_px,
                        p.elapsed_secs * 1e3
                    )
                })
                .collect::<Vec<_>>()
                .join(", ")
        };
        println!("round {round}");
        println!("  traced (quadtree + bilinear): {}", secs(&traced));
        println!(
            "  k switch (quadtree re-filtered, bilinear kept): {}",
            secs(&refiltered)
        );
        println!(
            "  B to nearest (nearest re-filtered, quadtree kept): {}",
            secs(&alone)
        );
        println!(
            "  k switch, split compare shown first (nearest kept): {}",
            secs(&split)
        );
    }
}
