//! Renders one scene at full resolution only, with one or more filters and their default
//! options, and prints per filter the cells read per pixel, a hash of the sRGB image and
//! the render's time per pixel: a small, fixed run for counting instructions under
//! callgrind (a figure that does not move with the machine's load), side by side with the
//! same example built from another commit, and for timing filters against each other in one
//! process. The same hash means the same image, byte for byte.
//!
//! ```text
//! cargo build --release -p footprint-core --example render_once
//! RAYON_NUM_THREADS=1 valgrind --tool=callgrind --callgrind-out-file=/dev/null \
//!     target/release/examples/render_once [SCENE] [WIDTHxHEIGHT] [FILTERS] [ROUNDS]
//! ```
//!
//! Defaults: `builtin:checker`, `640x360`, `quadtree`, 1 round. `FILTERS` is a comma list
//! of filter names, each optionally with `-gauss` (the Gaussian pixel kernel, as
//! `footprint bench` names it: `quadtree-gauss`). With several rounds the filters are
//! rendered in turn, round after round (each filter's first render, which builds its
//! pyramid, is not timed), and the fastest round of each is printed with its ratio to the
//! first filter's: filters timed side by side, under the same load. With
//! `RENDER_ONCE_OUT=DIR` each filter's sRGB image is also written to
//! `DIR/SCENE-FILTER.rgba` (raw RGBA8, the scene's `:` and `/` as `_`), for `cmp`.

use std::sync::Arc;
use std::time::Instant;

use footprint_core::bvh::Bvh;
use footprint_core::fastmath::splitmix64;
use footprint_core::filter::prepared::PyramidCache;
use footprint_core::filter::{FilterKind, FilterOptions, PixelFilter, TextureFilter};
use footprint_core::render::{RenderSettings, render_blocking};
use footprint_core::scene::Scene;

/// One filter of the list: its name as given and the filter built once (its pyramid cache
/// kept across rounds).
struct Entry {
    name: String,
    filter: Arc<dyn TextureFilter>,
    best_secs: f64,
}

fn main() {
    let mut args = std::env::args().skip(1);
    let spec = args.next().unwrap_or_else(|| "builtin:checker".to_owned());
    let size = args.next().unwrap_or_else(|| "640x360".to_owned());
    let filter_names = args.next().unwrap_or_else(|| "quadtree".to_owned());
    let rounds: u32 = args
        .next()
        .map(|r| r.parse().expect("ROUNDS as a number"))
        .unwrap_or(1);
    let (width_px, height_px) = size
        .split_once('x')
        .and_then(|(a, b)| Some((a.parse::<u32>().ok()?, b.parse::<u32>().ok()?)))
        .expect("the size as WIDTHxHEIGHT");
    let mut entries: Vec<Entry> = filter_names
        .split(',')
        .map(|name| {
            let (base, pixel_filter) = match name.strip_suffix("-gauss") {
                Some(base) => (base, PixelFilter::Gauss),
                None => (name, PixelFilter::Box),
            };
            let kind = FilterKind::from_name(base).expect("a filter name");
            let options = FilterOptions {
                pixel_filter,
                ..FilterOptions::default()
            };
            Entry {
                name: name.to_owned(),
                filter: kind.build_shared(&options, &Arc::new(PyramidCache::default())),
                best_secs: f64::INFINITY,
            }
        })
        .collect();
    let scene = Arc::new(Scene::load(&spec).expect("the scene loads"));
    let bvh = Arc::new(Bvh::build(&scene));
    let aspect = width_px as f32 / height_px as f32;
    let camera = scene.camera(0, aspect).expect("the scene has a camera");
    let mut settings = RenderSettings::new(width_px, height_px, camera.with_aspect(aspect));
    // Only the full-resolution pass: the coarse previews would count their own work.
    settings.coarse_blocks_px = Vec::new();
    let out_dir = std::env::var_os("RENDER_ONCE_OUT");
    // Round 0 renders each filter once and reports it; with several rounds it is not timed
    // (its pyramid is built then), and the rounds after it are.
    let renders = if rounds > 1 { rounds + 1 } else { 1 };
    for round in 0..renders {
        for e in &mut entries {
            let start = Instant::now();
            let (fb, report) = render_blocking(
                Arc::clone(&scene),
                Arc::clone(&bvh),
                settings.clone(),
                Arc::clone(&e.filter),
            );
            let secs = start.elapsed().as_secs_f64();
            assert!(
                report.error.is_none(),
                "the render failed: {:?}",
                report.error
            );
            if round > 0 || rounds <= 1 {
                e.best_secs = e.best_secs.min(secs);
            }
            if round > 0 {
                continue;
            }
            let (mut cells, mut hits) = (0u64, 0u64);
            for (hit, stats) in fb.hits().iter().zip(fb.stats()) {
                if hit.is_hit() {
                    cells += u64::from(stats.cells_read);
                    hits += 1;
                }
            }
            let image = fb.to_srgb8();
            let hash = image
                .as_raw()
                .iter()
                .fold(0u64, |h, &b| splitmix64(h ^ u64::from(b)));
            println!(
                "{spec} {width_px}x{height_px} {}: {:.2} cells per hit pixel ({cells} cells, {hits} hit pixels), image hash {hash:016x}",
                e.name,
                cells as f64 / hits.max(1) as f64
            );
            if let Some(dir) = &out_dir {
                let file = format!("{}-{}.rgba", spec.replace([':', '/'], "_"), e.name);
                std::fs::write(std::path::Path::new(dir).join(file), image.as_raw())
                    .expect("the image is written");
            }
        }
    }
    let pixels = f64::from(width_px) * f64::from(height_px);
    let first = entries[0].best_secs;
    for e in &entries {
        println!(
            "{spec} {width_px}x{height_px} {}: best of {rounds} {:.1} ns per pixel, {:.3} of {}",
            e.name,
            e.best_secs * 1e9 / pixels,
            e.best_secs / first,
            entries[0].name
        );
    }
}
