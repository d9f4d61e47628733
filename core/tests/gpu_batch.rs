//! The `gpu` filter in the renderer: a render's passes are answered from their batches (no
//! request is left to a dispatch of its own), each pixel equals the same request answered
//! alone, bit for bit, and a render repeats exactly.

use std::sync::Arc;

use footprint_core::bvh::Bvh;
use footprint_core::filter::gpu::GpuFilter;
use footprint_core::filter::{FilterOptions, PyramidCache, TextureFilter};
use footprint_core::glam::Vec2;
use footprint_core::render::{RenderSettings, render_blocking, shade_sample};
use footprint_core::scene::Scene;

#[test]
fn a_gpu_render_is_its_batches_and_each_pixel_is_its_request_alone() {
    if let Err(e) = footprint_core::filter::gpu::gpu_device() {
        footprint_core::testing::skip_unless_ci(
            "a_gpu_render_is_its_batches_and_each_pixel_is_its_request_alone",
            "no wgpu adapter (install mesa-vulkan-drivers)",
            &e.to_string(),
        );
        return;
    }
    for spec in ["builtin:checker", "builtin:room"] {
        let scene = Arc::new(Scene::load(spec).unwrap());
        let bvh = Arc::new(Bvh::build(&scene));
        let camera = scene.camera(0, 16.0 / 9.0).unwrap();
        let mut settings = RenderSettings::new(48, 27, camera);
        settings.coarse_blocks_px = vec![4, 2];
        settings.samples_per_pixel = 2;
        let options = FilterOptions::default();
        let gpu = Arc::new(GpuFilter::new(&options, Arc::new(PyramidCache::default())));
        let (fb, report) = render_blocking(
            Arc::clone(&scene),
            Arc::clone(&bvh),
            settings.clone(),
            Arc::clone(&gpu) as Arc<dyn TextureFilter>,
        );
        assert!(
            report.finished && report.error.is_none(),
            "{spec}: {report:?}"
        );
        assert_eq!(
            gpu.samples_computed_alone(),
            0,
            "{spec}: a request missed its batch"
        );
        let (again, _) = render_blocking(
            Arc::clone(&scene),
            Arc::clone(&bvh),
            settings.clone(),
            Arc::new(GpuFilter::new(&options, Arc::new(PyramidCache::default()))),
        );
        assert_eq!(fb.colors(), again.colors(), "{spec}: a render repeats");

        // The centre pass's pixels, each shaded alone by a filter that recorded nothing.
        let one = GpuFilter::new(&options, Arc::new(PyramidCache::default()));
        let mut single = settings.clone();
        single.samples_per_pixel = 1;
        let (centre, _) = render_blocking(
            Arc::clone(&scene),
            Arc::clone(&bvh),
            single.clone(),
            Arc::new(GpuFilter::new(&options, Arc::new(PyramidCache::default()))),
        );
        for (y, x) in (0..27)
            .step_by(5)
            .flat_map(|y| (0..48).step_by(7).map(move |x| (y, x)))
        {
            let s = shade_sample(
                &scene,
                &bvh,
                &single,
                &one,
                Vec2::new(x as f32 + 0.5, y as f32 + 0.5),
                Vec2::new(x as f32, y as f32),
                1,
            );
            let i = y * 48 + x;
            assert_eq!(
                s.color.to_array().map(f32::to_bits),
                centre.colors()[i].to_array().map(f32::to_bits),
                "{spec}: pixel ({x}, {y})"
            );
        }
        assert!(one.samples_computed_alone() > 0);
    }
}
