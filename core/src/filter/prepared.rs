//! Textures prepared for filtering: each texture's pyramid (and, on first use, its
//! summed-area tables and its structure for the closed form), built once per texture and
//! shared by every thread and every filter through a [`PyramidCache`].

use std::cell::RefCell;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, OnceLock, RwLock};

use crate::integrate::sat::Sat;
use crate::texture::Texture;
use crate::texture::pyramid::Pyramid;
/// Summed-area tables are built for levels up to this (a level-12 table of f64 RGBA takes
/// 512 MiB); deeper requests use this level.
pub const SAT_MAX_LEVEL: u32 = 12;
/// A texture with its pyramid and (lazily) its summed-area tables and its structure for the
/// closed form.
#[derive(Debug)]
pub struct PreparedTexture {
    texture: Arc<Texture>,
    pyramid: Pyramid,
    sats: Vec<OnceLock<Sat>>,
    structure: OnceLock<crate::texture::structure::TextureStructure>,
}

impl PreparedTexture {
    /// Builds the pyramid of `texture` (the tables come on first use).
    pub fn new(texture: Arc<Texture>) -> Self {
        let pyramid = Pyramid::build(&texture);
        let sats = (0..=pyramid.finest_level().min(SAT_MAX_LEVEL))
            .map(|_| OnceLock::new())
            .collect();
        Self {
            texture,
            pyramid,
            sats,
            structure: OnceLock::new(),
        }
    }

    /// The full-resolution texture.
    pub fn texture(&self) -> &Texture {
        &self.texture
    }

    /// Its full quadtree.
    pub fn pyramid(&self) -> &Pyramid {
        &self.pyramid
    }

    /// The summed-area table of `level` (clamped to [`SAT_MAX_LEVEL`]), built on first use.
    pub fn sat(&self, level: u32) -> &Sat {
        let level = level.min(self.sats.len() as u32 - 1);
        self.sats[level as usize].get_or_init(|| Sat::new(&self.pyramid, level))
    }

    /// The uniform level and checkerboard of the texels ([`crate::texture::structure::analyze`]),
    /// found on first use.
    pub fn structure(&self) -> &crate::texture::structure::TextureStructure {
        self.structure
            .get_or_init(|| crate::texture::structure::analyze(&self.pyramid))
    }
}

type CacheEntry = (Arc<Texture>, Arc<OnceLock<Arc<PreparedTexture>>>);

/// Pyramids per texture, each built once (by the first thread that needs it, the others
/// wait for it) and shared. Keyed by the texture's `Arc` (the cache holds a clone, so the
/// address cannot be reused by another texture while the entry lives).
///
/// Dropping the cache frees its pyramids once no caller holds one.
#[derive(Debug)]
pub struct PyramidCache {
    id: u64,
    entries: RwLock<Vec<CacheEntry>>,
}

impl Default for PyramidCache {
    fn default() -> Self {
        static NEXT_ID: AtomicU64 = AtomicU64::new(1);
        Self {
            id: NEXT_ID.fetch_add(1, Ordering::Relaxed),
            entries: RwLock::new(Vec::new()),
        }
    }
}

/// Bumped whenever a [`PyramidCache`] is dropped: threads then forget their shortcuts.
static DROPPED_CACHES: AtomicU64 = AtomicU64::new(0);

/// A thread's shortcuts to the prepared textures it used last.
#[derive(Default)]
struct Recent {
    /// [`DROPPED_CACHES`] when `entries` was last checked.
    epoch: u64,
    /// (cache id, prepared texture).
    entries: Vec<(u64, Arc<PreparedTexture>)>,
}

thread_local! {
    /// The last few prepared textures this thread used, per cache: the hot path then takes
    /// no lock and touches no shared reference count (an `Arc` clone per sample, from both
    /// cores, bounced the count's cache line between them). Strong references, so they are
    /// dropped when any cache is dropped (see [`DROPPED_CACHES`]) at this thread's next
    /// lookup, or with the thread.
    static RECENT: RefCell<Recent> = RefCell::new(Recent::default());
}

const RECENT_CAPACITY: usize = 8;

impl Drop for PyramidCache {
    fn drop(&mut self) {
        DROPPED_CACHES.fetch_add(1, Ordering::Release);
    }
}

impl PyramidCache {
    /// The prepared texture for `texture`, building it on first use.
    pub fn get(&self, texture: &Arc<Texture>) -> Arc<PreparedTexture> {
        self.with(texture, Arc::clone)
    }

    /// Calls `f` with the prepared texture for `texture` (built on first use), without
    /// cloning an `Arc` when this thread used it recently. `f` must not call `with` again
    /// (the thread's shortcut list is borrowed while it runs).
    pub fn with<R>(&self, texture: &Arc<Texture>, f: impl FnOnce(&Arc<PreparedTexture>) -> R) -> R {
        RECENT.with_borrow_mut(|recent| {
            let epoch = DROPPED_CACHES.load(Ordering::Acquire);
            if recent.epoch != epoch {
                recent.entries.clear();
                recent.epoch = epoch;
            }
            let hit = recent
                .entries
                .iter()
                .position(|(id, p)| *id == self.id && Arc::ptr_eq(&p.texture, texture));
            let index = match hit {
                Some(i) => i,
                None => {
                    let slot = self.slot(texture);
                    let prepared = Arc::clone(
                        slot.get_or_init(|| Arc::new(PreparedTexture::new(Arc::clone(texture)))),
                    );
                    if recent.entries.len() >= RECENT_CAPACITY {
                        recent.entries.remove(0);
                    }
                    recent.entries.push((self.id, prepared));
                    recent.entries.len() - 1
                }
            };
            f(&recent.entries[index].1)
        })
    }

    fn slot(&self, texture: &Arc<Texture>) -> Arc<OnceLock<Arc<PreparedTexture>>> {
        let find = |entries: &Vec<CacheEntry>| {
            entries
                .iter()
                .find(|(t, _)| Arc::ptr_eq(t, texture))
                .map(|(_, s)| Arc::clone(s))
        };
        if let Some(s) = find(&self.entries.read().unwrap_or_else(|e| e.into_inner())) {
            return s;
        }
        let mut entries = self.entries.write().unwrap_or_else(|e| e.into_inner());
        if let Some(s) = find(&entries) {
            return s;
        }
        let s = Arc::new(OnceLock::new());
        entries.push((Arc::clone(texture), Arc::clone(&s)));
        s
    }
}
#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec4;

    #[test]
    fn regression_a_pyramid_built_inside_a_render_worker_steals_no_tile() {
        // Many lookups of fresh textures from a rayon pool: a pyramid build that split its
        // rows let its worker steal a sibling lookup, which re-entered the cache's borrowed
        // thread-local list ("RefCell already borrowed") in the viewer's first job.
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        let textures: Vec<Arc<Texture>> = (0..4)
            .map(|i| {
                let pixels = vec![Vec4::splat(i as f32 / 4.0); 1024 * 1024];
                Arc::new(Texture::from_linear_premultiplied("big", 1024, 1024, pixels).unwrap())
            })
            .collect();
        let cache = PyramidCache::default();
        pool.install(|| {
            use rayon::prelude::*;
            (0..256usize).into_par_iter().for_each(|i| {
                let t = &textures[i % textures.len()];
                let level0 = cache.with(t, |p| p.pyramid().cell(0, 0, 0));
                assert!((level0.x - (i % 4) as f32 / 4.0).abs() < 1e-6);
            });
        });
    }

    #[test]
    fn the_cache_builds_each_pyramid_once_and_frees_it_with_the_cache() {
        let texture = Arc::new(Texture::solid("grey", Vec4::splat(0.5)));
        let other = Arc::new(Texture::solid("grey too", Vec4::splat(0.5)));
        let cache = PyramidCache::default();
        let a = cache.get(&texture);
        let b = cache.get(&texture);
        assert!(Arc::ptr_eq(&a, &b));
        // Equal content is not the same texture.
        assert!(!Arc::ptr_eq(&a, &cache.get(&other)));
        // Another thread shares the same build.
        let c = std::thread::scope(|s| s.spawn(|| cache.get(&texture)).join().unwrap());
        assert!(Arc::ptr_eq(&a, &c));
        let weak = Arc::downgrade(&a);
        drop((a, b, c, cache));
        // This thread lets go of its shortcuts at its next lookup in any cache.
        let unrelated = PyramidCache::default();
        let _ = unrelated.get(&other);
        assert!(
            weak.upgrade().is_none(),
            "the thread-local shortcut kept a pyramid alive"
        );
        // A new cache for the same texture builds anew.
        let fresh = PyramidCache::default();
        assert_eq!(fresh.get(&texture).pyramid().finest_level(), 0);
    }
}
