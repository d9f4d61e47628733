//! The parsers and flag definitions that several subcommands share, so that a flag with one
//! name takes the same values, has the same default and says the same in `--help` wherever
//! it appears.

use footprint_core::filter::FilterKind;
use footprint_core::filter::{FilterOptions, PixelFilter, Reconstruction, parse_max_anisotropy};
use footprint_core::footprint::fragments::FragmentMode;
use footprint_core::footprint::lod::LodChoice;
use footprint_core::texture::wrap::WrapMode;

/// Image size `WIDTHxHEIGHT` in pixels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Size {
    pub(crate) width_px: u32,
    pub(crate) height_px: u32,
}

/// The largest accepted side, so a typo cannot ask for a terabyte framebuffer.
const MAX_SIDE_PX: u32 = 16384;

/// Parses `WIDTHxHEIGHT` (or `WIDTHXHEIGHT`), each side 1 to [`MAX_SIDE_PX`]: the one size
/// rule of every subcommand.
pub(crate) fn parse_size(s: &str) -> Result<Size, String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("size {s:?} is not WIDTHxHEIGHT (e.g. 1280x720)"))?;
    let side = |v: &str| -> Result<u32, String> {
        let n: u32 = v
            .trim()
            .parse()
            .map_err(|_| format!("size {s:?}: {v:?} is not a whole number"))?;
        if n == 0 || n > MAX_SIDE_PX {
            return Err(format!(
                "size {s:?}: each side must be 1 to {MAX_SIDE_PX} pixels"
            ));
        }
        Ok(n)
    };
    Ok(Size {
        width_px: side(w)?,
        height_px: side(h)?,
    })
}

/// [`parse_size`] for a size flag read after clap (bench's, whose defaults depend on other
/// flags), with the flag named in the message.
pub(crate) fn parse_size_flag(text: &str, flag: &str) -> anyhow::Result<Size> {
    parse_size(text).map_err(|e| anyhow::anyhow!("{flag}: {e}"))
}

/// The `--filter` parser: the names come from [`FilterKind::ALL`], so a filter added there
/// appears in `--help` and is accepted without touching this file.
pub fn filter_parser() -> impl clap::builder::TypedValueParser<Value = FilterKind> {
    use clap::builder::TypedValueParser as _;
    clap::builder::PossibleValuesParser::new(FilterKind::ALL.iter().map(|k| k.name())).map(|name| {
        // PossibleValuesParser has already rejected every name FilterKind does not know.
        FilterKind::from_name(&name).unwrap_or(FilterKind::Bilinear)
    })
}

/// Refuses a filter that cannot run on this machine (`gpu` without a wgpu adapter), naming
/// the flag and the reason: a clear error before any work, never a panic.
pub(crate) fn require_available(kind: FilterKind, flag: &str) -> anyhow::Result<()> {
    match kind.unavailable_reason() {
        Some(reason) => anyhow::bail!("{flag} {}: unavailable here: {reason}", kind.name()),
        None => Ok(()),
    }
}

/// The adapter the `gpu` filter runs on, when one of `kinds` is `gpu` (for the stats and the
/// files' metadata).
pub(crate) fn gpu_adapter(kinds: &[FilterKind]) -> Option<String> {
    kinds
        .contains(&FilterKind::Gpu)
        .then(|| footprint_core::filter::gpu::adapter_name().ok())
        .flatten()
}

/// The `--k` parser ([`LodChoice::parse`]).
pub(crate) fn parse_k(s: &str) -> Result<LodChoice, String> {
    LodChoice::parse(s).map_err(|e| e.to_string())
}

/// The `--fragments` parser ([`FragmentMode::parse`]).
pub(crate) fn parse_fragments(s: &str) -> Result<FragmentMode, String> {
    FragmentMode::parse(s).map_err(|e| e.to_string())
}

/// The `--max-anisotropy` parser ([`parse_max_anisotropy`]): 1, 2, 4, 8 or 16.
pub(crate) fn parse_max_anisotropy_flag(s: &str) -> Result<u32, String> {
    parse_max_anisotropy(s).map_err(|e| e.to_string())
}

/// The `--pixel-filter` parser: the names of [`PixelFilter::ALL`].
pub(crate) fn pixel_filter_parser() -> impl clap::builder::TypedValueParser<Value = PixelFilter> {
    use clap::builder::TypedValueParser as _;
    clap::builder::PossibleValuesParser::new(PixelFilter::ALL.iter().map(|p| p.name()))
        .map(|name| PixelFilter::from_name(&name).unwrap_or_default())
}

/// The `--reconstruction` parser: the names of [`Reconstruction::ALL`].
pub(crate) fn reconstruction_parser() -> impl clap::builder::TypedValueParser<Value = Reconstruction>
{
    use clap::builder::TypedValueParser as _;
    clap::builder::PossibleValuesParser::new(Reconstruction::ALL.iter().map(|r| r.name()))
        .map(|name| Reconstruction::from_name(&name).unwrap_or_default())
}

/// Wrap mode names on the command line.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum WrapArg {
    /// Tile the texture (glTF REPEAT).
    Repeat,
    /// Tile with every other copy mirrored (glTF MIRRORED_REPEAT).
    Mirror,
    /// Extend the edge texels (glTF CLAMP_TO_EDGE).
    Clamp,
}

impl From<WrapArg> for WrapMode {
    fn from(w: WrapArg) -> Self {
        match w {
            WrapArg::Repeat => WrapMode::Repeat,
            WrapArg::Mirror => WrapMode::MirroredRepeat,
            WrapArg::Clamp => WrapMode::ClampToEdge,
        }
    }
}

/// The `--wrap` of the subcommands that take a scene: how an image's texture test scene
/// wraps its texture (an image file given as the scene opens as that scene,
/// `footprint_core::scene::file_kind`).
#[derive(clap::Args, Debug, Clone, Default)]
pub struct ImageWrapArgs {
    /// When the scene is an image (PNG, JPEG, WebP, TGA, OpenEXR, Radiance HDR): how its
    /// texture continues outside [0,1) on the test scene's strips and facing quad: repeat
    /// (the default), mirror or clamp. The same as the scene argument image:WRAP:PATH.
    #[arg(long = "wrap", value_enum, value_name = "repeat|mirror|clamp")]
    pub(crate) wrap: Option<WrapArg>,
}

impl ImageWrapArgs {
    /// The scene argument to load: `scene` itself without `--wrap`, else `image:WRAP:PATH`
    /// (which refuses a file that is not an image). `--wrap` with a built-in scene, or with
    /// a scene that already names its wrap, is an error.
    pub(crate) fn scene_spec(&self, scene: &str) -> anyhow::Result<String> {
        use footprint_core::scene::{BUILTIN_PREFIX, IMAGE_PREFIX, wrap_name};
        let Some(wrap) = self.wrap else {
            return Ok(scene.to_owned());
        };
        if scene.starts_with(BUILTIN_PREFIX) || scene.starts_with(IMAGE_PREFIX) {
            anyhow::bail!(
                "--wrap applies to an image file given as the scene, not to {scene} (a built-in \
                 scene has its own wrap modes; image:WRAP:PATH names its own)"
            );
        }
        Ok(format!(
            "{IMAGE_PREFIX}{}:{scene}",
            wrap_name(WrapMode::from(wrap))
        ))
    }
}

/// How the footprint filters integrate, as flags: one definition for `render`, `inspect`
/// and `lookup`, so all three accept the same values with the same defaults and help.
#[derive(clap::Args, Debug, Clone)]
pub(crate) struct IntegrationArgs {
    /// Final level k of the quadtree and sat filters: auto (from the footprint's minor
    /// width, default bias), a fixed level N, or bias:B (auto with bias B levels finer).
    #[arg(long, default_value = "auto", value_parser = parse_k)]
    pub(crate) k: LodChoice,
    /// How the quadtree and sat filters cover the footprint: exact (the default: no cover,
    /// the level-k integral over the quad itself, inner runs of whole cells plus boundary
    /// cells weighted by their exact overlap), or the older covers by axis-aligned
    /// fragments: bbox (its bounding box), slabs:N (N slabs along the axis that loses least
    /// area) or cells (slabs on level-k cell rows or columns).
    #[arg(long, default_value = "exact", value_parser = parse_fragments)]
    pub(crate) fragments: FragmentMode,
    /// Texel reconstruction under the quadtree, sat and closed-form filters' box: bilinear
    /// (quadtree with --fragments exact on the texels, k = N: the exact box over the bilinear
    /// texels for a fixed k, and under k auto for footprints under 3 texels wide; otherwise,
    /// and for sat, the footprint widened to the moments of the box over bilinear texels;
    /// closed-form: the exact box over the bilinear texels, as bilinear and reference see the
    /// texture) or nearest (the paper's exact box over piecewise-constant cells).
    #[arg(long, default_value = "bilinear", value_parser = reconstruction_parser())]
    pub(crate) reconstruction: Reconstruction,
    /// The aniso filter's maximum anisotropy (TEXTURE_MAX_ANISOTROPY_EXT): 1, 2, 4, 8 or 16
    /// trilinear probes at most along the footprint's major axis; a longer footprint takes
    /// a coarser level instead. 1 is trilinear.
    #[arg(long, default_value = "16", value_name = "1|2|4|8|16", value_parser = parse_max_anisotropy_flag)]
    pub(crate) max_anisotropy: u32,
}

impl IntegrationArgs {
    /// The options as the filters take them, the others at their defaults.
    pub(crate) fn options(&self) -> FilterOptions {
        FilterOptions {
            lod: self.k,
            fragments: self.fragments,
            reconstruction: self.reconstruction,
            max_anisotropy: self.max_anisotropy,
            ..FilterOptions::default()
        }
    }
}

/// The options of the footprint filters over a rendered pixel, as flags: the integration
/// flags plus the pixel's kernel and the reference's samples, one definition for `render`
/// and `inspect`.
#[derive(clap::Args, Debug, Clone)]
pub(crate) struct FilterArgs {
    /// --k, --fragments, --reconstruction and --max-anisotropy.
    #[command(flatten)]
    pub(crate) integration: IntegrationArgs,
    /// The pixel's kernel: box (the pixel's own footprint, the paper's) or gauss (σ = 0.5 px
    /// truncated at 1.5 px, as three nested squares integrated exactly, for quadtree and
    /// sat; Gaussian-weighted samples over 3 x 3 pixels for reference).
    #[arg(long, default_value = "box", value_parser = pixel_filter_parser())]
    pub(crate) pixel_filter: PixelFilter,
    /// Sub-pixel samples per axis of the reference filter (N × N rays per pixel).
    #[arg(long, default_value_t = 16, value_parser = clap::value_parser!(u32).range(1..=64))]
    pub(crate) reference_samples: u32,
}

impl FilterArgs {
    /// The options as the filters take them.
    pub(crate) fn options(&self) -> FilterOptions {
        FilterOptions {
            reference_samples_per_axis: self.reference_samples,
            pixel_filter: self.pixel_filter,
            ..self.integration.options()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_parse_and_bad_ones_name_the_problem() {
        assert_eq!(
            parse_size("160x90"),
            Ok(Size {
                width_px: 160,
                height_px: 90
            })
        );
        assert!(parse_size("160").unwrap_err().contains("WIDTHxHEIGHT"));
        assert!(parse_size("0x90").unwrap_err().contains("1 to"));
        assert!(parse_size("16385x90").unwrap_err().contains("1 to 16384"));
        assert!(parse_size("ax90").unwrap_err().contains("\"a\""));
        let e = parse_size_flag("9x", "--flicker-size")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("--flicker-size: size \"9x\""), "{e}");
    }

    #[test]
    fn wrap_turns_an_image_path_into_its_spec_and_refuses_builtins() {
        let none = ImageWrapArgs::default();
        assert_eq!(none.scene_spec("a.png").unwrap(), "a.png");
        assert_eq!(none.scene_spec("builtin:room").unwrap(), "builtin:room");
        let mirror = ImageWrapArgs {
            wrap: Some(WrapArg::Mirror),
        };
        assert_eq!(mirror.scene_spec("a.png").unwrap(), "image:mirror:a.png");
        let repeat = ImageWrapArgs {
            wrap: Some(WrapArg::Repeat),
        };
        assert_eq!(
            repeat.scene_spec("x/a.png").unwrap(),
            "image:repeat:x/a.png"
        );
        let e = mirror.scene_spec("builtin:room").unwrap_err().to_string();
        assert!(e.starts_with("--wrap applies to an image file"), "{e}");
        assert!(mirror.scene_spec("image:clamp:a.png").is_err());
    }
}
