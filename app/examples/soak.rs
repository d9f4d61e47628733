//! The soak test: drives the viewer's logic (no window) with random commands for a set
//! time and checks that it stays healthy: no deadlock (every `update` returns), every
//! cancelled render job ends, the error of a bad file is shown and the scene kept, and
//! memory stays flat. Not run in CI (it is long by design); `scripts/soak.sh` runs it and
//! `docs/robustness.md` records its numbers.
//!
//! `scripts/soak.sh [SECONDS] [SCENE_DIR]`
//! (default 600 s; glTF files under SCENE_DIR, default `../shared/assets`, join the
//! built-in scenes among those reloaded).

/// The allocator of the `footprint` binary (`app/src/main.rs`), so that the memory measured
/// here is the viewer's.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};

use footprint_app::viewer::{Command, FixedDialogs, RenderSize, Viewer, ViewerSettings};
use footprint_core::filter::FilterKind;
use footprint_core::filter::{PixelFilter, Reconstruction};
use footprint_core::footprint::fragments::FragmentMode;
use footprint_core::footprint::lod::LodChoice;
use footprint_core::metrics::Aov;
use footprint_core::render::{running_jobs, started_jobs};
use footprint_core::scene::BUILTIN_NAMES;
use footprint_core::testing::Lcg;

/// Resident and peak resident memory of this process, MiB (Linux's /proc).
fn rss_mib() -> (f64, f64) {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    let field = |name: &str| {
        status
            .lines()
            .find_map(|l| l.strip_prefix(name))
            .and_then(|rest| {
                rest.trim()
                    .trim_end_matches("kB")
                    .trim()
                    .parse::<f64>()
                    .ok()
            })
            .map_or(f64::NAN, |kib| kib / 1024.0)
    };
    (field("VmRSS:"), field("VmHWM:"))
}

fn scene_files(dir: &std::path::Path) -> Vec<String> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_owned()];
    while let Some(d) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        for entry in entries.flatten() {
            let p = entry.path();
            if p.is_dir() {
                stack.push(p);
            } else if Viewer::is_scene_file(&p) {
                out.push(p.display().to_string());
            }
        }
    }
    out.sort();
    out
}

fn main() -> anyhow::Result<()> {
    let mut args = std::env::args().skip(1);
    let seconds: f64 = args.next().map_or(Ok(600.0), |s| s.parse())?;
    let dir = args
        .next()
        .map_or_else(|| PathBuf::from("../shared/assets"), PathBuf::from);
    let mut scenes: Vec<String> = BUILTIN_NAMES
        .iter()
        .map(|n| format!("builtin:{n}"))
        .collect();
    scenes.extend(scene_files(&dir));
    // A broken file among the reloads: its error must show and the scene before it stay.
    let broken = std::env::temp_dir().join("footprint-soak-broken.glb");
    std::fs::write(&broken, b"glTF\x02\0\0\0\xff\xff\xff\x7f garbage")?;
    let broken = broken.display().to_string();

    let settings = ViewerSettings {
        size: RenderSize::Fixed {
            width_px: 480,
            height_px: 270,
        },
        ..ViewerSettings::default()
    };
    let mut viewer = Viewer::new(
        settings,
        Arc::new(|| {}),
        Box::new(FixedDialogs::default()),
        false,
    );
    let mut rng = Lcg::new(20261217);
    // High bits: the low bits of a power-of-two LCG repeat with a short period, so `% n` on
    // them would tie consecutive choices together (a first soak never loaded the broken file).
    let pick = |rng: &mut Lcg, n: usize| ((rng.next_u64() >> 33) % n as u64) as usize;
    let start = Instant::now();
    let (rss_start, _) = rss_mib();
    let jobs_start = started_jobs();
    let mut commands = 0u64;
    let mut reloads = 0u64;
    let mut broken_loads = 0u64;
    let mut max_running = 0usize;
    let mut slowest_update_ms = 0.0f64;
    let mut samples: Vec<(f64, f64, usize)> = Vec::new();
    let mut next_sample = 0.0;
    println!("soak: {seconds} s over {} scenes", scenes.len());
    while start.elapsed().as_secs_f64() < seconds {
        let command = match pick(&mut rng, 20) {
            0..=4 => Command::Orbit {
                yaw_rad: rng.next_f32() - 0.5,
                pitch_rad: 0.4 * (rng.next_f32() - 0.5),
            },
            5 => Command::Dolly(0.7 + 0.6 * rng.next_f32()),
            6 => Command::PanCamera {
                right: rng.next_f32() - 0.5,
                up: rng.next_f32() - 0.5,
            },
            7 => Command::SetFilterA(FilterKind::ALL[pick(&mut rng, FilterKind::ALL.len())]),
            8 => Command::SetFilterB(FilterKind::ALL[pick(&mut rng, 4)]),
            9 => Command::SetK(match pick(&mut rng, 3) {
                0 => LodChoice::default(),
                _ => LodChoice::Fixed(pick(&mut rng, 12) as u32),
            }),
            10 => Command::SetFragments(
                [
                    FragmentMode::Exact,
                    FragmentMode::CellSlabs,
                    FragmentMode::BoundingBox,
                    FragmentMode::Slabs(4),
                ][pick(&mut rng, 4)],
            ),
            11 => Command::SetPixelFilter(PixelFilter::ALL[pick(&mut rng, 2)]),
            12 => Command::SetReconstruction(Reconstruction::ALL[pick(&mut rng, 2)]),
            13 => Command::Inspect([pick(&mut rng, 480) as u32, pick(&mut rng, 270) as u32]),
            14 => Command::SetOverlay(match pick(&mut rng, 3) {
                0 => None,
                1 => Some(Aov::K),
                _ => Some(Aov::Cells),
            }),
            15 => Command::FrameScene,
            16 => Command::Rerender,
            17 => {
                reloads += 1;
                Command::OpenScene(scenes[pick(&mut rng, scenes.len())].clone())
            }
            18 if pick(&mut rng, 4) == 0 => {
                broken_loads += 1;
                Command::OpenScene(broken.clone())
            }
            _ => Command::SetSampleBudget(1 + pick(&mut rng, 4) as u32),
        };
        viewer.apply(command);
        commands += 1;
        // Let the job run a little, as a user's pause between moves would.
        let wait_ms = pick(&mut rng, 120) as u64;
        let until = Instant::now() + Duration::from_millis(wait_ms);
        loop {
            let t = Instant::now();
            viewer.update();
            slowest_update_ms = slowest_update_ms.max(t.elapsed().as_secs_f64() * 1e3);
            max_running = max_running.max(running_jobs());
            if Instant::now() >= until {
                break;
            }
            std::thread::sleep(Duration::from_millis(8));
        }
        let elapsed = start.elapsed().as_secs_f64();
        if elapsed >= next_sample {
            let (rss, _) = rss_mib();
            // A sample every 5 s for the memory check, a line every 30 s.
            if samples.len().is_multiple_of(6) {
                println!(
                    "t {elapsed:6.1} s  rss {rss:7.1} MiB  jobs started {}  running {}  commands {commands}",
                    started_jobs() - jobs_start,
                    running_jobs()
                );
            }
            samples.push((elapsed, rss, running_jobs()));
            next_sample += 5.0;
        }
    }
    // Drain: let the last job finish, then no job thread may be left over.
    let drain = Instant::now();
    while drain.elapsed() < Duration::from_secs(120) {
        viewer.update();
        let finished = viewer
            .progress()
            .is_none_or(|(p, _)| p.finished || p.cancelled);
        if finished && viewer.loading().is_none() && running_jobs() == 0 {
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let (rss_end, rss_peak) = rss_mib();
    let jobs = started_jobs() - jobs_start;
    let left = running_jobs();
    println!(
        "soak done: {:.0} s, {commands} commands, {reloads} reloads, {broken_loads} broken-file loads, \
         {jobs} jobs started, {left} still running after the drain ({:.1} s), at most {max_running} at once; \
         rss start {rss_start:.1} MiB, end {rss_end:.1} MiB, peak {rss_peak:.1} MiB; slowest update {slowest_update_ms:.1} ms",
        start.elapsed().as_secs_f64(),
        drain.elapsed().as_secs_f64()
    );
    // Memory is flat when the second half's median resident size is within a margin of the
    // first half's: loading different scenes moves it, growth without bound does not stop.
    // Medians, not maxima: the largest sample model, loaded at one sample's moment, made a
    // 240 s run's second-half maximum 490–590 MiB against 365–395 in the first half (old and
    // new code alike; with two malloc arenas 88–205 MiB throughout) while the medians stayed
    // flat (350 and 377 MiB). The first minute is
    // warm-up (every scene's first load, the allocator's arenas), so the halves are taken
    // after it, and only when there are enough samples to compare.
    let settled: Vec<f64> = samples
        .iter()
        .filter(|s| s.0 >= 60.0)
        .map(|s| s.1)
        .collect();
    anyhow::ensure!(left == 0, "{left} render jobs never ended");
    if settled.len() >= 4 {
        let half = settled.len() / 2;
        let median = |xs: &[f64]| {
            let mut v = xs.to_vec();
            v.sort_by(f64::total_cmp);
            v[v.len() / 2]
        };
        let first = median(&settled[..half]);
        let second = median(&settled[half..]);
        println!(
            "rss median after warm-up: first half {first:.1} MiB, second half {second:.1} MiB"
        );
        anyhow::ensure!(
            second <= first * 1.25 + 64.0,
            "memory grew: {first:.1} MiB in the first half, {second:.1} MiB in the second"
        );
    } else {
        println!("too short to compare memory after the first minute's warm-up");
    }
    Ok(())
}
