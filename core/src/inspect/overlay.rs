//! The overlay: what the inspector draws over the texture from one inspection (the quad,
//! the fragments, the Gaussian squares and every cell the walk read, moved by whole periods
//! next to each other), and the map from uv back to pixel coordinates that places them
//! inside the zoomed pixel.

use serde::Serialize;

use super::PixelInspection;
use crate::render::RenderSettings;
use crate::scene::Scene;

/// A quadtree cell the walk read, as a rectangle to draw over the texture.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct OverlayCell {
    /// Its level.
    pub level: u32,
    /// [u_min, v_min, u_max, v_max] in unit uv: the cell's own rectangle in \[0,1\]²
    /// moved by whole periods next to the (shifted) quad.
    pub rect: [f64; 4],
    /// Read whole (through itself or as part of a strip) or, on level k, with a partial
    /// weight.
    pub whole: bool,
    /// The share of the cell that counts: 1 for whole cells, overlap / cell area for partial.
    pub weight: f64,
    /// Its row on its level (before the move by whole periods).
    pub row: u32,
    /// Its column on its level.
    pub col: u32,
    /// The area it adds to the integral, in unit uv: the cell's area for a whole cell, its
    /// overlap with the fragment (or the exact mode's quad) for a partial one; times the
    /// number of periods its piece stands for. For the exact bilinear integral on the
    /// texels (k = N) a partial read's weight is its share of the tent moments instead, so
    /// these sum to the integral's weight, not to a drawn area.
    pub overlap_area: f64,
    /// A partial cell's colour (linear premultiplied RGBA), as the trace recorded it; whole
    /// cells are recorded by the strip and have none.
    pub rgba: Option<[f32; 4]>,
}

/// One of the Gaussian kernel's squares, to draw with its weight.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct OverlayGaussPart {
    /// Its footprint's corners, moved by the overlay's period shift.
    pub quad: [[f64; 2]; 4],
    /// Its weight in the kernel.
    pub weight: f64,
    /// Half its side in pixels.
    pub half_width_px: f64,
}

/// The `aniso` filter's probes, to draw: where each trilinear lookup is centred, on the
/// major axis they span, and the level they read.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct OverlayProbes {
    /// The probes' centres, moved by the overlay's period shift.
    pub centres: Vec<[f64; 2]>,
    /// The major axis through the footprint's centre, its two ends (moved likewise).
    pub axis: [[f64; 2]; 2],
    /// The (fractional) level they read; `None` when no level was read.
    pub level: Option<f32>,
}

/// The `stf` filter's sample, to draw: the point drawn from the kernel and the cell it read.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct OverlayStfSample {
    /// The point drawn from the kernel, moved by the overlay's period shift.
    pub point: [f64; 2],
    /// The position read after the stochastic bilinear jitter (in unit uv, moved likewise):
    /// the cell holding it is `cell`.
    pub jittered: [f64; 2],
    /// The level-k cell read, [u_min, v_min, u_max, v_max] where the jittered position lies
    /// (the wrap maps it into the texture; its texels are the same there).
    pub cell: [f64; 4],
    /// Its level k.
    pub level: u32,
}

/// What the inspector draws over the texture, from one inspection: the quad, the fragments
/// and every cell the walk read. The quad and fragments are moved by whole texture periods
/// (`period_shift`) so that they lie over the tile the cells are drawn in.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct InspectorOverlay {
    /// Whole periods subtracted from the quad's and fragments' uv.
    pub period_shift: [f64; 2],
    /// The footprint quad's corners.
    pub quad: [[f64; 2]; 4],
    /// The fragments' rectangles as integrated, in the quadtree filter's order.
    pub fragments: Vec<[f64; 4]>,
    /// The same fragments as the cut made them (equal to `fragments` unless the bilinear
    /// reconstruction widened them).
    pub cut_fragments: Vec<[f64; 4]>,
    /// Whether `fragments` are widened versions of `cut_fragments`.
    pub widened: bool,
    /// The exact mode's integrated polygon when it is not the quad (widened).
    pub integrated_quad: Option<[[f64; 2]; 4]>,
    /// The Gaussian kernel's squares (empty for the box kernel).
    pub gauss_parts: Vec<OverlayGaussPart>,
    /// Every cell read, coarse strips first, with the fragment it belongs to.
    pub cells: Vec<(usize, OverlayCell)>,
    /// Whole cells per level (index = level).
    pub whole_by_level: Vec<u64>,
    /// Partial cells per level.
    pub partial_by_level: Vec<u64>,
    /// With `aniso`: its trilinear probes.
    pub probes: Option<OverlayProbes>,
    /// With `stf`: its sample.
    pub stf_sample: Option<OverlayStfSample>,
}

impl PixelInspection {
    /// The overlay to draw, or `None` for a pixel without a textured hit.
    pub fn overlay(&self) -> Option<InspectorOverlay> {
        let footprint = self.footprint.as_ref()?;
        let fragments = self.fragments.as_ref()?;
        let centre = footprint
            .uv
            .iter()
            .fold([0.0, 0.0], |a, p| [a[0] + p[0] * 0.25, a[1] + p[1] * 0.25]);
        let shift = [centre[0].floor(), centre[1].floor()];
        let shift = [
            if shift[0].is_finite() { shift[0] } else { 0.0 },
            if shift[1].is_finite() { shift[1] } else { 0.0 },
        ];
        let move_rect = |r: &[f64; 4]| {
            [
                r[0] - shift[0],
                r[1] - shift[1],
                r[2] - shift[0],
                r[3] - shift[1],
            ]
        };
        let move_quad = |q: &[[f64; 2]; 4]| q.map(|p| [p[0] - shift[0], p[1] - shift[1]]);
        let mut out = InspectorOverlay {
            period_shift: shift,
            quad: move_quad(&footprint.uv),
            fragments: fragments.iter().map(|f| move_rect(&f.rect)).collect(),
            cut_fragments: fragments
                .iter()
                .map(|f| move_rect(f.cut_rect.as_ref().unwrap_or(&f.rect)))
                .collect(),
            widened: fragments.iter().any(|f| f.cut_rect.is_some()),
            integrated_quad: fragments
                .iter()
                .find_map(|f| f.integrated_quad.as_ref().map(move_quad)),
            gauss_parts: self
                .gauss_parts
                .iter()
                .flatten()
                .map(|g| OverlayGaussPart {
                    quad: move_quad(&g.uv),
                    weight: g.weight,
                    half_width_px: g.half_width_px,
                })
                .collect(),
            cells: Vec::new(),
            whole_by_level: vec![0; crate::filter::LEVEL_SLOTS],
            partial_by_level: vec![0; crate::filter::LEVEL_SLOTS],
            probes: None,
            stf_sample: None,
        };
        let move_point = |p: [f64; 2]| [p[0] - shift[0], p[1] - shift[1]];
        // The probes stand symmetric about the footprint's centre (the hit's uv), so their
        // mean is that centre, and the major axis is drawn through it.
        out.probes = self.aniso_probes.as_ref().map(|p| {
            let n = p.centres_uv.len().max(1) as f64;
            let centre = p
                .centres_uv
                .iter()
                .fold([0.0, 0.0], |a, c| [a[0] + c[0] / n, a[1] + c[1] / n]);
            let half = [p.major_uv[0] * 0.5, p.major_uv[1] * 0.5];
            OverlayProbes {
                centres: p.centres_uv.iter().copied().map(move_point).collect(),
                axis: [
                    move_point([centre[0] - half[0], centre[1] - half[1]]),
                    move_point([centre[0] + half[0], centre[1] + half[1]]),
                ],
                level: p.k,
            }
        });
        out.stf_sample = self.stf_sample.as_ref().map(|s| {
            let cells = (1u64 << s.k) as f64;
            let (col, row) = (s.texel[0].floor(), s.texel[1].floor());
            OverlayStfSample {
                point: move_point(s.uv),
                jittered: move_point([s.texel[0] / cells, s.texel[1] / cells]),
                cell: move_rect(&[
                    col / cells,
                    row / cells,
                    (col + 1.0) / cells,
                    (row + 1.0) / cells,
                ]),
                level: s.k,
            }
        });
        let slot = |level: u32| (level as usize).min(crate::filter::LEVEL_SLOTS - 1);
        let cell_rect = |level: u32, row: u32, col: u32| {
            let size = 1.0 / (1u64 << level) as f64;
            [
                col as f64 * size,
                row as f64 * size,
                (col + 1) as f64 * size,
                (row + 1) as f64 * size,
            ]
        };
        for (i, f) in fragments.iter().enumerate() {
            for piece in &f.trace.pieces {
                for s in &piece.whole_strips {
                    let size = 1.0 / (1u64 << s.level) as f64;
                    for col in s.col_start..s.col_end {
                        out.cells.push((
                            i,
                            OverlayCell {
                                level: s.level,
                                rect: cell_rect(s.level, s.row, col),
                                whole: true,
                                weight: 1.0,
                                row: s.row,
                                col,
                                overlap_area: size * size * piece.scale,
                                rgba: None,
                            },
                        ));
                    }
                    out.whole_by_level[slot(s.level)] += (s.col_end - s.col_start) as u64;
                }
                for c in &piece.partial_cells {
                    let size = 1.0 / (1u64 << c.level) as f64;
                    out.cells.push((
                        i,
                        OverlayCell {
                            level: c.level,
                            rect: cell_rect(c.level, c.row, c.col),
                            whole: false,
                            weight: c.overlap_area / (size * size),
                            row: c.row,
                            col: c.col,
                            overlap_area: c.overlap_area * piece.scale,
                            rgba: Some(c.color),
                        },
                    ));
                    out.partial_by_level[slot(c.level)] += 1;
                }
            }
        }
        // Cells live in \[0,1\]²; a quad across a wrap boundary reads cells on the far side
        // of the tile. Each cell is moved by whole periods to the copy nearest the quad, so
        // the drawing shows them where they are integrated.
        let qc = out
            .quad
            .iter()
            .fold([0.0, 0.0], |a, p| [a[0] + p[0] * 0.25, a[1] + p[1] * 0.25]);
        for (_, c) in &mut out.cells {
            let cu = (c.rect[0] + c.rect[2]) * 0.5;
            let cv = (c.rect[1] + c.rect[3]) * 0.5;
            let du = (qc[0] - cu).round();
            let dv = (qc[1] - cv).round();
            if du.is_finite() && dv.is_finite() {
                c.rect = [
                    c.rect[0] + du,
                    c.rect[1] + dv,
                    c.rect[2] + du,
                    c.rect[3] + dv,
                ];
            }
        }
        Some(out)
    }
}

impl InspectorOverlay {
    /// `quad` (uv corners of another footprint on the same texture, e.g. a neighbouring
    /// pixel's) moved by whole periods to lie next to this overlay's quad, for drawing both.
    pub fn place_near(&self, quad: [[f64; 2]; 4]) -> [[f64; 2]; 4] {
        let centre = |q: &[[f64; 2]; 4]| {
            q.iter()
                .fold([0.0, 0.0], |a, p| [a[0] + p[0] * 0.25, a[1] + p[1] * 0.25])
        };
        let (mine, theirs) = (centre(&self.quad), centre(&quad));
        let du = (mine[0] - theirs[0]).round();
        let dv = (mine[1] - theirs[1]).round();
        if !(du.is_finite() && dv.is_finite()) {
            return quad;
        }
        quad.map(|p| [p[0] + du, p[1] + dv])
    }
}

/// The map from uv on a hit triangle's plane back to continuous pixel coordinates of the
/// image: the inverse of the footprint's projection, through the triangle's uv → world
/// (affine) and the camera's world → image plane (perspective). The inspector draws a
/// pixel's fragments and cells inside the pixel with it.
#[derive(Clone, Debug)]
pub struct UvToPixel {
    uv0: glam::DVec2,
    inv: glam::DMat2,
    p0: glam::DVec3,
    e1: glam::DVec3,
    e2: glam::DVec3,
    origin: glam::DVec3,
    basis: [glam::DVec3; 3],
    half: glam::DVec2,
    size: glam::DVec2,
}

impl UvToPixel {
    /// The map for triangle `triangle` of mesh `mesh` (its base-colour uvs, transformed by
    /// the binding) in the image `settings` describes; `None` for an untextured mesh or a
    /// triangle whose uvs are degenerate.
    pub fn new(scene: &Scene, settings: &RenderSettings, mesh: u32, triangle: u32) -> Option<Self> {
        let m = scene.meshes.get(mesh as usize)?;
        let binding = scene
            .materials
            .get(m.material)?
            .base_color_texture
            .as_ref()?;
        let uv = m
            .triangle_uvs(triangle, binding.tex_coord)
            .map(|t| binding.transform.apply(t.as_dvec2()));
        let p = m.triangle_positions(triangle).map(|v| v.as_dvec3());
        let forward = glam::DMat2::from_cols(uv[1] - uv[0], uv[2] - uv[0]);
        if forward.determinant().abs() < 1e-300 {
            return None;
        }
        let (right, up, back) = settings.camera.basis();
        let half_h = (settings.camera.vertical_fov_rad as f64 * 0.5).tan();
        let (w, h) = (settings.width_px as f64, settings.height_px.max(1) as f64);
        Some(Self {
            uv0: uv[0],
            inv: forward.inverse(),
            p0: p[0],
            e1: p[1] - p[0],
            e2: p[2] - p[0],
            origin: settings.camera.position.as_dvec3(),
            basis: [right.as_dvec3(), up.as_dvec3(), back.as_dvec3()],
            half: glam::DVec2::new(half_h * w / h, half_h),
            size: glam::DVec2::new(w, h),
        })
    }

    /// The pixel coordinates (x right, y down, continuous) where `uv` on the plane appears,
    /// or `None` behind the camera.
    pub fn map(&self, uv: [f64; 2]) -> Option<[f64; 2]> {
        let l = self.inv * (glam::DVec2::from_array(uv) - self.uv0);
        let world = self.p0 + self.e1 * l.x + self.e2 * l.y;
        let d = world - self.origin;
        let depth = -d.dot(self.basis[2]);
        // Behind the camera (or NaN): no pixel shows it.
        if depth.is_nan() || depth <= 0.0 {
            return None;
        }
        let a = d.dot(self.basis[0]) / depth;
        let b = d.dot(self.basis[1]) / depth;
        Some([
            (a + self.half.x) * self.size.x / (2.0 * self.half.x),
            (self.half.y - b) * self.size.y / (2.0 * self.half.y),
        ])
    }
}
