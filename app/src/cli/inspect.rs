//! `footprint inspect`: everything about one pixel's texture lookup, as one JSON object.

use std::sync::Arc;

use anyhow::{Context, bail};
use footprint_core::bvh::Bvh;
use footprint_core::filter::FilterKind;
use footprint_core::filter::PyramidCache;
use footprint_core::inspect::inspect_pixel;
use footprint_core::render::RenderSettings;

use crate::cli::args::{Size, filter_parser, parse_size};

/// Arguments of `footprint inspect`.
#[derive(clap::Args, Debug)]
#[command(after_help = "\
Output: one JSON object with
  pixel       [x, y]
  hit         mesh (index and name), triangle, barycentric, uv (after KHR_texture_transform),
              t; null when the pixel's centre ray misses
  texture     index, name, width_px, height_px, finest_level (N), wrap_u, wrap_v; null for
              an untextured material
  footprint   kind (exact, differentials, point), uv and texels (corners top-left,
              top-right, bottom-right, bottom-left), area_uv, area_texels
  k           the final level the quadtree walk used
  fragments   of the pixel's own square (also with --pixel-filter gauss), per fragment: rect [u_min, v_min, u_max, v_max], area, weighted_rgba,
              cells_read, case, and trace (per in-range piece: the strips of whole cells per
              level and the partial level-k cells with their overlap areas); cut_rect, the
              fragment as cut, when the bilinear reconstruction widened it into rect;
              integrated_quad, the exact mode's quad as widened and integrated
  fragments_area, quad_area  Σ fragment area and the footprint quad's area (unit uv)
  filter      the --filter name
  rgba        the texture value (linear premultiplied) from --filter, bilinear and reference
  stats       the filter's k, fragments, cells_read and cells_by_level (pyramid cells read
              on each level, index = level; empty for filters that read the texture itself)
  gauss_parts with --pixel-filter gauss (quadtree, sat, closed-form): the kernel's nested
              squares, each half_width_px, weight, uv, area_uv, k, rgba and stats; the
              weighted rgba sum to the filter's
  aniso_probes with --filter aniso: centres_uv (each trilinear probe's centre, along the
              major axis), major_uv, lambda (the level of detail log2(Pmax / N)) and k (the
              level read)
  stf_sample  with --filter stf: uv (the point drawn from the kernel), k, texel (its
              position on level k after the bilinear jitter) and cell ([row, column] read)
Exit codes: 0 success, 2 unknown scene, bad argument or a pixel outside the image.")]
pub struct Args {
    /// The scene: builtin:checker (default), builtin:sweep, builtin:room, builtin:grazing, a
    /// .gltf/.glb file, or an image (its texture test scene; image:WRAP:PATH with a wrap).
    #[arg(default_value = "builtin:checker")]
    scene: String,
    /// --wrap: how an image's test scene wraps its texture.
    #[command(flatten)]
    image_wrap: crate::cli::args::ImageWrapArgs,
    /// The pixel to inspect, X,Y from the top-left (0-based).
    #[arg(long, value_name = "X,Y")]
    pixel: String,
    /// Texture filter.
    #[arg(long, default_value = "quadtree", value_parser = filter_parser())]
    filter: FilterKind,
    /// Image size in pixels, WIDTHxHEIGHT (as for render).
    #[arg(long, default_value = "1280x720", value_parser = parse_size)]
    size: Size,
    /// Which of the scene's cameras to use.
    #[arg(long, default_value_t = 0)]
    camera: usize,
    /// The footprint filters' options, as for `footprint render`.
    #[command(flatten)]
    filter_options: crate::cli::args::FilterArgs,
}

fn parse_pixel(text: &str, size: Size) -> anyhow::Result<(u32, u32)> {
    let (x, y) = text
        .split_once(',')
        .with_context(|| format!("--pixel {text:?} is not X,Y"))?;
    let coord = |v: &str| -> anyhow::Result<u32> {
        v.trim()
            .parse()
            .with_context(|| format!("--pixel {text:?}: {v:?} is not a whole number"))
    };
    let (x, y) = (coord(x)?, coord(y)?);
    if x >= size.width_px || y >= size.height_px {
        bail!(
            "--pixel {text:?} is outside the {}x{} image",
            size.width_px,
            size.height_px
        );
    }
    Ok((x, y))
}

/// Runs the subcommand: the inspection is core's ([`inspect_pixel`]); this only prints it.
pub fn run(args: &Args) -> anyhow::Result<()> {
    let (x, y) = parse_pixel(&args.pixel, args.size)?;
    let scene = Arc::new(super::load_scene(
        &args.image_wrap.scene_spec(&args.scene)?,
    )?);
    let bvh = Bvh::build(&scene);
    let Size {
        width_px,
        height_px,
    } = args.size;
    let Some(camera) = scene.camera(args.camera, width_px as f32 / height_px as f32) else {
        bail!(
            "scene {} has no camera {} (it has {}; cameras are numbered from 0)",
            args.scene,
            args.camera,
            scene.cameras.len().max(1)
        );
    };
    crate::cli::args::require_available(args.filter, "--filter")?;
    let settings = RenderSettings::new(width_px, height_px, camera);
    let cache = Arc::new(PyramidCache::default());
    let options = args.filter_options.options();
    let inspection = inspect_pixel(
        &scene,
        &bvh,
        &settings,
        args.filter,
        &options,
        &cache,
        [x, y],
    )
    .context("the pixel is outside the image")?;
    // Through a JSON value, whose object keys are sorted: the output's key order does not
    // depend on the struct's field order.
    let value = serde_json::to_value(&inspection)?;
    println!("{}", serde_json::to_string_pretty(&value)?);
    Ok(())
}
