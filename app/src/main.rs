//! `footprint`: the command line of Footprint (and, later, its viewer).
//!
//! Every subcommand lives in its own `cmd_*` module; this file only parses and dispatches.
//! Errors are reported once, here: a message on stderr and exit code 2.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod cmd_integrate;
mod cmd_render;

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
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Integrate(args) => cmd_integrate::run(&args),
        Command::Render(args) => cmd_render::run(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("footprint: error: {err:#}");
            ExitCode::from(2)
        }
    }
}
