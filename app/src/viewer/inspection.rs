//! The pixel inspection: core's `inspect_pixel` for the inspected pixel, redone when the
//! pixel, the view or a setting changes, and the inspector's view core assembles from it
//! (`footprint_core::inspect::view`: the level window, the neighbours, the saved picture).

use std::time::Instant;

use footprint_core::footprint::lod::LodChoice;
use footprint_core::inspect::view::InspectedScene;
use footprint_core::inspect::view::InspectionPicture;
use footprint_core::inspect::{UvToPixel, inspect_pixel};

use super::logic::{InspectionKey, Viewer};
use super::scene_loading::LoadedScene;

/// The loaded scene as the inspector's view reads it.
fn inspected(scene: &LoadedScene) -> InspectedScene<'_> {
    InspectedScene {
        scene: &scene.scene,
        bvh: scene.renderer.bvh(),
        cache: &scene.cache,
    }
}

impl Viewer {
    /// Recomputes the inspection when the pixel, the view or a setting changed: the same
    /// core function as `footprint inspect`, on the renderer's pyramids and footprint region.
    pub(super) fn follow_inspection(&mut self) -> bool {
        let (Some([x, y]), Some(scene), Some(render)) =
            (self.inspected, &self.scene, self.render_settings())
        else {
            return false;
        };
        let mut options = self.settings.filter_options();
        if let Some(k) = self.inspect_k {
            options.lod = LodChoice::Fixed(k);
        }
        let key = InspectionKey {
            pixel: [x, y],
            render: render.clone(),
            filter: self.settings.filter_a,
            options,
            level: self.inspect_level,
            scene: scene.spec.clone(),
            neighbours: self.show_neighbours,
        };
        if self.inspection_key.as_ref() == Some(&key) {
            return false;
        }
        let start = Instant::now();
        let inspection = inspect_pixel(
            &scene.scene,
            scene.renderer.bvh(),
            &render,
            self.settings.filter_a,
            &options,
            &scene.cache,
            [x, y],
        );
        let view = inspected(scene);
        self.overlay = inspection.as_ref().and_then(|i| i.overlay());
        self.level_view = inspection.as_ref().and_then(|i| {
            let v = view.level_view(i, self.overlay.as_ref()?, self.inspect_level)?;
            let counter = self.level_view.as_ref().map_or(0, |v| v.3 + 1);
            Some((v.image, v.uv_rect, v.level, counter))
        });
        self.pixel_map = inspection.as_ref().and_then(|i| {
            let h = i.hit.as_ref()?;
            UvToPixel::new(&scene.scene, &render, h.mesh, h.triangle)
        });
        self.inspection_ms = start.elapsed().as_secs_f64() * 1e3;
        // The neighbours' footprints, on the same texture only.
        self.neighbour_quads = match (&inspection, &self.overlay) {
            (Some(i), Some(o)) if self.show_neighbours => {
                view.neighbour_quads(&render, &options, i, o)
            }
            _ => Vec::new(),
        };
        self.inspection = inspection;
        self.inspection_key = Some(key);
        true
    }

    /// The inspector's texture view with its overlays as the saved PNG shows it: a window
    /// framing the footprint (three times its extent, 8 to 256 cells) rather than the view's
    /// whole window, at [`Viewer::inspect_export_px_per_cell()`] output pixels per cell.
    pub fn inspection_picture(&self) -> Option<InspectionPicture> {
        let (Some(i), Some(o), Some(level_view), Some(scene)) = (
            &self.inspection,
            &self.overlay,
            &self.level_view,
            &self.scene,
        ) else {
            return None;
        };
        inspected(scene).picture(
            i,
            o,
            &self.neighbour_quads,
            level_view.2,
            self.inspect_export_px_per_cell,
        )
    }
}
