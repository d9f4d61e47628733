//! `footprint bench`: every filter on every scene, measured side by side in one run.
//!
//! Per scene and filter: ns per pixel of one full-resolution pass (the minimum over
//! `--repeats` interleaved rounds, so the machine's noise hits all filters alike, and the
//! ratio to bilinear from the same round), cells or texels read per pixel (machine
//! independent), PSNR and FLIP against both reference renders (box-weighted and
//! Gaussian-weighted sub-pixel rays: each pixel kernel has its own ground truth), and temporal
//! stability: over a slow dolly of `--frames` frames, flicker = mean over pixels of the
//! standard deviation over time of (image − reference), in 8-bit sRGB units scaled to [0, 1],
//! against each reference.

use std::fmt::Write as _;
use std::path::PathBuf;
use std::sync::Arc;

use anyhow::{Context, bail};
use footprint_core::bvh::Bvh;
use footprint_core::camera::Camera;
use footprint_core::filter::FilterKind;
use footprint_core::filter::{FilterOptions, PixelFilter};
use footprint_core::metrics::{flip_rgb8, psnr_rgb8};
use footprint_core::render::{Framebuffer, RenderSettings, Renderer};

use crate::cli::args::{Size, parse_max_anisotropy_flag, parse_size_flag};

/// Arguments of `footprint bench`.
#[derive(clap::Args, Debug)]
#[command(after_help = "\
Filters are the names of --filter in `footprint render`, plus quadtree-gauss, sat-gauss and
closed-form-gauss (the same filter with the Gaussian pixel kernel, --pixel-filter gauss).
closed-form is exact for checkerboards and for small footprints on other textures; elsewhere
it falls back to the quadtree at k = N, and a line under the table counts those pixels.
Prints a markdown table per scene: filter, ns/pixel, ratio to bilinear, cells read per pixel,
PSNR (dB) and FLIP against the box reference and against the Gaussian reference, and flicker
over a slow dolly against each. With --csv, the same rows as CSV with the header
  scene,filter,ns_per_pixel,ratio_to_bilinear,cells_per_pixel,psnr_box_db,flip_box,psnr_gauss_db,flip_gauss,flicker_box,flicker_gauss
With stf among the filters, a line under each table gives stf at equal time: the quadtree
and stf each re-filter the same G-buffer (--repeats rounds, the minimum; the filters alone,
no tracing), the ratio of their times is the number of stf samples per pixel that cost one
quadtree evaluation, and stf rendered with that many samples per pixel (at most 1024) is
scored against both references, beside the quadtree at one. With --json, the rows and these
figures as {\"rows\": [...], \"stf_equal_time\": [{scene, quadtree_filter_ns_per_pixel,
stf_filter_ns_per_pixel, stf_samples_per_pixel, rendered_samples_per_pixel, stf_psnr_box_db,
stf_psnr_gauss_db, quadtree_psnr_box_db}]}.
Exit codes: 0 success, 2 bad argument or unloadable scene.")]
pub struct Args {
    /// Scenes, comma-separated (built-in names or glTF files).
    #[arg(
        long,
        default_value = "builtin:checker,builtin:sweep,builtin:room,builtin:grazing",
        value_delimiter = ','
    )]
    scenes: Vec<String>,
    /// Filters to measure, comma-separated.
    #[arg(
        long,
        default_value = "nearest,bilinear,trilinear,ewa,sat,quadtree,quadtree-gauss,closed-form",
        value_delimiter = ','
    )]
    filters: Vec<String>,
    /// Image size for timing and PSNR, WIDTHxHEIGHT.
    #[arg(long, default_value = "1280x720")]
    size: String,
    /// Sub-pixel samples per axis of the box reference render.
    #[arg(long, default_value_t = 16)]
    reference_samples: u32,
    /// Samples per axis of the Gaussian reference, over its 3 × 3-pixel support.
    #[arg(long, default_value_t = 24)]
    gauss_reference_samples: u32,
    /// Interleaved timing rounds; each filter's time is its minimum.
    #[arg(long, default_value_t = 3)]
    repeats: u32,
    /// Frames of the dolly for the flicker measurement (0 skips it).
    #[arg(long, default_value_t = 8)]
    frames: u32,
    /// Image size of the flicker frames (each needs its own reference render).
    #[arg(long, default_value = "320x180")]
    flicker_size: String,
    /// The aniso filter's maximum anisotropy (1, 2, 4, 8 or 16), as `render
    /// --max-anisotropy` takes it.
    #[arg(long, default_value = "16", value_name = "1|2|4|8|16", value_parser = parse_max_anisotropy_flag)]
    max_anisotropy: u32,
    /// Also write the rows as CSV to this file (overwritten).
    #[arg(long, value_name = "FILE")]
    csv: Option<PathBuf>,
    /// Also write the rows and, with stf among the filters, its equal-time figures as JSON
    /// to this file (overwritten).
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,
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
    psnr_box_db: f64,
    flip_box: f64,
    psnr_gauss_db: f64,
    flip_gauss: f64,
    flicker_box: f64,
    flicker_gauss: f64,
}

struct Prepared {
    renderer: Renderer,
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
    render_samples(p, camera, size, kind, options, 1)
}

/// [`render`] with `samples_per_pixel` full-resolution samples (the centre pass and the
/// jittered ones, averaged).
fn render_samples(
    p: &Prepared,
    camera: &Camera,
    size: (u32, u32),
    kind: FilterKind,
    options: &FilterOptions,
    samples_per_pixel: u32,
) -> (Framebuffer, f64) {
    // One renderer per scene, as in the viewer: a frame reuses the buffers of the one before
    // instead of paying fresh pages for them, and forgetting the G-buffer makes every frame a
    // full trace (with a G-buffer of the same camera and size it would only re-filter).
    p.renderer.forget_gbuffer();
    let mut s = settings(camera, size);
    s.samples_per_pixel = samples_per_pixel;
    p.renderer.start(s, kind.build_with(options));
    let report = p.renderer.wait();
    let fb = p.renderer.with_framebuffer(Clone::clone);
    (fb, report.elapsed_secs)
}

/// Seconds of one pass of `kind` re-filtered from the renderer's G-buffer of `camera` at
/// `size` (which the caller has traced): the filter's own cost, without the trace. `None`
/// when the job traced after all.
fn refilter_secs(
    p: &Prepared,
    camera: &Camera,
    size: (u32, u32),
    kind: FilterKind,
    options: &FilterOptions,
) -> Option<f64> {
    p.renderer
        .start(settings(camera, size), kind.build_with(options));
    let report = p.renderer.wait();
    report.refiltered.then_some(report.elapsed_secs)
}

/// The most stf samples per pixel the equal-time figure renders (the count itself is
/// reported whatever it is).
const EQUAL_TIME_MAX_SAMPLES: u32 = 1024;

/// stf at equal time on one scene: how many of its one-cell samples cost what one quadtree
/// evaluation costs, both timed as re-filtering passes from one G-buffer in the same run
/// (the filters alone, no tracing), and the quality stf reaches with that many samples per
/// pixel.
#[derive(Clone, Debug, serde::Serialize)]
struct EqualTime {
    scene: String,
    /// The quadtree's re-filtering pass, ns per pixel (the minimum over the rounds).
    quadtree_filter_ns_per_pixel: f64,
    /// stf's (one sample), likewise.
    stf_filter_ns_per_pixel: f64,
    /// quadtree / stf, the samples per pixel of equal cost, rounded, at least 1.
    stf_samples_per_pixel: u32,
    /// The samples per pixel rendered for the scores (the count, at most
    /// [`EQUAL_TIME_MAX_SAMPLES`]).
    rendered_samples_per_pixel: u32,
    /// stf's PSNR against the box reference with that many samples per pixel.
    stf_psnr_box_db: f64,
    /// Against the Gaussian reference.
    stf_psnr_gauss_db: f64,
    /// The quadtree's own (one sample per pixel), from the same references.
    quadtree_psnr_box_db: f64,
}

fn mean_cells(fb: &Framebuffer) -> f64 {
    let hits: Vec<f64> = fb
        .pixel_hits_and_stats()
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
    footprint_core::metrics::flicker_map(images, references).map_or(f64::NAN, |(mean, _)| mean)
}

/// A measured configuration: a filter and its pixel kernel.
struct Variant {
    label: String,
    kind: FilterKind,
    options: FilterOptions,
}

impl Variant {
    /// Whether this is the baseline every time is divided by: the registry's bilinear filter
    /// with the box kernel (asked of `FilterKind`, not read from the label).
    fn is_bilinear(&self) -> bool {
        self.kind == FilterKind::Bilinear && self.options.pixel_filter == PixelFilter::Box
    }
}

fn variant(name: &str, max_anisotropy: u32) -> anyhow::Result<Variant> {
    let (base, pixel_filter) = match name.strip_suffix("-gauss") {
        Some(base) => (base, PixelFilter::Gauss),
        None => (name, PixelFilter::Box),
    };
    let kind = FilterKind::from_name(base).with_context(|| {
        let all: Vec<&str> = FilterKind::ALL.iter().map(|k| k.name()).collect();
        format!(
            "--filters: unknown filter {name:?} (known: {}, and quadtree-gauss, sat-gauss, closed-form-gauss)",
            all.join(", ")
        )
    })?;
    crate::cli::args::require_available(kind, "--filters")?;
    if pixel_filter == PixelFilter::Gauss && !kind.integrates_box() {
        bail!(
            "--filters: {name:?}: the Gaussian pixel kernel exists for quadtree, sat and closed-form only"
        );
    }
    Ok(Variant {
        label: name.to_owned(),
        kind,
        options: FilterOptions {
            pixel_filter,
            max_anisotropy,
            ..FilterOptions::default()
        },
    })
}

/// stf's equal-time figure on the scene `p` (see [`EqualTime`]): `repeats` interleaved
/// rounds of the quadtree and stf re-filtering the G-buffer the caller's last render of
/// `p.camera` at `size` left, then stf rendered with the equal-cost count of samples and
/// scored against `refs` (box, Gaussian), beside the quadtree at one sample.
fn equal_time(
    p: &Prepared,
    scene: &str,
    size: (u32, u32),
    stf_options: &FilterOptions,
    repeats: u32,
    refs: &[image::RgbaImage; 2],
) -> anyhow::Result<EqualTime> {
    let quadtree_options = FilterOptions::default();
    let pixels = size.0 as f64 * size.1 as f64;
    let (mut quadtree_secs, mut stf_secs) = (f64::INFINITY, f64::INFINITY);
    // A first re-filter with bilinear: a job whose filter matches the finished image keeps
    // it without rendering, so neither timed filter may follow itself.
    refilter_secs(p, &p.camera, size, FilterKind::Bilinear, &quadtree_options)
        .context("bench: the equal-time passes did not re-filter the G-buffer")?;
    for round in 0..repeats.max(1) {
        eprintln!("bench: {scene}: stf at equal time (round {})", round + 1);
        let timed = [
            (FilterKind::Quadtree, &quadtree_options, &mut quadtree_secs),
            (FilterKind::Stf, stf_options, &mut stf_secs),
        ];
        for (kind, options, best) in timed {
            let secs = refilter_secs(p, &p.camera, size, kind, options)
                .context("bench: the equal-time passes did not re-filter the G-buffer")?;
            *best = best.min(secs);
        }
    }
    let ratio = quadtree_secs / stf_secs.max(1e-12);
    let samples = if ratio.is_finite() {
        ratio.round().clamp(1.0, u32::MAX as f64) as u32
    } else {
        1
    };
    let rendered = samples.min(EQUAL_TIME_MAX_SAMPLES);
    eprintln!("bench: {scene}: stf with {rendered} samples per pixel…");
    let stf_img = render_samples(p, &p.camera, size, FilterKind::Stf, stf_options, rendered)
        .0
        .to_srgb8();
    let quadtree_img = render(p, &p.camera, size, FilterKind::Quadtree, &quadtree_options)
        .0
        .to_srgb8();
    Ok(EqualTime {
        scene: scene.to_owned(),
        quadtree_filter_ns_per_pixel: quadtree_secs * 1e9 / pixels,
        stf_filter_ns_per_pixel: stf_secs * 1e9 / pixels,
        stf_samples_per_pixel: samples,
        rendered_samples_per_pixel: rendered,
        stf_psnr_box_db: scores(&stf_img, &refs[0]).0,
        stf_psnr_gauss_db: scores(&stf_img, &refs[1]).0,
        quadtree_psnr_box_db: scores(&quadtree_img, &refs[0]).0,
    })
}

/// PSNR and FLIP of `img` against `reference`.
fn scores(img: &image::RgbaImage, reference: &image::RgbaImage) -> (f64, f64) {
    let psnr = psnr_rgb8(img, reference).unwrap_or(f64::NAN);
    let flip = flip_rgb8(img, reference)
        .map(|f| f.mean)
        .unwrap_or(f64::NAN);
    (psnr, flip)
}

/// Runs the subcommand.
pub fn run(args: &Args) -> anyhow::Result<()> {
    let pair = |s: Size| (s.width_px, s.height_px);
    let size = pair(parse_size_flag(&args.size, "--size")?);
    let flicker_size = pair(parse_size_flag(&args.flicker_size, "--flicker-size")?);
    let mut variants = args
        .filters
        .iter()
        .map(|name| variant(name, args.max_anisotropy))
        .collect::<anyhow::Result<Vec<_>>>()?;
    if !variants.iter().any(Variant::is_bilinear) {
        variants.insert(
            0,
            variant(FilterKind::Bilinear.name(), args.max_anisotropy)?,
        );
    }
    let references = [
        FilterOptions {
            reference_samples_per_axis: args.reference_samples.max(1),
            ..FilterOptions::default()
        },
        FilterOptions {
            reference_samples_per_axis: args.gauss_reference_samples.max(1),
            pixel_filter: PixelFilter::Gauss,
            ..FilterOptions::default()
        },
    ];
    let mut rows = Vec::new();
    let mut equal_times = Vec::new();
    let mut out = String::new();
    for spec in &args.scenes {
        let scene = Arc::new(super::load_scene(spec)?);
        let bvh = Arc::new(Bvh::build(&scene));
        let camera = scene
            .camera(0, size.0 as f32 / size.1 as f32)
            .with_context(|| format!("scene {spec} has no camera"))?;
        let p = Prepared {
            renderer: Renderer::new(scene, bvh),
            camera,
        };
        eprintln!("bench: {spec}: box and Gaussian references…");
        let refs = references.map(|o| {
            render(&p, &p.camera, size, FilterKind::Reference, &o)
                .0
                .to_srgb8()
        });

        // Timing rounds, interleaved over the filters.
        let mut best = vec![f64::INFINITY; variants.len()];
        let mut frames = vec![None; variants.len()];
        for round in 0..args.repeats.max(1) {
            for (i, v) in variants.iter().enumerate() {
                eprintln!("bench: {spec}: {} (round {})", v.label, round + 1);
                let (fb, secs) = render(&p, &p.camera, size, v.kind, &v.options);
                best[i] = best[i].min(secs);
                frames[i] = Some(fb);
            }
        }
        let bilinear_secs = best[variants.iter().position(Variant::is_bilinear).unwrap_or(0)];
        // The last timing round left the G-buffer of this camera and size.
        let stf = variants
            .iter()
            .find(|v| v.kind == FilterKind::Stf && v.options.pixel_filter == PixelFilter::Box);
        let equal_time = match stf {
            Some(v) => Some(equal_time(&p, spec, size, &v.options, args.repeats, &refs)?),
            None => None,
        };

        // Flicker over a slow dolly: 0.5 % of the distance to the target per frame.
        let cameras: Vec<Camera> =
            footprint_core::metrics::shimmer_path(&p.camera, args.frames as usize);
        let flicker_refs: Vec<[image::RgbaImage; 2]> = cameras
            .iter()
            .map(|c| {
                references.map(|o| {
                    render(&p, c, flicker_size, FilterKind::Reference, &o)
                        .0
                        .to_srgb8()
                })
            })
            .collect();

        let _ = writeln!(
            out,
            "\n### {spec} ({}×{}; references: box {}², Gaussian {}² rays per pixel; flicker: {} frames at {}×{})\n",
            size.0,
            size.1,
            args.reference_samples,
            args.gauss_reference_samples,
            args.frames,
            flicker_size.0,
            flicker_size.1
        );
        let _ = writeln!(
            out,
            "| filter | ns/pixel | × bilinear | cells/pixel | PSNR box | FLIP box | PSNR gauss | FLIP gauss | flicker box | flicker gauss |"
        );
        let _ = writeln!(out, "|---|---|---|---|---|---|---|---|---|---|");
        let mut notes = String::new();
        for (i, v) in variants.iter().enumerate() {
            let fb = frames[i]
                .take()
                .expect("every filter rendered at least once");
            if let Some(adapter) = crate::cli::args::gpu_adapter(&[v.kind]) {
                let _ = writeln!(notes, "\n{}: sampled by {adapter}.", v.label);
            }
            if v.kind == FilterKind::ClosedForm {
                // The closed form reports no fragments; a pixel with fragments fell back.
                let (hit, fell_back) =
                    fb.pixel_hits_and_stats()
                        .fold((0u64, 0u64), |(h, f), (hit, s)| {
                            let is_hit = hit.is_hit() as u64;
                            (h + is_hit, f + is_hit * (s.fragments > 0) as u64)
                        });
                let _ = writeln!(
                    notes,
                    "\n{}: {fell_back} of {hit} pixels ({:.3} %) fell back to the quadtree (k = N, slabs:64; not exact).",
                    v.label,
                    100.0 * fell_back as f64 / hit.max(1) as f64
                );
            }
            let img = fb.to_srgb8();
            let (psnr_box_db, flip_box) = scores(&img, &refs[0]);
            let (psnr_gauss_db, flip_gauss) = scores(&img, &refs[1]);
            let (flicker_box, flicker_gauss) = if cameras.is_empty() {
                (f64::NAN, f64::NAN)
            } else {
                let images: Vec<image::RgbaImage> = cameras
                    .iter()
                    .map(|c| render(&p, c, flicker_size, v.kind, &v.options).0.to_srgb8())
                    .collect();
                let box_refs: Vec<image::RgbaImage> =
                    flicker_refs.iter().map(|r| r[0].clone()).collect();
                let gauss_refs: Vec<image::RgbaImage> =
                    flicker_refs.iter().map(|r| r[1].clone()).collect();
                (flicker(&images, &box_refs), flicker(&images, &gauss_refs))
            };
            let row = Row {
                scene: spec.clone(),
                filter: v.label.clone(),
                ns_per_pixel: best[i] * 1e9 / (size.0 as f64 * size.1 as f64),
                ratio_to_bilinear: best[i] / bilinear_secs,
                cells_per_pixel: mean_cells(&fb),
                psnr_box_db,
                flip_box,
                psnr_gauss_db,
                flip_gauss,
                flicker_box,
                flicker_gauss,
            };
            // Flicker is not measured with --frames 0: a dash, not NaN, in the table (the CSV
            // keeps NaN, which spreadsheets and pandas read as missing).
            let flicker = |v: f64| {
                if v.is_nan() {
                    "–".to_owned()
                } else {
                    format!("{v:.5}")
                }
            };
            let _ = writeln!(
                out,
                "| {} | {:.0} | {:.2} | {:.1} | {:.2} | {:.4} | {:.2} | {:.4} | {} | {} |",
                row.filter,
                row.ns_per_pixel,
                row.ratio_to_bilinear,
                row.cells_per_pixel,
                row.psnr_box_db,
                row.flip_box,
                row.psnr_gauss_db,
                row.flip_gauss,
                flicker(row.flicker_box),
                flicker(row.flicker_gauss)
            );
            rows.push(row);
        }
        if let Some(e) = &equal_time {
            let _ = writeln!(
                notes,
                "\nstf at equal time: one quadtree evaluation costs {} stf sample{} ({:.1} against {:.1} ns per pixel, each re-filtered from the G-buffer, no tracing); stf with {} samples per pixel: PSNR box {:.2} dB, gauss {:.2} dB (quadtree at one: box {:.2} dB).",
                e.stf_samples_per_pixel,
                if e.stf_samples_per_pixel == 1 {
                    ""
                } else {
                    "s"
                },
                e.quadtree_filter_ns_per_pixel,
                e.stf_filter_ns_per_pixel,
                e.rendered_samples_per_pixel,
                e.stf_psnr_box_db,
                e.stf_psnr_gauss_db,
                e.quadtree_psnr_box_db
            );
            equal_times.push(e.clone());
        }
        out.push_str(&notes);
    }
    println!("{out}");
    if let Some(path) = &args.plot {
        let panels: Vec<crate::cli::plot::Panel> = args
            .scenes
            .iter()
            .map(|scene| crate::cli::plot::Panel {
                title: scene.trim_start_matches("builtin:").to_owned(),
                x_name: "TIME / BILINEAR".into(),
                y_name: "PSNR DB (BOX REF)".into(),
                points: rows
                    .iter()
                    .filter(|r| &r.scene == scene)
                    .map(|r| crate::cli::plot::Point {
                        x: r.ratio_to_bilinear,
                        y: r.psnr_box_db,
                        label: r.filter.clone(),
                    })
                    .collect(),
            })
            .collect();
        crate::cli::plot::scatter(&panels)
            .save(path)
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    if let Some(path) = &args.json {
        let json = serde_json::json!({ "rows": rows, "stf_equal_time": equal_times });
        let mut text = serde_json::to_string_pretty(&json)?;
        text.push('\n');
        std::fs::write(path, text).with_context(|| format!("cannot write {}", path.display()))?;
    }
    if let Some(path) = &args.csv {
        let mut csv = String::from(
            "scene,filter,ns_per_pixel,ratio_to_bilinear,cells_per_pixel,psnr_box_db,flip_box,psnr_gauss_db,flip_gauss,flicker_box,flicker_gauss\n",
        );
        for r in &rows {
            let _ = writeln!(
                csv,
                "{},{},{:.1},{:.4},{:.2},{:.3},{:.5},{:.3},{:.5},{:.6},{:.6}",
                r.scene,
                r.filter,
                r.ns_per_pixel,
                r.ratio_to_bilinear,
                r.cells_per_pixel,
                r.psnr_box_db,
                r.flip_box,
                r.psnr_gauss_db,
                r.flip_gauss,
                r.flicker_box,
                r.flicker_gauss
            );
        }
        std::fs::write(path, csv).with_context(|| format!("cannot write {}", path.display()))?;
    }
    Ok(())
}
