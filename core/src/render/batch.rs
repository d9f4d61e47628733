//! A pass's batch filters ([`BatchFilter`], the `gpu` filter) given every request of the
//! pass before it runs: the pass's tiles shaded once with a recording stand-in, then one
//! [`BatchFilter::run`] per such filter.

use std::sync::Arc;

use glam::UVec2;
use rayon::prelude::*;

use super::settings::Pass;
use super::tiles::{TileJob, is_kept, render_tile};
use crate::filter::{BatchFilter, FilterSample, FilterStats, SampleRequest, TextureFilter};

/// Stands in for a batch filter while its pass is recorded: hands each request to
/// [`BatchFilter::record`] and answers nothing that is kept.
struct Recorder(Arc<dyn TextureFilter>);

impl Recorder {
    fn batch(&self) -> &dyn BatchFilter {
        self.0.batch().expect("a recorder wraps a batch filter")
    }
}

impl TextureFilter for Recorder {
    fn name(&self) -> &str {
        self.0.name()
    }

    fn sample(&self, request: &SampleRequest<'_>) -> FilterSample {
        self.batch().record(request);
        FilterSample {
            color: glam::Vec4::ZERO,
            stats: FilterStats::default(),
        }
    }
}

/// Records and runs the batch filters of `job` for `pass` over `tiles` (the tiles the pass
/// renders), with the same rays, hits and regions the pass's own tiles will give them: the
/// requests are those the pass then makes. Returns the first error of a batch (or of a panic while
/// recording); stops early, with `Ok`, when the job is no longer `current`.
pub(super) fn prepare_batches(
    job: &TileJob<'_>,
    pass: Pass,
    tiles: &[UVec2],
    current: &(dyn Fn() -> bool + Sync),
) -> Result<(), String> {
    for (i, filter) in job.filters.iter().enumerate() {
        let Some(batch) = filter.batch() else {
            continue;
        };
        if is_kept(job.keep, i) {
            continue;
        }
        let recorder: Arc<dyn TextureFilter> = Arc::new(Recorder(Arc::clone(filter)));
        let recorders = [recorder];
        let shown_i = [job.shown.get(i).copied().unwrap_or_default()];
        let recorded = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            tiles.par_iter().for_each(|&origin| {
                if current() {
                    let recording = TileJob {
                        filters: &recorders,
                        shown: &shown_i,
                        keep: &[false],
                        ..*job
                    };
                    render_tile(&recording, pass, origin);
                }
            })
        }));
        if let Err(payload) = recorded {
            return Err(format!(
                "recording the {} filter's pass (1/{}) panicked: {}",
                filter.name(),
                pass.block_px,
                crate::texture::panic_message(payload.as_ref())
            ));
        }
        if !current() {
            return Ok(());
        }
        batch
            .run()
            .map_err(|e| format!("the {} filter: {e}", filter.name()))?;
    }
    Ok(())
}
