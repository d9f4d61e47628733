//! `footprint`: the command line of Footprint (and, later, its viewer).
//!
//! Every subcommand lives in its own `cmd_*` module; this file only parses and dispatches.
//! Errors are reported once, here: a message on stderr and exit code 2.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod cmd_bench;
mod cmd_compare;
mod cmd_inspect;
mod cmd_integrate;
mod cmd_lookup;
mod cmd_render;
mod plot;

/// Exact texture filtering over pixel footprints with a full quadtree.
#[derive(Parser, Debug)]
#[command(name = "footprint", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Integrate a texture over one axis-aligned rectangle with the quadtree walk and print
    /// one JSON object (weighted_rgba, area, mean_rgba, cells_read, separation_level, case).
    Integrate(cmd_integrate::Args),
    /// Trace a scene (built-in or glTF) to an sRGB PNG, progressively and on all cores;
    /// optionally write timing stats as JSON.
    Render(cmd_render::Args),
    /// Batch texture lookups from screen-space derivatives (s,t,dsdx,dtdx,dsdy,dtdy per CSV
    /// row), as renderers call their texture systems: writes r,g,b,a,cells_read per row and
    /// prints ns per lookup.
    Lookup(cmd_lookup::Args),
    /// Everything about one pixel's texture lookup as one JSON object: hit, footprint quad,
    /// fragments with the walk's visits, k, and the colour from the filter, bilinear and the
    /// reference.
    Inspect(cmd_inspect::Args),
    /// Compare two images: PSNR (8-bit sRGB) and FLIP as JSON, and optionally a difference
    /// image and the FLIP error map.
    Compare(cmd_compare::Args),
    /// Measure every filter on every scene side by side: ns/pixel and its ratio to bilinear,
    /// cells read per pixel, PSNR and FLIP against the reference, flicker over a dolly.
    Bench(cmd_bench::Args),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Integrate(args) => cmd_integrate::run(&args),
        Command::Render(args) => cmd_render::run(&args),
        Command::Lookup(args) => cmd_lookup::run(&args),
        Command::Inspect(args) => cmd_inspect::run(&args),
        Command::Compare(args) => cmd_compare::run(&args),
        Command::Bench(args) => cmd_bench::run(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("footprint: error: {err:#}");
            ExitCode::from(2)
        }
    }
}
