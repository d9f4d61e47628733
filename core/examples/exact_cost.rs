//! The filter's own cost per footprint, without tracing: the ground footprints of
//! `builtin:checker` through `quadtree` with each fragment mode, on one thread (best of a
//! few rounds), with the cells read. Isolates the cut/integral from the renderer.
//!
//! `cargo run --release -p footprint-core --example exact_cost [WIDTHxHEIGHT] [k…]`
//!
//! `EXACT_COST_ONLY=bilinear,exact` runs one reconstruction and fragment mode alone (for a
//! profiler), `EXACT_COST_ONLY=ewa` EWA and bilinear alone; by default the last rows are EWA
//! and bilinear on the same footprints, for scale.

use std::sync::Arc;
use std::time::Instant;

use footprint_core::bvh::Bvh;
use footprint_core::filter::{
    FilterKind, FilterOptions, FootprintFilter, PreparedTexture, Reconstruction,
};
use footprint_core::footprint::fragments::FragmentMode;
use footprint_core::footprint::lod::LodChoice;
use footprint_core::scene::Scene;
use footprint_core::testing::mesh_pixel_footprints;
use footprint_core::texture::wrap::WrapMode;

fn main() {
    let mut args = std::env::args().skip(1);
    let size = args.next().unwrap_or_else(|| "640x360".to_owned());
    let (w, h) = size
        .split_once('x')
        .and_then(|(a, b)| Some((a.parse::<u32>().ok()?, b.parse::<u32>().ok()?)))
        .unwrap_or((640, 360));
    let lods: Vec<String> = args.collect();
    let lods = if lods.is_empty() {
        vec!["auto".to_owned()]
    } else {
        lods
    };
    let scene = Scene::load("builtin:checker").expect("built-in scene");
    let bvh = Bvh::build(&scene);
    let footprints = mesh_pixel_footprints(&scene, &bvh, "ground", w, h);
    let texture = scene
        .textures
        .iter()
        .find(|t| t.name().contains("checkerboard"))
        .expect("checkerboard");
    let prepared = PreparedTexture::new(Arc::clone(texture));
    let wrap = WrapMode::Repeat;
    println!("{} ground footprints at {w}x{h}", footprints.len());
    println!("| k | reconstruction | fragments | ns/footprint | cells/footprint |");
    println!("|---|---|---|---|---|");
    let only = std::env::var("EXACT_COST_ONLY").ok();
    let mut kinds = vec![];
    for lod in &lods {
        for rec in [Reconstruction::Bilinear, Reconstruction::Nearest] {
            for mode in [FragmentMode::CellSlabs, FragmentMode::Exact] {
                if only
                    .as_deref()
                    .is_some_and(|o| o != format!("{},{}", rec.name(), mode.name()))
                {
                    continue;
                }
                kinds.push((FilterKind::Quadtree, lod.as_str(), rec, mode));
            }
        }
    }
    if only.is_none() || only.as_deref() == Some("ewa") {
        kinds.retain(|_| only.is_none());
        for kind in [FilterKind::Ewa, FilterKind::Bilinear] {
            kinds.push((kind, "auto", Reconstruction::Bilinear, FragmentMode::Exact));
        }
    }
    {
        for &(kind, lod, rec, mode) in &kinds {
            {
                let f = FootprintFilter::new(
                    kind,
                    FilterOptions {
                        lod: LodChoice::parse(lod).expect("k"),
                        fragments: mode,
                        reconstruction: rec,
                        ..FilterOptions::default()
                    },
                );
                let mut best = f64::INFINITY;
                let mut cells = 0u64;
                for _ in 0..5 {
                    cells = 0;
                    let start = Instant::now();
                    for fp in &footprints {
                        let s = f.filter_footprint(&prepared, fp, wrap, wrap);
                        cells += s.stats.cells_read as u64;
                        std::hint::black_box(s.color);
                    }
                    best = best.min(start.elapsed().as_secs_f64());
                }
                let n = footprints.len() as f64;
                println!(
                    "| {} {lod} | {} | {} | {:.0} | {:.1} |",
                    kind.name(),
                    rec.name(),
                    mode.name(),
                    best * 1e9 / n,
                    cells as f64 / n
                );
            }
        }
    }
}
