//! The inspection: one pixel's hit, texture, footprint, k, the quadtree filter's fragments
//! with their walks, the Gaussian kernel's squares, the colours and the statistics, as
//! plain serde data computed the way the renderer computes the pixel.

use std::collections::BTreeMap;
use std::sync::Arc;

use glam::Vec2;
use serde::Serialize;

use crate::bvh::Bvh;
use crate::fastmath::floor_f;
use crate::filter::aniso::aniso_probes;
use crate::filter::stf::stf_request_draw;
use crate::filter::{FilterKind, FilterStats, SampleRequest};
use crate::filter::{FilterOptions, FootprintFilter, PyramidCache, request_footprint};
use crate::footprint::FootprintKind;
use crate::footprint::fragments::total_area;
use crate::integrate::Trace;
use crate::render::{RenderSettings, full_res_region_side_px};
use crate::scene::Scene;

/// What the pixel's centre ray hit.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct InspectedHit {
    /// Mesh index.
    pub mesh: u32,
    /// The mesh's name.
    pub mesh_name: String,
    /// Triangle index in the mesh.
    pub triangle: u32,
    /// Barycentric weights of the triangle's second and third corner.
    pub barycentric: [f32; 2],
    /// Ray parameter.
    pub t: f32,
    /// The base-colour uv after KHR_texture_transform (absent for untextured materials).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub uv: Option<[f64; 2]>,
}

/// The hit's base-colour texture.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct InspectedTexture {
    /// Index into the scene's textures.
    pub index: usize,
    /// Its name.
    pub name: String,
    /// Width in texels.
    pub width_px: u32,
    /// Height in texels.
    pub height_px: u32,
    /// The pyramid's finest level N.
    pub finest_level: u32,
    /// Wrap mode along u.
    pub wrap_u: String,
    /// Wrap mode along v.
    pub wrap_v: String,
}

/// The pixel's footprint quad.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct InspectedFootprint {
    /// How it was found.
    pub kind: FootprintKind,
    /// Corners in unit uv (top-left, top-right, bottom-right, bottom-left).
    pub uv: [[f64; 2]; 4],
    /// The same corners in texels of level N.
    pub texels: [[f64; 2]; 4],
    /// Area in unit uv.
    pub area_uv: f64,
    /// Area in level-N texels.
    pub area_texels: f64,
}

/// One fragment of the quadtree filter and what the walk read for it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct InspectedFragment {
    /// [u_min, v_min, u_max, v_max] in unit uv.
    pub rect: [f64; 4],
    /// Its area.
    pub area: f64,
    /// ∬ T_k over it (premultiplied linear RGBA × area).
    pub weighted_rgba: [f64; 4],
    /// Cells read.
    pub cells_read: u64,
    /// The paper's case.
    pub case: &'static str,
    /// The walk's trace.
    pub trace: Trace,
    /// The fragment as the cut made it, when `rect` (what was integrated) differs from it:
    /// under the bilinear reconstruction each cut rectangle is widened by one texel's
    /// variance before it is integrated. Absent when nothing was widened.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cut_rect: Option<[f64; 4]>,
    /// The exact mode's polygon as integrated on level k, when it is not the footprint quad
    /// itself: under the bilinear reconstruction on a level coarser than N, the quad widened
    /// by one texel's variance. Absent otherwise.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub integrated_quad: Option<[[f64; 2]; 4]>,
}

/// One of the Gaussian pixel kernel's nested squares, as the filter integrated it for this
/// pixel.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct InspectedGaussPart {
    /// Half the square's side, in pixels.
    pub half_width_px: f64,
    /// Its weight in the kernel (the weights sum to one).
    pub weight: f64,
    /// The square's footprint corners in unit uv (top-left, top-right, bottom-right,
    /// bottom-left).
    pub uv: [[f64; 2]; 4],
    /// That footprint's area in unit uv.
    pub area_uv: f64,
    /// The level it was read on: the pixel's own k, shared by the three squares, or a
    /// coarser one where every cell the square covers in part is flat (the same integral).
    pub k: u32,
    /// Its colour (linear premultiplied RGBA): Σ weight × colour over the parts is the
    /// pixel's colour.
    pub rgba: [f32; 4],
    /// What its integral read.
    pub stats: FilterStats,
}

/// The `aniso` filter's trilinear probes for the pixel, as the sampler model takes them
/// ([`crate::filter::aniso::aniso_probes`]).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct InspectedProbes {
    /// Each probe's centre in unit uv, along the major axis.
    pub centres_uv: Vec<[f64; 2]>,
    /// The footprint's major axis in unit uv (the probes span it).
    pub major_uv: [f64; 2],
    /// The level of detail λ′ = log₂(P_max / N) in levels above the finest.
    pub lambda: f64,
    /// The (fractional) pyramid level the probes read, as the filter's statistics report it.
    pub k: Option<f32>,
}

/// The `stf` filter's one sample for the pixel: where the renderer's centre pass drew it
/// ([`crate::filter::stf::stf_request_draw`]) and the cell it read.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct InspectedStfSample {
    /// The point drawn from the kernel, in unit uv.
    pub uv: [f64; 2],
    /// The level read.
    pub k: u32,
    /// The position on level k in its cells, after the stochastic bilinear jitter.
    pub texel: [f64; 2],
    /// The cell read, [row, column] on level k after the wrap.
    pub cell: [u32; 2],
}

/// Everything about one pixel (see `footprint inspect --help` for the JSON it becomes).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PixelInspection {
    /// [x, y] from the top-left.
    pub pixel: [u32; 2],
    /// The filter's name.
    pub filter: String,
    /// The hit, or `None` (JSON `null`) when the ray missed.
    pub hit: Option<InspectedHit>,
    /// The texture; absent for a miss, `Some(None)` (JSON `null`) for an untextured material.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub texture: Option<Option<InspectedTexture>>,
    /// The footprint (textured hits only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub footprint: Option<InspectedFootprint>,
    /// The final level of the quadtree walk.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub k: Option<u32>,
    /// The quadtree filter's fragments, each with its walk.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fragments: Option<Vec<InspectedFragment>>,
    /// Σ fragment area (unit uv).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fragments_area: Option<f64>,
    /// The footprint quad's area (unit uv).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub quad_area: Option<f64>,
    /// The texture value (linear premultiplied) from the filter, bilinear and the reference,
    /// keyed by filter name.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rgba: Option<BTreeMap<String, [f32; 4]>>,
    /// The filter's statistics.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stats: Option<FilterStats>,
    /// With the Gaussian pixel kernel and a filter that integrates it as nested squares
    /// (`quadtree`, `sat`, `closed-form`): the squares, each with its weight, footprint,
    /// level and colour. `fragments` stays the pixel's own square's.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gauss_parts: Option<Vec<InspectedGaussPart>>,
    /// With `aniso`: its probes.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub aniso_probes: Option<InspectedProbes>,
    /// With `stf`: the sample drawn and the cell read.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stf_sample: Option<InspectedStfSample>,
}

impl PixelInspection {
    /// Each pyramid level's share of the quadtree filter's weighted alpha for the pixel
    /// (index = level, [`LEVEL_SLOTS`](crate::filter::LEVEL_SLOTS) entries, 0 to 1): the
    /// level's whole strips (`colour_sum` × the cell area 4^-level) and partial cells
    /// (alpha × overlap area), each piece counted `scale` times, over the fragments'
    /// Σ `weighted_rgba` alpha. The alpha channel is the colour's coverage weight, so the
    /// shares say where the pixel's colour was read. `None` without fragments or when that
    /// alpha is not positive (a transparent footprint has no share to divide).
    pub fn alpha_share_by_level(&self) -> Option<Vec<f64>> {
        let fragments = self.fragments.as_ref()?;
        let total_alpha: f64 = fragments.iter().map(|f| f.weighted_rgba[3]).sum();
        if total_alpha.is_nan() || total_alpha <= 0.0 {
            return None;
        }
        let level_alpha = |level: u32| -> f64 {
            fragments
                .iter()
                .flat_map(|f| &f.trace.pieces)
                .map(|piece| {
                    let whole: f64 = piece
                        .whole_strips
                        .iter()
                        .filter(|s| s.level == level)
                        .map(|s| s.color_sum[3] / 4f64.powi(s.level as i32))
                        .sum();
                    let partial: f64 = piece
                        .partial_cells
                        .iter()
                        .filter(|c| c.level == level)
                        .map(|c| c.color[3] as f64 * c.overlap_area)
                        .sum();
                    (whole + partial) * piece.scale
                })
                .sum()
        };
        Some(
            (0..crate::filter::LEVEL_SLOTS as u32)
                .map(|level| level_alpha(level) / total_alpha)
                .collect(),
        )
    }
}

/// Inspects pixel `[x, y]` (0-based from the top-left) of the image `settings` describes,
/// with `filter` and `options`, reading pyramids from `cache`. The pixel must lie inside the
/// image (`None` otherwise).
pub fn inspect_pixel(
    scene: &Scene,
    bvh: &Bvh,
    settings: &RenderSettings,
    filter: FilterKind,
    options: &FilterOptions,
    cache: &Arc<PyramidCache>,
    [x, y]: [u32; 2],
) -> Option<PixelInspection> {
    let (width_px, height_px) = (settings.width_px, settings.height_px);
    if x >= width_px || y >= height_px {
        return None;
    }
    let camera = &settings.camera;
    let rays = camera.rays(width_px, height_px);
    // The renderer's centre sample and its footprint region.
    let centre = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
    let ray = rays.ray(centre.x, centre.y);
    let side = full_res_region_side_px(settings.samples_per_pixel);
    let region_origin_px = centre - Vec2::splat(side * 0.5);
    let mut out = PixelInspection {
        pixel: [x, y],
        filter: filter.name().to_owned(),
        hit: None,
        texture: None,
        footprint: None,
        k: None,
        fragments: None,
        fragments_area: None,
        quad_area: None,
        rgba: None,
        stats: None,
        gauss_parts: None,
        aniso_probes: None,
        stf_sample: None,
    };
    let Some(hit) = bvh.closest_hit(scene, &ray) else {
        return Some(out);
    };
    let mesh = &scene.meshes[hit.triangle.mesh as usize];
    let material = &scene.materials[mesh.material];
    let mut inspected_hit = InspectedHit {
        mesh: hit.triangle.mesh,
        mesh_name: mesh.name.clone(),
        triangle: hit.triangle.triangle,
        barycentric: hit.barycentric.to_array(),
        t: hit.t,
        uv: None,
    };
    let Some(binding) = &material.base_color_texture else {
        out.hit = Some(inspected_hit);
        out.texture = Some(None);
        return Some(out);
    };
    let texture = &scene.textures[binding.texture];
    let uv = binding.transform.apply(mesh.uv_at(
        hit.triangle.triangle,
        binding.tex_coord,
        hit.barycentric,
    ));
    inspected_hit.uv = Some(uv.to_array());
    out.hit = Some(inspected_hit);
    let request = SampleRequest {
        scene,
        bvh,
        rays,
        hit: &hit,
        ray,
        binding,
        texture,
        uv,
        region_origin_px,
        region_side_px: side,
    };
    let chosen = filter.build_shared(options, cache).sample(&request);
    let bilinear = FilterKind::Bilinear
        .build_shared(options, cache)
        .sample(&request);
    let reference = FilterKind::Reference
        .build_shared(options, cache)
        .sample(&request);

    let footprint = request_footprint(&request);
    let quadtree = FootprintFilter::with_cache(FilterKind::Quadtree, *options, Arc::clone(cache));
    let prepared = cache.get(texture);
    let (k, details) =
        quadtree.quadtree_details(&prepared, &footprint, binding.wrap_u, binding.wrap_v);
    let rects: Vec<_> = details.iter().map(|d| d.rect).collect();
    out.texture = Some(Some(InspectedTexture {
        index: binding.texture,
        name: texture.name().to_owned(),
        width_px: texture.width_px(),
        height_px: texture.height_px(),
        finest_level: prepared.pyramid().finest_level(),
        wrap_u: format!("{:?}", binding.wrap_u),
        wrap_v: format!("{:?}", binding.wrap_v),
    }));
    let quad = footprint.texel_quad(texture.width_px(), texture.height_px());
    out.footprint = Some(InspectedFootprint {
        kind: footprint.kind,
        uv: footprint.uv.map(|p| p.to_array()),
        texels: quad.corners_texels.map(|p| p.to_array()),
        area_uv: footprint.area_uv(),
        area_texels: footprint.area_uv() * texture.width_px() as f64 * texture.height_px() as f64,
    });
    out.k = Some(k);
    out.fragments = Some(
        details
            .iter()
            .map(|d| InspectedFragment {
                rect: [d.rect.u_min, d.rect.v_min, d.rect.u_max, d.rect.v_max],
                area: d.integral.area,
                weighted_rgba: d.integral.weighted.to_array(),
                cells_read: d.integral.cells_read,
                case: d.integral.case.label(),
                trace: d.trace.clone(),
                cut_rect: (d.cut_rect != d.rect).then_some([
                    d.cut_rect.u_min,
                    d.cut_rect.v_min,
                    d.cut_rect.u_max,
                    d.cut_rect.v_max,
                ]),
                integrated_quad: d
                    .integrated_quad
                    .filter(|q| *q != footprint.uv)
                    .map(|q| q.map(|p| p.to_array())),
            })
            .collect(),
    );
    // A cover's fragments are rectangles; the exact mode's one detail is the quad itself
    // (its rect is the bounding box), so its integrated area is what counts.
    out.fragments_area = Some(
        if options.fragments == crate::footprint::fragments::FragmentMode::Exact {
            details.iter().map(|d| d.integral.area).sum()
        } else {
            total_area(&rects)
        },
    );
    out.quad_area = Some(footprint.area_uv());
    let mut rgba = BTreeMap::new();
    rgba.insert(filter.name().to_owned(), chosen.color.to_array());
    rgba.insert("bilinear".to_owned(), bilinear.color.to_array());
    rgba.insert("reference".to_owned(), reference.color.to_array());
    out.rgba = Some(rgba);
    out.stats = Some(chosen.stats);
    out.gauss_parts = gauss_parts(filter, options, cache, &request, &prepared);
    let finest = prepared.pyramid().finest_level();
    if filter == FilterKind::Aniso {
        // The footprint the filter took (`FootprintFilter::filter_footprint_on`).
        let probes = aniso_probes(finest, &footprint.finite_or_point(), options.max_anisotropy);
        out.aniso_probes = Some(InspectedProbes {
            centres_uv: probes.centres_uv().map(|p| p.to_array()).collect(),
            major_uv: probes.major_uv.to_array(),
            lambda: probes.lambda,
            k: chosen.stats.level_read(),
        });
    }
    if filter == FilterKind::Stf {
        let draw = stf_request_draw(prepared.pyramid(), options, &request);
        let side = 1u32 << draw.k;
        out.stf_sample = Some(InspectedStfSample {
            uv: draw.uv.to_array(),
            k: draw.k,
            texel: draw.texel.to_array(),
            cell: [
                binding.wrap_v.wrap_index(floor_f(draw.texel.y), side),
                binding.wrap_u.wrap_index(floor_f(draw.texel.x), side),
            ],
        });
    }
    Some(out)
}

/// The Gaussian kernel's squares as `filter` integrates them for `request` (the same
/// [`FootprintFilter::gauss_squares`] and the same call per square as the filter's sample),
/// or `None` when the kernel is the box or the filter does not integrate squares.
fn gauss_parts(
    filter: FilterKind,
    options: &FilterOptions,
    cache: &Arc<PyramidCache>,
    request: &SampleRequest<'_>,
    prepared: &crate::filter::PreparedTexture,
) -> Option<Vec<InspectedGaussPart>> {
    if !filter.integrates_box() || options.pixel_filter != crate::filter::PixelFilter::Gauss {
        return None;
    }
    let integrator = FootprintFilter::with_cache(filter, *options, Arc::clone(cache));
    let (k, squares) = integrator.gauss_squares(request, prepared.pyramid().finest_level());
    let (wrap_u, wrap_v) = (request.binding.wrap_u, request.binding.wrap_v);
    Some(
        squares
            .iter()
            .map(|square| {
                let s = integrator.filter_footprint_on(
                    prepared,
                    &square.footprint,
                    wrap_u,
                    wrap_v,
                    Some(k),
                );
                InspectedGaussPart {
                    half_width_px: square.half_width_px,
                    weight: square.weight,
                    uv: square.footprint.uv.map(|p| p.to_array()),
                    area_uv: square.footprint.area_uv(),
                    // The level it read: the pixel's k, or a coarser flat one that gives the
                    // same integral.
                    k: s.stats.level_read().map_or(k, |level| level as u32),
                    rgba: s.color.to_array(),
                    stats: s.stats,
                }
            })
            .collect(),
    )
}
