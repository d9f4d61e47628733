//! The render jobs' tests, one module per seam of `render` (passes and tiles, the G-buffer,
//! split passes, jobs on the renderer, shading), and the test doubles they share.

mod doubles;
mod jobs;
mod passes;
mod refilter;
mod shading;
mod shown;

use std::sync::Arc;

use glam::{UVec2, Vec2, Vec3, Vec4};

use super::job::finish_pass_blocks;
use super::state::State;
use super::tiles::{TileJob, TileResult, jitter, not_rendered, render_tile, write_tile};
use super::*;
use crate::bvh::Bvh;
use crate::camera::Camera;
use crate::filter::{FilterKind, FilterSample, FilterStats, SampleRequest, TextureFilter};
use crate::scene::{AlphaMode, Scene};
use crate::texture::encode_srgb8_fast;
use doubles::*;

fn setup(name: &str) -> (Arc<Scene>, Arc<Bvh>) {
    let scene = Arc::new(Scene::load(name).unwrap());
    let bvh = Arc::new(Bvh::build(&scene));
    (scene, bvh)
}

/// Every pixel shown, for each of `filters` filters.
fn everything(settings: &RenderSettings, filters: usize) -> Vec<PixelRect> {
    vec![PixelRect::whole(settings.width_px, settings.height_px); filters]
}

fn same_pixels(a: &Framebuffer, b: &Framebuffer) -> bool {
    a.colors() == b.colors() && a.hits() == b.hits() && a.stats() == b.stats()
}

/// A renderer that has traced one bilinear job of `settings`, so that its G-buffer
/// matches them and the next job of that camera and size re-filters.
fn traced(scene: &Arc<Scene>, bvh: &Arc<Bvh>, settings: &RenderSettings) -> Renderer {
    let renderer = Renderer::new(scene.clone(), bvh.clone());
    renderer.start(settings.clone(), FilterKind::Bilinear.build());
    renderer.wait();
    renderer
}

/// A state for `filters` framebuffers of `w` × `h`, every pixel `fill`, for tests that
/// write tiles by hand.
fn test_state(w: u32, h: u32, filters: usize, fill: Vec4) -> State {
    let mut st = State::new(vec![Framebuffer::new(w, h, fill); filters]);
    st.accumulated = vec![vec![fill; (w * h) as usize]; filters];
    st
}

/// A renderer whose pool has one worker: a pass's tiles all finish before the next pass
/// begins, and a held tile holds the whole job.
fn one_worker_renderer(scene: &Arc<Scene>, bvh: Arc<Bvh>) -> Renderer {
    let pool = Arc::new(
        rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap(),
    );
    Renderer::with_pool(scene.clone(), bvh, Some(pool))
}
