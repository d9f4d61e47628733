//! `footprint lookup`: batch texture lookups from screen-space derivatives, the way renderers
//! call OpenImageIO's `TextureSystem::texture` or pbrt's `MIPMap::Filter`, so that the
//! filters can be compared with other renderers' on identical footprints.

use std::io::{BufRead, Write};
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

use anyhow::{Context, bail};
use footprint_core::filter::{FilterKind, FilterSample};
use footprint_core::filter::{FootprintFilter, PreparedTexture};
use footprint_core::footprint::Footprint;
use footprint_core::texture::wrap::WrapMode;
use footprint_core::texture::{ColorSpace, Texture};
use glam::DVec2;

use crate::cli::args::{IntegrationArgs, WrapArg, filter_parser};

/// Arguments of `footprint lookup`.
#[derive(clap::Args, Debug)]
#[command(after_help = "\
Input (--queries): CSV, one lookup per row: s,t,dsdx,dtdx,dsdy,dtdy
  in unit texture coordinates, s right, t down, texel i centred at (i+0.5)/size. The
  footprint is the parallelogram (s,t) ± ½(dsdx,dtdx) ± ½(dsdy,dtdy). A first row that is not
  numeric (a header) is skipped, and so are blank rows and rows starting with #.
Output (-o): CSV with the header r,g,b,a,cells_read and one row per query: the filtered colour
  in linear light, premultiplied alpha (with --linear, in the file's own values), and the
  texels or quadtree cells the filter read. The reference filter here is 16 x 16 stratified
  bilinear samples over the parallelogram (it has no rays to trace). closed-form is the exact
  box integral over the parallelogram (analytic when the texture is a checkerboard; see
  `footprint render --help`); cells_read is then its work: edge pieces or texels clipped.
Stdout: the number of lookups and the mean nanoseconds per lookup (one thread, texture
  preparation excluded).
Exit codes: 0 success, 2 bad argument, unreadable texture or malformed query row.")]
pub struct Args {
    /// Image file (PNG, JPEG, EXR, HDR).
    #[arg(long, value_name = "FILE")]
    texture: PathBuf,
    /// CSV of queries s,t,dsdx,dtdx,dsdy,dtdy.
    #[arg(long, value_name = "Q.csv")]
    queries: PathBuf,
    /// Texture filter.
    #[arg(long, value_parser = filter_parser())]
    filter: FilterKind,
    /// --k, --fragments, --reconstruction and --max-anisotropy, as `render` and `inspect`
    /// take them.
    #[command(flatten)]
    integration: IntegrationArgs,
    /// How the texture continues outside [0,1).
    #[arg(long, value_enum, default_value = "repeat")]
    wrap: WrapArg,
    /// Read the file's values as linear (no sRGB decode), for data textures.
    #[arg(long)]
    linear: bool,
    /// Output CSV file.
    #[arg(short = 'o', long = "output", value_name = "OUT.csv")]
    output: PathBuf,
    /// Overwrite the output file if it exists.
    #[arg(long)]
    force: bool,
}

/// One query row.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Query {
    st: DVec2,
    d_dx: DVec2,
    d_dy: DVec2,
}

/// Reads the queries, naming the file and line of the first malformed row.
fn read_queries(path: &std::path::Path) -> anyhow::Result<Vec<Query>> {
    let file = std::fs::File::open(path)
        .with_context(|| format!("cannot open queries {}", path.display()))?;
    let mut out = Vec::new();
    let mut rows_seen = 0usize;
    for (i, line) in std::io::BufReader::new(file).lines().enumerate() {
        let line = line.with_context(|| format!("cannot read queries {}", path.display()))?;
        let text = line.trim();
        if text.is_empty() || text.starts_with('#') {
            continue;
        }
        rows_seen += 1;
        let fields: Vec<&str> = text.split(',').map(str::trim).collect();
        let numbers: Result<Vec<f64>, _> = fields.iter().map(|f| f.parse::<f64>()).collect();
        let numbers = match numbers {
            Ok(n) => n,
            // A header: the first non-blank row, and not numeric.
            Err(_) if rows_seen == 1 => continue,
            Err(_) => bail!(
                "queries {} line {}: {text:?} is not six numbers s,t,dsdx,dtdx,dsdy,dtdy",
                path.display(),
                i + 1
            ),
        };
        if numbers.len() != 6 || !numbers.iter().all(|x| x.is_finite()) {
            bail!(
                "queries {} line {}: expected six finite numbers s,t,dsdx,dtdx,dsdy,dtdy, got {text:?}",
                path.display(),
                i + 1
            );
        }
        out.push(Query {
            st: DVec2::new(numbers[0], numbers[1]),
            d_dx: DVec2::new(numbers[2], numbers[3]),
            d_dy: DVec2::new(numbers[4], numbers[5]),
        });
    }
    Ok(out)
}

/// Runs the subcommand.
pub fn run(args: &Args) -> anyhow::Result<()> {
    if !args.force && args.output.exists() {
        bail!(
            "{} already exists (use --force to overwrite it)",
            args.output.display()
        );
    }
    let space = if args.linear {
        ColorSpace::Linear
    } else {
        ColorSpace::Srgb
    };
    let texture = Arc::new(Texture::load(&args.texture, space)?);
    let queries = read_queries(&args.queries)?;
    let wrap: WrapMode = args.wrap.into();
    let options = args.integration.options();
    // Every kind takes the footprint explicitly; the point kinds read its centre (s, t).
    let filter = FootprintFilter::new(args.filter, options);
    let prepared = PreparedTexture::new(Arc::clone(&texture));
    if args.filter == FilterKind::Sat {
        // Build the tables before the clock starts, as the pyramid is: preparation is not
        // part of a lookup.
        for k in 0..=prepared.pyramid().finest_level() {
            let _ = prepared.sat(k);
        }
    }
    crate::cli::args::require_available(args.filter, "--filter")?;
    let footprint = |q: &Query| Footprint::parallelogram(q.st, q.d_dx, q.d_dy);
    let lookup = |q: &Query| -> FilterSample {
        filter.filter_footprint(&prepared, &footprint(q), wrap, wrap)
    };
    let start = Instant::now();
    let results: Vec<FilterSample> = if args.filter == FilterKind::Gpu {
        // The sampler answers every row in one dispatch (its time includes the upload).
        let footprints: Vec<Footprint> = queries.iter().map(footprint).collect();
        footprint_core::filter::gpu::sample_footprints(
            &prepared,
            &footprints,
            (wrap, wrap),
            options.max_anisotropy,
        )
        .map_err(|e| anyhow::anyhow!("--filter gpu: {e}"))?
    } else {
        queries.iter().map(lookup).collect()
    };
    let elapsed = start.elapsed();

    // The one atomic writer of the command line (temporary file, then rename); lookup has
    // always replaced its output, so `force` is on.
    super::render::write_atomically(&args.output, true, |w| {
        writeln!(w, "r,g,b,a,cells_read")?;
        for s in &results {
            let c = s.color;
            writeln!(w, "{},{},{},{},{}", c.x, c.y, c.z, c.w, s.stats.cells_read)?;
        }
        Ok(())
    })
    .with_context(|| format!("cannot write {}", args.output.display()))?;

    let ns = elapsed.as_nanos() as f64 / results.len().max(1) as f64;
    println!(
        "footprint lookup: {} lookups with {}, {ns:.1} ns per lookup",
        results.len(),
        args.filter.name()
    );
    Ok(())
}
