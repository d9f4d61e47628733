//! `footprint bench`: every filter on every scene, measured side by side in one run.
//!
//! Per scene and filter: ns per pixel of one full-resolution pass (the minimum over
//! `--repeats` interleaved rounds, so the machine's noise hits all filters alike, and the
//! ratio to bilinear from the same round), cells or texels read per pixel (machine
//! independent), PSNR and FLIP against the reference render, and temporal stability: over a
//! slow dolly of `--frames` frames, flicker = mean over pixels of the standard deviation over
//! time of (image − reference), in 8-bit sRGB units scaled to [0, 1].

use std::fmt::Write as _;
use std::path::PathBuf;
use std::sync::Arc;

use anyhow::{Context, bail};
use footprint_core::bvh::Bvh;
use footprint_core::camera::{Camera, dolly};
use footprint_core::filter::FilterOptions;
use footprint_core::metrics::psnr_rgb8;
use footprint_core::render::{FilterKind, Framebuffer, RenderSettings, render_blocking};
use footprint_core::scene::Scene;

/// Arguments of `footprint bench`.
#[derive(clap::Args, Debug)]
#[command(after_help = "\
Prints a markdown table per scene: filter, ns/pixel, ratio to bilinear, cells read per pixel,
PSNR (dB) and FLIP against the reference, and flicker over a slow dolly. With --csv, the same
rows as CSV with the header
  scene,filter,ns_per_pixel,ratio_to_bilinear,cells_per_pixel,psnr_db,flip,flicker
Exit codes: 0 success, 2 bad argument or unloadable scene.")]
pub struct Args {
    /// Scenes, comma-separated (built-in names or glTF files).
    #[arg(
        long,
        default_value = "builtin:checker,builtin:sweep,builtin:room",
        value_delimiter = ','
    )]
    scenes: Vec<String>,
    /// Filters to measure, comma-separated.
    #[arg(
        long,
        default_value = "nearest,bilinear,trilinear,ewa,sat,quadtree",
        value_delimiter = ','
    )]
    filters: Vec<String>,
    /// Image size for timing and PSNR, WIDTHxHEIGHT.
    #[arg(long, default_value = "1280x720")]
    size: String,
    /// Sub-pixel samples per axis of the reference render.
    #[arg(long, default_value_t = 16)]
    reference_samples: u32,
    /// Interleaved timing rounds; each filter's time is its minimum.
    #[arg(long, default_value_t = 3)]
    repeats: u32,
    /// Frames of the dolly for the flicker measurement (0 skips it).
    #[arg(long, default_value_t = 8)]
    frames: u32,
    /// Image size of the flicker frames (each needs its own reference render).
    #[arg(long, default_value = "320x180")]
    flicker_size: String,
    /// Also write the rows as CSV to this file (overwritten).
    #[arg(long, value_name = "FILE")]
    csv: Option<PathBuf>,
    /// Also write a PNG plot, one panel per scene: PSNR against cost (× bilinear).
    #[arg(long, value_name = "FILE")]
    plot: Option<PathBuf>,
}

/// One measured row.
#[derive(Clone, Debug, serde::Serialize)]
struct Row {
    scene: String,
    filter: String,
    ns_per_pixel: f64,
    ratio_to_bilinear: f64,
    cells_per_pixel: f64,
    psnr_db: f64,
    flip: f64,
    flicker: f64,
}

fn parse_size(text: &str, flag: &str) -> anyhow::Result<(u32, u32)> {
    let (w, h) = text
        .split_once('x')
        .with_context(|| format!("{flag} {text:?}: expected WIDTHxHEIGHT"))?;
    let w: u32 = w
        .parse()
        .with_context(|| format!("{flag} {text:?}: bad width"))?;
    let h: u32 = h
        .parse()
        .with_context(|| format!("{flag} {text:?}: bad height"))?;
    if w == 0 || h == 0 || w > 8192 || h > 8192 {
        bail!("{flag} {text:?}: each side must be 1 … 8192");
    }
    Ok((w, h))
}

struct Prepared {
    scene: Arc<Scene>,
    bvh: Arc<Bvh>,
    camera: Camera,
}

fn settings(camera: &Camera, (w, h): (u32, u32)) -> RenderSettings {
    let mut s = RenderSettings::new(w, h, camera.clone().with_aspect(w as f32 / h as f32));
    // Only the full-resolution pass: the coarse passes are for the viewer's first frames.
    s.coarse_blocks_px = Vec::new();
    s
}

fn render(
    p: &Prepared,
    camera: &Camera,
    size: (u32, u32),
    kind: FilterKind,
    options: &FilterOptions,
) -> (Framebuffer, f64) {
    let (fb, report) = render_blocking(
        p.scene.clone(),
        p.bvh.clone(),
        settings(camera, size),
        kind.build_with(options),
    );
    (fb, report.elapsed_secs)
}

fn mean_cells(fb: &Framebuffer) -> f64 {
    let hits: Vec<f64> = fb
        .hits()
        .iter()
        .zip(fb.stats())
        .filter(|(h, _)| h.is_hit())
        .map(|(_, s)| s.cells_read as f64)
        .collect();
    if hits.is_empty() {
        0.0
    } else {
        hits.iter().sum::<f64>() / hits.len() as f64
    }
}

/// Mean over pixels of the standard deviation over frames of (image − reference), per pixel
/// the mean over RGB, in [0, 1] units of 8-bit sRGB.
fn flicker(images: &[image::RgbaImage], references: &[image::RgbaImage]) -> f64 {
    let n = images.len() as f64;
    let pixels = images[0].as_raw().len() / 4;
    let mut total = 0.0;
    for p in 0..pixels {
        let mut sum = 0.0;
        let mut sum_sq = 0.0;
        for (img, reference) in images.iter().zip(references) {
            let a = &img.as_raw()[p * 4..p * 4 + 3];
            let b = &reference.as_raw()[p * 4..p * 4 + 3];
            let d = (0..3).map(|c| a[c] as f64 - b[c] as f64).sum::<f64>() / (3.0 * 255.0);
            sum += d;
            sum_sq += d * d;
        }
        let mean = sum / n;
        total += (sum_sq / n - mean * mean).max(0.0).sqrt();
    }
    total / pixels as f64
}

/// Runs the subcommand.
pub fn run(args: &Args) -> anyhow::Result<()> {
    let size = parse_size(&args.size, "--size")?;
    let flicker_size = parse_size(&args.flicker_size, "--flicker-size")?;
    let mut kinds = Vec::new();
    for name in &args.filters {
        let kind = FilterKind::from_name(name).with_context(|| {
            let all: Vec<&str> = FilterKind::ALL.iter().map(|k| k.name()).collect();
            format!(
                "--filters: unknown filter {name:?} (known: {})",
                all.join(", ")
            )
        })?;
        kinds.push(kind);
    }
    if !kinds.contains(&FilterKind::Bilinear) {
        kinds.insert(0, FilterKind::Bilinear);
    }
    let options = FilterOptions::default();
    let reference_options = FilterOptions {
        reference_samples_per_axis: args.reference_samples.max(1),
        ..FilterOptions::default()
    };
    let mut rows = Vec::new();
    let mut out = String::new();
    for spec in &args.scenes {
        let scene = Arc::new(Scene::load(spec)?);
        let bvh = Arc::new(Bvh::build(&scene));
        let camera = scene
            .camera(0, size.0 as f32 / size.1 as f32)
            .with_context(|| format!("scene {spec} has no camera"))?;
        let p = Prepared { scene, bvh, camera };
        eprintln!(
            "bench: {spec}: reference ({0}×{0} rays per pixel)…",
            args.reference_samples
        );
        let (reference, _) = render(
            &p,
            &p.camera,
            size,
            FilterKind::Reference,
            &reference_options,
        );
        let reference = reference.to_srgb8();

        // Timing rounds, interleaved over the filters.
        let mut best = vec![f64::INFINITY; kinds.len()];
        let mut frames = vec![None; kinds.len()];
        for round in 0..args.repeats.max(1) {
            for (i, kind) in kinds.iter().enumerate() {
                eprintln!("bench: {spec}: {} (round {})", kind.name(), round + 1);
                let (fb, secs) = render(&p, &p.camera, size, *kind, &options);
                best[i] = best[i].min(secs);
                frames[i] = Some(fb);
            }
        }
        let bilinear_secs = best[kinds
            .iter()
            .position(|k| *k == FilterKind::Bilinear)
            .unwrap_or(0)];

        // Flicker over a slow dolly: 0.5 % of the distance to the target per frame.
        let cameras: Vec<Camera> = (0..args.frames)
            .map(|f| dolly(&p.camera, 1.0 - 0.005 * f as f32))
            .collect();
        let flicker_refs: Vec<image::RgbaImage> = cameras
            .iter()
            .map(|c| {
                render(
                    &p,
                    c,
                    flicker_size,
                    FilterKind::Reference,
                    &reference_options,
                )
                .0
                .to_srgb8()
            })
            .collect();

        let _ = writeln!(
            out,
            "\n### {spec} ({}×{}, reference {}² rays per pixel)\n",
            size.0, size.1, args.reference_samples
        );
        let _ = writeln!(
            out,
            "| filter | ns/pixel | × bilinear | cells/pixel | PSNR dB | FLIP | flicker |"
        );
        let _ = writeln!(out, "|---|---|---|---|---|---|---|");
        for (i, kind) in kinds.iter().enumerate() {
            let fb = frames[i]
                .take()
                .expect("every filter rendered at least once");
            let img = fb.to_srgb8();
            let psnr = psnr_rgb8(&img, &reference).unwrap_or(f64::NAN);
            let flip = footprint_core::metrics::flip_rgb8(&img, &reference)
                .map(|f| f.mean)
                .unwrap_or(f64::NAN);
            let flick = if cameras.is_empty() {
                f64::NAN
            } else {
                let images: Vec<image::RgbaImage> = cameras
                    .iter()
                    .map(|c| render(&p, c, flicker_size, *kind, &options).0.to_srgb8())
                    .collect();
                flicker(&images, &flicker_refs)
            };
            let row = Row {
                scene: spec.clone(),
                filter: kind.name().to_owned(),
                ns_per_pixel: best[i] * 1e9 / (size.0 as f64 * size.1 as f64),
                ratio_to_bilinear: best[i] / bilinear_secs,
                cells_per_pixel: mean_cells(&fb),
                psnr_db: psnr,
                flip,
                flicker: flick,
            };
            let _ = writeln!(
                out,
                "| {} | {:.0} | {:.2} | {:.1} | {:.2} | {:.4} | {:.5} |",
                row.filter,
                row.ns_per_pixel,
                row.ratio_to_bilinear,
                row.cells_per_pixel,
                row.psnr_db,
                row.flip,
                row.flicker
            );
            rows.push(row);
        }
    }
    println!("{out}");
    if let Some(path) = &args.plot {
        let panels: Vec<crate::plot::Panel> = args
            .scenes
            .iter()
            .map(|scene| crate::plot::Panel {
                title: scene.trim_start_matches("builtin:").to_owned(),
                x_name: "TIME / BILINEAR".into(),
                y_name: "PSNR DB".into(),
                points: rows
                    .iter()
                    .filter(|r| &r.scene == scene)
                    .map(|r| crate::plot::Point {
                        x: r.ratio_to_bilinear,
                        y: r.psnr_db,
                        label: r.filter.clone(),
                    })
                    .collect(),
            })
            .collect();
        crate::plot::scatter(&panels)
            .save(path)
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    if let Some(path) = &args.csv {
        let mut csv = String::from(
            "scene,filter,ns_per_pixel,ratio_to_bilinear,cells_per_pixel,psnr_db,flip,flicker\n",
        );
        for r in &rows {
            let _ = writeln!(
                csv,
                "{},{},{:.1},{:.4},{:.2},{:.3},{:.5},{:.6}",
                r.scene,
                r.filter,
                r.ns_per_pixel,
                r.ratio_to_bilinear,
                r.cells_per_pixel,
                r.psnr_db,
                r.flip,
                r.flicker
            );
        }
        std::fs::write(path, csv).with_context(|| format!("cannot write {}", path.display()))?;
    }
    Ok(())
}
