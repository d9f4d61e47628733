//! `footprint view` (and a bare `footprint`): open the viewer.

use std::path::PathBuf;

use footprint_core::filter::FilterKind;

use super::args::{Size, filter_parser, parse_max_anisotropy_flag, parse_size};

/// Arguments of `footprint view`.
#[derive(clap::Args, Debug, Default)]
#[command(after_help = "\
Opens the interactive viewer (an image file as the scene opens its texture test scene, with
--wrap repeat|mirror|clamp; see `footprint render --help`): the scene renders progressively (passes at 1/8, 1/4, 1/2, then
full resolution, then jittered passes up to the sample budget), with filter A (default
quadtree) left and filter B (default bilinear) right of a draggable split line. Changing the
filter, k, kernel, fragments or reconstruction re-filters the kept G-buffer without tracing
again. Press F1 or ? in the window for every shortcut.

With --screenshot the window opens, waits for --after-passes passes (default: the whole
job), saves the whole window (UI included) as PNG and exits 0; stored settings are ignored
so the picture is reproducible. Exit status 2 when the scene cannot be loaded or the
screenshot cannot be taken.")]
pub struct Args {
    /// The scene: builtin:checker (default), builtin:sweep, builtin:room, builtin:grazing, a
    /// .gltf/.glb file, or an image (its texture test scene; image:WRAP:PATH with a wrap).
    pub scene: Option<String>,
    /// --wrap: how an image's test scene wraps its texture.
    #[command(flatten)]
    pub image_wrap: super::args::ImageWrapArgs,
    /// Filter A (the left side).
    #[arg(long, value_parser = filter_parser())]
    pub filter: Option<FilterKind>,
    /// The aniso filter's maximum anisotropy, 1, 2, 4, 8 or 16 (default: the stored
    /// setting, at first 16), as `footprint render --max-anisotropy` takes it.
    #[arg(long, value_name = "1|2|4|8|16", value_parser = parse_max_anisotropy_flag)]
    pub max_anisotropy: Option<u32>,
    /// A fixed render size WIDTHxHEIGHT (default: the size follows the viewport panel).
    #[arg(long, value_parser = parse_size)]
    pub size: Option<Size>,
    /// Save a screenshot of the whole window to this PNG, then exit.
    #[arg(long)]
    pub screenshot: Option<PathBuf>,
    /// With --screenshot: take it once this many passes have finished (e.g. 4: the three
    /// coarse passes and the full-resolution one).
    #[arg(long, requires = "screenshot", value_parser = clap::value_parser!(u32).range(1..=4096))]
    pub after_passes: Option<u32>,
    /// Open the pixel inspector on pixel X,Y of the render (0-based from the top-left).
    #[arg(long, value_name = "X,Y", value_parser = parse_pixel)]
    pub inspect: Option<[u32; 2]>,
    /// Run a timing script in the window (launch to first full image, 12 camera moves to
    /// their first and full image, 12 k switches re-filtered, UI frame times while tracing,
    /// an inspection, an overlay switch, the shimmer recording and 5 s of its playback) and
    /// write the figures to this JSON file, then exit.
    #[arg(long, value_name = "FILE.json", conflicts_with = "screenshot")]
    pub measure: Option<PathBuf>,
}

fn parse_pixel(text: &str) -> Result<[u32; 2], String> {
    let (x, y) = text
        .split_once(',')
        .ok_or_else(|| format!("pixel {text:?} is not X,Y"))?;
    let coord = |v: &str| {
        v.trim()
            .parse::<u32>()
            .map_err(|_| format!("pixel {text:?}: {v:?} is not a whole number"))
    };
    Ok([coord(x)?, coord(y)?])
}

/// Opens the viewer.
pub fn run(args: &Args) -> anyhow::Result<()> {
    if let Some(kind) = args.filter {
        crate::cli::args::require_available(kind, "--filter")?;
    }
    let scene = match &args.scene {
        Some(scene) => Some(args.image_wrap.scene_spec(scene)?),
        None if args.image_wrap.wrap.is_some() => {
            anyhow::bail!("--wrap applies to an image file given as the scene, and none is")
        }
        None => None,
    };
    if let Some(file) = scene.as_deref().and_then(footprint_core::scene::scene_file)
        && !file.is_file()
    {
        anyhow::bail!("cannot read scene {}: no such file", file.display());
    }
    crate::viewer::run_native(crate::viewer::ViewOptions {
        scene,
        filter: args.filter,
        max_anisotropy: args.max_anisotropy,
        size: args.size.map(|s| [s.width_px, s.height_px]),
        screenshot: args.screenshot.clone(),
        after_passes: args.after_passes.map(|n| n as usize),
        ignore_stored_settings: args.screenshot.is_some() || args.measure.is_some(),
        measure: args.measure.clone(),
        inspect: args.inspect,
        launched: Some(std::time::Instant::now()),
    })
}
