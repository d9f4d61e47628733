//! `footprint`: the viewer and the command line of Footprint. Everything lives in the
//! library (`footprint_app`): the subcommands in `cli`, the viewer in `viewer`.

fn main() -> std::process::ExitCode {
    footprint_app::cli::main()
}
