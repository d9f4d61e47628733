//! `footprint compare`: how far one image is from another (PSNR and FLIP), with a
//! difference image.

use std::path::PathBuf;

use anyhow::{Context, bail};
use footprint_core::metrics::{difference_image, flip_rgb8, mse_rgb8, psnr_rgb8};
use serde_json::json;

/// Arguments of `footprint compare`.
#[derive(clap::Args, Debug)]
#[command(after_help = "\
Output: one JSON object with a, b (the files), width_px, height_px, mse (8-bit sRGB RGB units
squared), psnr_db (PSNR of A against B, peak 255; null when the images are identical) and
identical, and flip (mean LDR FLIP of A against B, 0 = indistinguishable; nv-flip at 67
pixels per degree).
Exit codes: 0 success, 2 unreadable image or different sizes.")]
pub struct Args {
    /// The image to judge.
    a: PathBuf,
    /// The image to compare it with (e.g. a reference render).
    b: PathBuf,
    /// Write |A − B| per channel (times --gain) as a PNG.
    #[arg(long, value_name = "OUT.png")]
    diff: Option<PathBuf>,
    /// Write the FLIP error map (magma colour map) as a PNG.
    #[arg(long, value_name = "OUT.png")]
    flip_map: Option<PathBuf>,
    /// Gain of the difference image.
    #[arg(long, default_value_t = 4.0)]
    gain: f32,
    /// Overwrite the difference image if it exists.
    #[arg(long)]
    force: bool,
}

fn load(path: &std::path::Path) -> anyhow::Result<image::RgbaImage> {
    Ok(image::open(path)
        .with_context(|| format!("cannot read image {}", path.display()))?
        .to_rgba8())
}

/// Runs the subcommand.
pub fn run(args: &Args) -> anyhow::Result<()> {
    let (a, b) = (load(&args.a)?, load(&args.b)?);
    if a.dimensions() != b.dimensions() {
        bail!(
            "{} is {}x{} but {} is {}x{}",
            args.a.display(),
            a.width(),
            a.height(),
            args.b.display(),
            b.width(),
            b.height()
        );
    }
    for path in args.diff.iter().chain(&args.flip_map) {
        if !args.force && path.exists() {
            bail!(
                "{} already exists (use --force to overwrite it)",
                path.display()
            );
        }
    }
    if let Some(path) = &args.diff {
        let d = difference_image(&a, &b, args.gain).context("images differ in size")?;
        d.save(path)
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    let mse = mse_rgb8(&a, &b).context("images differ in size")?;
    let psnr = psnr_rgb8(&a, &b).context("images differ in size")?;
    let flip = flip_rgb8(&a, &b).context("images differ in size")?;
    if let Some(path) = &args.flip_map {
        flip.error_map
            .save(path)
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    let out = json!({
        "a": args.a.display().to_string(),
        "b": args.b.display().to_string(),
        "width_px": a.width(),
        "height_px": a.height(),
        "mse": mse,
        "psnr_db": psnr.is_finite().then_some(psnr),
        "identical": mse == 0.0,
        "flip": flip.mean,
    });
    println!("{}", serde_json::to_string_pretty(&out)?);
    Ok(())
}
