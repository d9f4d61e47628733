//! `footprint render`: trace a scene to an sRGB PNG, with optional JSON stats.

use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use footprint_core::bvh::Bvh;
use footprint_core::filter::FilterKind;
use footprint_core::metrics::{Aov, heat_map};
use footprint_core::render::{RenderSettings, Renderer, Shading};

use crate::cli::args::{
    FilterArgs, ImageWrapArgs, Size, filter_parser, gpu_adapter, parse_size, require_available,
};
/// The one atomic writer, shared with the viewer (see [`crate::files`]).
pub(crate) use crate::files::write_atomically;

fn parse_passes(s: &str) -> Result<u32, String> {
    match s.parse::<u32>() {
        Ok(n) if (1..=4096).contains(&n) => Ok(n),
        _ => Err(format!(
            "passes {s:?} must be a whole number from 1 to 4096"
        )),
    }
}

/// Arguments of `footprint render`.
#[derive(clap::Args, Debug)]
#[command(after_help = "\
The image is rendered progressively: coarse passes at 1/8, 1/4 and 1/2 resolution, then the
full-resolution pass through pixel centres, then (with --passes N > 1) N-1 jittered passes
averaged for geometric anti-aliasing. Shading is unlit base colour. The PNG is sRGB with
straight alpha, written atomically (temporary file, then rename).

Filters: nearest and bilinear look up level 0 at the hit; quadtree integrates the texture
exactly over the pixel's footprint (its four corner rays on the hit triangle's plane), cut
into fragments (--fragments) and walked down to level k (--k); sat does the same with a
summed-area table; trilinear and ewa (pbrt-v4's, max anisotropy 8) are the usual mipmap
filters on the same footprint; reference traces N x N stratified sub-pixel rays
(--reference-samples), each bilinear on level 0: the ground truth. closed-form is the exact
box integral over the footprint quad itself (no fragments, no k): analytic for checkerboard
textures (detected from their texels, e.g. the builtin:checker ground), by clipping against
every texel for small footprints on other textures, and otherwise the quadtree at k = N with
slabs:64 (not exact; the stats count these fallback pixels). It honours --reconstruction and
--pixel-filter and ignores --k and --fragments. gpu samples the footprint's centre and axes
with the real anisotropic sampler of the wgpu adapter found here (textureSampleGrad,
anisotropy clamp 16, on this program's own pyramid as the mip chain); the adapter is named in
the stats (gpu_adapter), the PNG (tEXt footprint:gpu_adapter) and the --values header. Where
there is no adapter (or FOOTPRINT_GPU_DISABLE is set) it is refused with the reason.

An image file as the scene (PNG, JPEG, WebP, TGA, OpenEXR, Radiance HDR; known by its
content, not its name) opens the texture test scene: the image on builtin:grazing's five
strips, rotated 0 to 60 degrees in their plane and seen at a grazing angle (one repeat is
4 m on its longer side, so texel density follows the image's size), and once, whole, on a
quad facing the camera above the horizon (camera 1, `facing`, looks straight at it). 8-bit
and 16-bit images are sRGB-decoded to linear light, float images (EXR, HDR) are taken as
linear. --wrap repeat|mirror|clamp picks the wrap mode (image:WRAP:PATH names the same
scene). The scene's name in the stats is the image's file name. A file that is neither
glTF nor such an image is refused with what it looks like (a ZIP archive, a GIF image, ...).

--values FILE.exr also writes one OpenEXR at render resolution, one 32-bit channel per value
(layers as channel-name prefixes): A.R A.G A.B A.A (the filter's colour, linear light,
premultiplied alpha), with --compare-to also B.R..B.A (that filter's colour) and diff.R..diff.A
(|A - B| per channel), k (the final pyramid level, NaN where no pyramid level was read: a
miss, or a filter of no level), fragments and cells (cells or texels read; unsigned
integers), uv.U uv.V (the base-colour uv of the centre ray's hit) and hit (1 on geometry, 0
on background). The header holds the settings as string attributes footprint:scene,
footprint:filter, footprint:filter_b, footprint:kernel, footprint:k, footprint:fragments,
footprint:reconstruction, footprint:max_anisotropy, footprint:samples,
footprint:reference_samples, footprint:camera, footprint:seed, footprint:shading and
footprint:version (and footprint:gpu_adapter with gpu).

Exit status: 0 on success, 2 on an unknown scene, a broken file or a bad argument.")]
pub struct Args {
    /// The scene: builtin:checker (default), builtin:sweep, builtin:room, builtin:grazing, a
    /// .gltf/.glb file, or an image (its texture test scene; image:WRAP:PATH with a wrap).
    #[arg(default_value = "builtin:checker")]
    scene: String,
    /// --wrap: how an image's test scene wraps its texture.
    #[command(flatten)]
    image_wrap: ImageWrapArgs,
    /// Texture filter.
    #[arg(long, default_value = "quadtree", value_parser = filter_parser())]
    filter: FilterKind,
    /// Image size in pixels, WIDTHxHEIGHT.
    #[arg(long, default_value = "1280x720", value_parser = parse_size)]
    size: Size,
    /// Which of the scene's cameras to use (0 = the first; a scene without cameras is framed
    /// from its bounds with camera 0).
    #[arg(long, default_value_t = 0)]
    camera: usize,
    /// Full-resolution samples per pixel: 1 = pixel centres only; more adds jittered passes.
    #[arg(long, default_value = "1", value_parser = parse_passes)]
    passes: u32,
    /// Output PNG file.
    #[arg(short = 'o', long = "output", default_value = "render.png")]
    output: PathBuf,
    /// Also write timing and size statistics as JSON to this file.
    #[arg(long)]
    stats: Option<PathBuf>,
    /// Also write the values per pixel (colours, |A - B|, k, fragments, cells, uv) as one
    /// multi-layer OpenEXR to this file (see below).
    #[arg(long, value_name = "FILE.exr")]
    values: Option<PathBuf>,
    /// Overwrite the output (and stats) files if they exist.
    #[arg(long)]
    force: bool,
    /// Lambert shading with the scene's directional light instead of unlit base colour.
    #[arg(long)]
    lambert: bool,
    /// Seed of the jitter sequence (same seed, same image).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// The footprint filters' options (--k, --fragments, --pixel-filter, --reconstruction,
    /// --max-anisotropy, --reference-samples), shared with `footprint inspect`.
    #[command(flatten)]
    pub(crate) filter_options: FilterArgs,
    /// Write a heat map of a per-pixel filter statistic instead of colour: k (the final
    /// level), fragments, cells (cells read, log scale) or cells:L (pyramid cells read on
    /// level L, log scale). Dark blue is the image's smallest value, yellow its largest;
    /// misses are black, and so is the k of a filter that reads no pyramid level (nearest,
    /// bilinear, reference: no k at all).
    #[arg(long, value_name = "k|fragments|cells|cells:L", value_parser = parse_aov)]
    aov: Option<Aov>,
    /// Also render the same view with this filter (typically reference) and report the
    /// image's PSNR (dB, 8-bit sRGB) and FLIP against it, on stderr and in the stats.
    #[arg(long, value_name = "FILTER", value_parser = filter_parser())]
    compare_to: Option<FilterKind>,
}

fn parse_aov(s: &str) -> Result<Aov, String> {
    Aov::parse(s).map_err(|e| e.to_string())
}

/// The stats file's content.
#[derive(serde::Serialize)]
struct Stats {
    scene: String,
    filter: &'static str,
    width_px: u32,
    height_px: u32,
    camera: usize,
    triangles: usize,
    meshes: usize,
    textures: usize,
    threads: usize,
    scene_load_secs: f64,
    bvh_build_secs: f64,
    render_secs: f64,
    rays: u64,
    rays_per_sec: f64,
    passes: Vec<PassLine>,
    /// The --k choice (quadtree and sat).
    k: String,
    /// The --fragments choice (quadtree and sat).
    fragments: String,
    /// The --reconstruction choice (quadtree and sat).
    reconstruction: &'static str,
    /// The --pixel-filter choice.
    pixel_filter: &'static str,
    /// The --max-anisotropy choice (aniso).
    max_anisotropy: u32,
    /// Mean over pixels that hit geometry of the filter's cells (texels) read.
    mean_cells_read: f64,
    /// Mean over pixels that hit geometry of the final level k.
    mean_k: f64,
    /// Mean over pixels that hit geometry of the number of fragments.
    mean_fragments: f64,
    /// Mean over pixels that hit geometry of the pyramid cells read on each level (index =
    /// level, 0 the 1 × 1 root); all zero for filters that read the texture itself.
    mean_cells_read_by_level: Vec<f64>,
    /// With --filter closed-form: the pixels that hit geometry and fell back to the quadtree
    /// (footprint too large for exact clipping on a texture that is not a checkerboard).
    #[serde(skip_serializing_if = "Option::is_none")]
    closed_form_fallback_pixels: Option<u64>,
    /// With --compare-to: the filter compared against, and PSNR (null when identical) and
    /// FLIP of the colour image against its render.
    #[serde(skip_serializing_if = "Option::is_none")]
    compare: Option<CompareLine>,
    /// With `gpu` as --filter or --compare-to: the wgpu adapter that sampled it.
    #[serde(skip_serializing_if = "Option::is_none")]
    gpu_adapter: Option<String>,
    /// With `gpu`: the uploaded pyramid's texel format (`rgba32float` or `rgba16float`).
    #[serde(skip_serializing_if = "Option::is_none")]
    gpu_format: Option<&'static str>,
}

#[derive(serde::Serialize)]
struct CompareLine {
    filter: &'static str,
    psnr_db: Option<f64>,
    flip: f64,
}

#[derive(serde::Serialize)]
struct PassLine {
    block_px: u32,
    sample_index: u32,
    elapsed_secs: f64,
    rays: u64,
    rays_per_sec: f64,
}

/// Runs the subcommand.
pub fn run(args: &Args) -> anyhow::Result<()> {
    // Refuse early, before minutes of rendering, when the result could not be written.
    for path in std::iter::once(&args.output)
        .chain(args.stats.as_ref())
        .chain(args.values.as_ref())
    {
        if !args.force && path.exists() {
            bail!(
                "{} already exists (use --force to overwrite it)",
                path.display()
            );
        }
    }
    require_available(args.filter, "--filter")?;
    if let Some(kind) = args.compare_to {
        require_available(kind, "--compare-to")?;
    }
    let adapter = gpu_adapter(&kinds(args));
    let load_start = Instant::now();
    let scene = super::load_scene(&args.image_wrap.scene_spec(&args.scene)?)?;
    let scene_load_secs = load_start.elapsed().as_secs_f64();
    let scene = Arc::new(scene);
    let bvh = Arc::new(Bvh::build(&scene));

    let Size {
        width_px,
        height_px,
    } = args.size;
    let aspect = width_px as f32 / height_px as f32;
    let Some(camera) = scene.camera(args.camera, aspect) else {
        bail!(
            "scene {} has no camera {} (it has {}; cameras are numbered from 0)",
            args.scene,
            args.camera,
            scene.cameras.len().max(1)
        );
    };
    let mut settings = RenderSettings::new(width_px, height_px, camera);
    settings.samples_per_pixel = args.passes;
    settings.seed = args.seed;
    settings.shading = if args.lambert {
        Shading::Lambert
    } else {
        Shading::Unlit
    };

    let renderer = Renderer::new(Arc::clone(&scene), Arc::clone(&bvh));
    let options = args.filter_options.options();
    renderer.start(settings.clone(), args.filter.build_with(&options));
    let report = wait_with_progress(&renderer);
    if let Some(error) = &report.error {
        // A panic inside a render worker: caught per tile, reported once, no image written.
        bail!("rendering {}: {error}", args.scene);
    }
    if !report.finished {
        bail!("rendering {} was cancelled", args.scene);
    }
    let (image, means) = renderer.with_framebuffer(|fb| {
        let image = match args.aov {
            Some(aov) => {
                let (img, range) = heat_map(fb, aov);
                match range {
                    Some((lo, hi)) => eprintln!(
                        "footprint: heat map of {}: {lo} (dark blue) to {hi} (yellow)",
                        aov.name()
                    ),
                    None => eprintln!(
                        "footprint: heat map of {}: no pixel has a value, all black (a filter \
                         that reads no pyramid level has no k)",
                        aov.name()
                    ),
                }
                img
            }
            None => fb.to_srgb8(),
        };
        (image, stat_means(fb))
    });
    // The closed form reports no fragments; a pixel with fragments took the fallback.
    let fallback_pixels = (args.filter == FilterKind::ClosedForm).then(|| {
        renderer.with_framebuffer(|fb| {
            fb.pixel_hits_and_stats()
                .filter(|(h, s)| h.is_hit() && s.fragments > 0)
                .count() as u64
        })
    });
    if let Some(n) = fallback_pixels
        && n > 0
    {
        eprintln!(
            "footprint: closed-form: {n} pixels fell back to the quadtree (k = N, slabs:64; not exact)"
        );
    }
    match &adapter {
        // A `gpu` render names its adapter in the PNG (tEXt footprint:gpu_adapter); the
        // other renders' files are written as they always were.
        Some(name) => {
            if !args.force && args.output.exists() {
                bail!(
                    "{} already exists (use --force to overwrite it)",
                    args.output.display()
                );
            }
            crate::viewer::export::write_png(
                &args.output,
                &image,
                &[("footprint:gpu_adapter".to_owned(), name.clone())],
            )?
        }
        None => write_atomically(&args.output, args.force, |file| {
            image::DynamicImage::ImageRgba8(image)
                .write_to(file, image::ImageFormat::Png)
                .map_err(anyhow::Error::from)
        })?,
    }

    // The compared render, kept for the values file's B and diff layers.
    let mut compared = None;
    let compare = match args.compare_to {
        Some(kind) => {
            let (other, _) = footprint_core::render::render_blocking(
                Arc::clone(&scene),
                Arc::clone(&bvh),
                settings,
                kind.build_with(&options),
            );
            let (a, b) = (
                renderer.with_framebuffer(|fb| fb.to_srgb8()),
                other.to_srgb8(),
            );
            let psnr = footprint_core::metrics::psnr_rgb8(&a, &b).context("same size")?;
            let flip = footprint_core::metrics::flip_rgb8(&a, &b).context("same size")?;
            eprintln!(
                "footprint: against {}: PSNR {psnr:.2} dB, FLIP {:.4}",
                kind.name(),
                flip.mean
            );
            compared = Some(other);
            Some(CompareLine {
                filter: kind.name(),
                psnr_db: psnr.is_finite().then_some(psnr),
                flip: flip.mean,
            })
        }
        None => None,
    };

    let rays = report.rays();
    let stats = Stats {
        // The scene's own name: the argument for built-ins and glTF files, the file name for
        // an image's test scene.
        scene: scene.name.clone(),
        filter: args.filter.name(),
        width_px,
        height_px,
        camera: args.camera,
        triangles: bvh.triangle_count(),
        meshes: scene.meshes.len(),
        textures: scene.textures.len(),
        threads: rayon::current_num_threads(),
        scene_load_secs,
        bvh_build_secs: bvh.build_secs(),
        render_secs: report.elapsed_secs,
        rays,
        rays_per_sec: rays as f64 / report.elapsed_secs.max(1e-9),
        k: args.filter_options.integration.k.name(),
        fragments: args.filter_options.integration.fragments.name(),
        reconstruction: args.filter_options.integration.reconstruction.name(),
        pixel_filter: args.filter_options.pixel_filter.name(),
        max_anisotropy: args.filter_options.integration.max_anisotropy,
        mean_cells_read: means.cells_read,
        mean_k: means.k,
        mean_fragments: means.fragments,
        mean_cells_read_by_level: means.cells_by_level,
        closed_form_fallback_pixels: fallback_pixels,
        compare,
        gpu_format: adapter
            .as_ref()
            .and_then(|_| footprint_core::filter::gpu::gpu_device().ok())
            .map(|d| d.format_name()),
        gpu_adapter: adapter.clone(),
        passes: report
            .passes
            .iter()
            .map(|p| PassLine {
                block_px: p.pass.block_px,
                sample_index: p.pass.sample_index,
                elapsed_secs: p.elapsed_secs,
                rays: p.rays,
                rays_per_sec: p.rays as f64 / p.elapsed_secs.max(1e-9),
            })
            .collect(),
    };
    if let Some(path) = &args.stats {
        let json = serde_json::to_vec_pretty(&stats)?;
        write_atomically(path, args.force, |file| {
            file.write_all(&json)?;
            file.write_all(b"\n")?;
            Ok(())
        })?;
    }
    if let Some(path) = &args.values {
        renderer.with_framebuffer(|fb| write_values(path, args, &scene, fb, compared.as_ref()))?;
    }
    eprintln!(
        "footprint: wrote {} ({width_px}x{height_px}, {} triangles, {:.3} s, {:.2} M rays/s)",
        args.output.display(),
        stats.triangles,
        report.elapsed_secs,
        stats.rays_per_sec / 1e6
    );
    Ok(())
}

/// The filters a render runs: --filter and --compare-to.
fn kinds(args: &Args) -> Vec<FilterKind> {
    std::iter::once(args.filter)
        .chain(args.compare_to)
        .collect()
}

/// Writes `--values`: the OpenEXR of filter A's framebuffer `a` (and of the `--compare-to`
/// render as B, with |A - B|), the settings in its header.
fn write_values(
    path: &Path,
    args: &Args,
    scene: &footprint_core::scene::Scene,
    a: &footprint_core::render::Framebuffer,
    compared: Option<&footprint_core::render::Framebuffer>,
) -> anyhow::Result<()> {
    use footprint_core::values::{ValueLayers, write_values_exr};
    let options = &args.filter_options;
    let mut attributes = vec![
        ("footprint:scene", scene.name.clone()),
        ("footprint:filter", args.filter.name().to_owned()),
        ("footprint:kernel", options.pixel_filter.name().to_owned()),
        ("footprint:k", options.integration.k.name()),
        ("footprint:fragments", options.integration.fragments.name()),
        (
            "footprint:reconstruction",
            options.integration.reconstruction.name().to_owned(),
        ),
        (
            "footprint:max_anisotropy",
            options.integration.max_anisotropy.to_string(),
        ),
        ("footprint:samples", args.passes.to_string()),
        (
            "footprint:reference_samples",
            options.reference_samples.to_string(),
        ),
        ("footprint:camera", args.camera.to_string()),
        ("footprint:seed", args.seed.to_string()),
        (
            "footprint:shading",
            if args.lambert { "lambert" } else { "unlit" }.to_owned(),
        ),
        (
            "footprint:version",
            format!("footprint {}", env!("CARGO_PKG_VERSION")),
        ),
    ];
    if let Some(kind) = args.compare_to {
        attributes.push(("footprint:filter_b", kind.name().to_owned()));
        attributes.push(("footprint:diff", format!("|A - B|, B = {}", kind.name())));
    }
    if let Some(name) = gpu_adapter(&kinds(args)) {
        attributes.push(("footprint:gpu_adapter", name));
    }
    let attributes: Vec<(String, String)> = attributes
        .into_iter()
        .map(|(k, v)| (k.to_owned(), v))
        .collect();
    let layers = ValueLayers {
        a,
        b: compared,
        reference: compared,
    };
    write_atomically(path, args.force, |file| {
        write_values_exr(file, &layers, &attributes).map_err(anyhow::Error::from)
    })
}

/// Means of cells read, k and fragments over the pixels that hit geometry.
/// Means over the pixels that hit geometry.
struct StatMeans {
    cells_read: f64,
    k: f64,
    fragments: f64,
    cells_by_level: Vec<f64>,
}

fn stat_means(fb: &footprint_core::render::Framebuffer) -> StatMeans {
    let m = footprint_core::metrics::frame_stat_means(fb);
    StatMeans {
        cells_read: m.cells_read,
        k: m.k,
        fragments: m.fragments,
        cells_by_level: m.cells_by_level,
    }
}

/// Polls the renderer until the job ends, drawing a progress line on stderr once the render
/// has taken longer than half a second (short renders stay silent). On a terminal the line is
/// redrawn in place; otherwise one line per pass is printed.
fn wait_with_progress(renderer: &Renderer) -> footprint_core::render::JobReport {
    let start = Instant::now();
    let tty = std::io::stderr().is_terminal();
    let mut last_pass = usize::MAX;
    let mut shown = false;
    loop {
        let p = renderer.progress();
        if p.finished || p.cancelled {
            break;
        }
        if start.elapsed() > Duration::from_millis(500) {
            let width = 30;
            let filled = (p.fraction_done * width as f32) as usize;
            let line = format!(
                "render: pass {}/{} (block {} px) [{}{}] {:3.0}%",
                p.pass_index + 1,
                p.pass_count,
                p.block_px,
                "#".repeat(filled.min(width)),
                " ".repeat(width - filled.min(width)),
                p.fraction_done * 100.0
            );
            if tty {
                eprint!("\r{line}");
                shown = true;
            } else if p.pass_index != last_pass {
                eprintln!("{line}");
            }
            last_pass = p.pass_index;
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    if shown {
        eprintln!();
    }
    renderer.wait()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn passes_outside_1_to_4096_are_refused() {
        assert_eq!(parse_passes("1"), Ok(1));
        assert_eq!(parse_passes("4096"), Ok(4096));
        assert!(parse_passes("0").is_err());
        assert!(parse_passes("4097").is_err());
        assert!(parse_passes("two").is_err());
    }
}
