//! `footprint`: the viewer and the command line of Footprint. Everything lives in the
//! library (`footprint_app`): the subcommands in `cli`, the viewer in `viewer`.

/// mimalloc instead of glibc's malloc: the viewer starts and ends many short-lived threads
/// (a job, a scene load, a heat map each), and glibc's per-thread arenas kept what they
/// freed; a 600 s soak's resident size climbed from 356 to 461 MiB (medians of its halves)
/// with glibc, against a flat ~140 MiB with two arenas (docs/robustness.md).
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() -> std::process::ExitCode {
    footprint_app::cli::main()
}
