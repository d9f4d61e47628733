//! Times what the viewer does after a k or filter change, without a window: a 1280 × 720
//! job with filters A and B traced once, then re-filtered from the kept G-buffer with
//! another k, side by side with a fresh trace of the same filters; then the same re-filter
//! told what a split compare at the middle shows (A left, B right), whose pixels on screen
//! are done after its `shown` pass. Prints seconds per pass.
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
        let opts = if round % 2 == 0 { &fixed } else { &auto };
        renderer.start_filters(settings.clone(), filters(opts, FilterKind::Bilinear));
        let refiltered = renderer.wait();
        assert!(refiltered.refiltered);
        // The re-filter of quadtree alone (B = nearest, the cheapest second filter).
        renderer.start_filters(settings.clone(), filters(opts, FilterKind::Nearest));
        let alone = renderer.wait();
        // The viewer's default compare: A shows the left half, B the right one.
        let shown = [
            PixelRect::whole(w / 2, h),
            PixelRect {
                x0: w / 2,
                ..PixelRect::whole(w, h)
            },
        ];
        renderer.start_filters_showing(
            settings.clone(),
            filters(opts, FilterKind::Bilinear),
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
        println!("  re-filtered (quadtree + bilinear): {}", secs(&refiltered));
        println!("  re-filtered (quadtree + nearest): {}", secs(&alone));
        println!("  re-filtered, split compare shown first: {}", secs(&split));
    }
}
