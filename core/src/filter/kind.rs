//! The registry of texture filters: [`FilterKind`] (every filter's name, menu order,
//! parsing and which options it reads) and [`FootprintFilter`], the one filter object every
//! kind is run through, which dispatches to the filter families.

use std::sync::Arc;

use glam::{DVec2, DVec4};

use crate::filter::aniso::aniso;
use crate::filter::closed_form;
use crate::filter::interface::{
    FilterSample, FilterStats, SampleRequest, TextureFilter, request_footprint,
};
use crate::filter::mip::{ewa, trilinear};
use crate::filter::options::{FilterOptions, GAUSS_SQUARES, PixelFilter};
use crate::filter::point::PointFilter;
use crate::filter::prepared::{PreparedTexture, PyramidCache};
use crate::filter::quadtree::{
    FragmentDetail, FragmentIntegrator, fragment_filter, quadtree_details,
};
use crate::filter::reference::{reference_over_quad, reference_rays};
use crate::filter::stf::{footprint_seed, stf_footprint, stf_request};
use crate::footprint::Footprint;
use crate::footprint::lod::LodChoice;
use crate::texture::wrap::WrapMode;

/// The texture filters selectable by name (`--filter`, the viewer's menu, `bench --filters`):
/// the one registry of their names, menu order, parsing and the options each reads. A new
/// filter is added here (and dispatched in [`FootprintFilter::filter_footprint_on`]) only.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FilterKind {
    /// Bilinear interpolation of the four nearest texels on level 0.
    Bilinear,
    /// The single nearest texel on level 0.
    Nearest,
    /// The paper's exact box integral over the pixel footprint's fragments
    /// ([`crate::filter`]).
    Quadtree,
    /// GPU-style trilinear mipmapping, level of detail from the footprint's longer axis.
    Trilinear,
    /// pbrt-v4's elliptical weighted average over two levels, maximum anisotropy 8.
    Ewa,
    /// A summed-area table over the same fragments as `quadtree` (exactness cross-check).
    Sat,
    /// n × n stratified sub-pixel rays, each bilinear on level 0: the ground truth.
    Reference,
    /// The closed-form box integral over the footprint quad (analytic for checkerboards,
    /// [`crate::filter::closed_form`]).
    ClosedForm,
    /// The hardware anisotropic sampler's model (EXT_texture_filter_anisotropic): up to
    /// [`FilterOptions::max_anisotropy`] trilinear probes along the footprint's major axis
    /// ([`crate::filter::aniso`]).
    Aniso,
    /// Stochastic texture filtering (Pharr et al., I3D 2024): one cell per sample at a
    /// position drawn from the kernel, noisy per pass ([`crate::filter::stf`]).
    Stf,
    /// The real anisotropic sampler of the adapter wgpu finds (`textureSampleGrad`,
    /// anisotropy clamp 16, on this project's pyramid as the mip chain; [`crate::filter::gpu`]):
    /// unavailable where there is none ([`FilterKind::unavailable_reason`]).
    Gpu,
}

impl FilterKind {
    /// Every filter, in menu order.
    pub const ALL: &'static [FilterKind] = &[
        FilterKind::Bilinear,
        FilterKind::Nearest,
        FilterKind::Quadtree,
        FilterKind::Trilinear,
        FilterKind::Ewa,
        FilterKind::Aniso,
        FilterKind::Stf,
        FilterKind::Gpu,
        FilterKind::Sat,
        FilterKind::ClosedForm,
        FilterKind::Reference,
    ];

    /// The name used on the command line and in stats.
    pub fn name(self) -> &'static str {
        match self {
            FilterKind::Bilinear => "bilinear",
            FilterKind::Nearest => "nearest",
            FilterKind::Quadtree => "quadtree",
            FilterKind::Trilinear => "trilinear",
            FilterKind::Ewa => "ewa",
            FilterKind::Sat => "sat",
            FilterKind::Reference => "reference",
            FilterKind::ClosedForm => "closed-form",
            FilterKind::Aniso => "aniso",
            FilterKind::Stf => "stf",
            FilterKind::Gpu => crate::filter::gpu::NAME,
        }
    }

    /// Parses a name as written by [`FilterKind::name`].
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.iter().copied().find(|k| k.name() == name)
    }

    /// Why this filter cannot run here, if it cannot: `gpu` without a wgpu adapter (or with
    /// [`crate::filter::gpu::DISABLE_VAR`] set). The others always run.
    pub fn unavailable_reason(self) -> Option<String> {
        match self {
            FilterKind::Gpu => crate::filter::gpu::gpu_device().err().map(|e| e.0),
            _ => None,
        }
    }

    /// The point filter of a point kind (`nearest`, `bilinear`: one lookup at the hit, no
    /// footprint area, no options), `None` for the footprint filters.
    pub fn point_filter(self) -> Option<PointFilter> {
        match self {
            FilterKind::Nearest => Some(PointFilter::Nearest),
            FilterKind::Bilinear => Some(PointFilter::Bilinear),
            _ => None,
        }
    }

    /// Whether the filter reads `--k` and `--fragments` (the fragment filters `quadtree` and
    /// `sat`).
    pub fn reads_k_and_fragments(self) -> bool {
        matches!(self, FilterKind::Quadtree | FilterKind::Sat)
    }

    /// Whether the filter reads [`FilterOptions::max_anisotropy`] (`aniso`, and `gpu` as its
    /// sampler's anisotropy clamp).
    pub fn reads_max_anisotropy(self) -> bool {
        matches!(self, FilterKind::Aniso | FilterKind::Gpu)
    }

    /// Whether the filter draws random samples, so that one pass is noisy and the
    /// renderer's jittered passes converge it (`stf`; it reads `--k`, `--reconstruction`
    /// and `--pixel-filter`).
    pub fn is_stochastic(self) -> bool {
        self == FilterKind::Stf
    }

    /// Whether the filter integrates the box over the footprint exactly or by fragments
    /// (`quadtree`, `sat`, `closed-form`): these read `--reconstruction`, and take the
    /// Gaussian pixel kernel as the nested squares [`GAUSS_SQUARES`].
    pub fn integrates_box(self) -> bool {
        matches!(
            self,
            FilterKind::Quadtree | FilterKind::Sat | FilterKind::ClosedForm
        )
    }

    /// The filter implementation with the default [`FilterOptions`].
    pub fn build(self) -> Arc<dyn TextureFilter> {
        self.build_with(&FilterOptions::default())
    }

    /// The filter implementation; the footprint filters take `options` (k, fragments,
    /// reference samples), the point filters ignore them.
    pub fn build_with(self, options: &FilterOptions) -> Arc<dyn TextureFilter> {
        self.build_shared(options, &Arc::new(PyramidCache::default()))
    }

    /// The filter implementation reading its pyramids from `cache`, so that filters built one
    /// after another (the viewer's, at every change of k or kernel) share each texture's
    /// pyramid instead of building it again.
    pub fn build_shared(
        self,
        options: &FilterOptions,
        cache: &Arc<PyramidCache>,
    ) -> Arc<dyn TextureFilter> {
        if self == FilterKind::Gpu {
            // A batch filter: the renderer runs a pass's samples in one dispatch.
            return Arc::new(crate::filter::gpu::GpuFilter::new(
                options,
                Arc::clone(cache),
            ));
        }
        Arc::new(FootprintFilter::with_cache(
            self,
            *options,
            Arc::clone(cache),
        ))
    }
}

/// A filter of any [`FilterKind`] with its options and its pyramid cache: what takes a
/// footprint explicitly ([`FootprintFilter::filter_footprint`], batch lookups and the
/// inspector) and what the renderer runs for the footprint kinds ([`TextureFilter::sample`]).
#[derive(Debug)]
pub struct FootprintFilter {
    kind: FilterKind,
    options: FilterOptions,
    cache: Arc<PyramidCache>,
}

impl FootprintFilter {
    /// A filter of `kind` with `options`.
    pub fn new(kind: FilterKind, options: FilterOptions) -> Self {
        Self::with_cache(kind, options, Arc::new(PyramidCache::default()))
    }

    /// A filter of `kind` with `options` that reads its pyramids from `cache`: the viewer
    /// builds a new filter for every change of k or kernel, and sharing the cache keeps each
    /// texture's pyramid built once per scene.
    pub fn with_cache(kind: FilterKind, options: FilterOptions, cache: Arc<PyramidCache>) -> Self {
        Self {
            kind,
            options,
            cache,
        }
    }

    /// The filter's kind.
    pub fn kind(&self) -> FilterKind {
        self.kind
    }

    /// The options.
    pub fn options(&self) -> &FilterOptions {
        &self.options
    }

    /// The pyramid cache (shared by every call of this filter).
    pub fn cache(&self) -> &PyramidCache {
        &self.cache
    }

    /// Filters `prepared` over `footprint` (the point kinds look up its centre). For
    /// [`FilterKind::Reference`] this is the footprint form (area-weighted stratified samples over the quad); the renderer's
    /// reference traces rays instead (see [`TextureFilter::sample`]).
    pub fn filter_footprint(
        &self,
        prepared: &PreparedTexture,
        footprint: &Footprint,
        wrap_u: WrapMode,
        wrap_v: WrapMode,
    ) -> FilterSample {
        self.filter_footprint_on(prepared, footprint, wrap_u, wrap_v, None)
    }

    /// [`FootprintFilter::filter_footprint`] with the final level given (`quadtree`, `sat`;
    /// `None`: chosen from this footprint by the options' [`LodChoice`]). The Gaussian
    /// kernel's squares take the level of the pixel's own footprint this way.
    pub fn filter_footprint_on(
        &self,
        prepared: &PreparedTexture,
        footprint: &Footprint,
        wrap_u: WrapMode,
        wrap_v: WrapMode,
        k: Option<u32>,
    ) -> FilterSample {
        let footprint = footprint.finite_or_point();
        let (pyramid, texture) = (prepared.pyramid(), prepared.texture());
        match self.kind {
            FilterKind::Nearest => {
                PointFilter::Nearest.lookup(texture, footprint.centre_uv, wrap_u, wrap_v)
            }
            FilterKind::Bilinear => {
                PointFilter::Bilinear.lookup(texture, footprint.centre_uv, wrap_u, wrap_v)
            }
            FilterKind::Quadtree => fragment_filter(
                FragmentIntegrator::Walk,
                &self.options,
                prepared,
                &footprint,
                wrap_u,
                wrap_v,
                k,
            ),
            FilterKind::Sat => fragment_filter(
                FragmentIntegrator::Sat,
                &self.options,
                prepared,
                &footprint,
                wrap_u,
                wrap_v,
                k,
            ),
            FilterKind::Trilinear => trilinear(pyramid, &footprint, wrap_u, wrap_v),
            FilterKind::Ewa => ewa(pyramid, &footprint, wrap_u, wrap_v),
            FilterKind::Reference => reference_over_quad(
                texture,
                &footprint,
                self.options.reference_samples_per_axis,
                wrap_u,
                wrap_v,
            ),
            FilterKind::ClosedForm => {
                closed_form::filter(prepared, &footprint, &self.options, wrap_u, wrap_v)
            }
            FilterKind::Aniso => aniso(
                pyramid,
                &footprint,
                self.options.max_anisotropy,
                wrap_u,
                wrap_v,
            ),
            // A bare footprint's sample is seeded by the footprint (the renderer's by the
            // request, see `TextureFilter::sample`); `k` given is the level it reads.
            FilterKind::Stf => {
                let options = match k {
                    Some(k) => FilterOptions {
                        lod: LodChoice::Fixed(k),
                        ..self.options
                    },
                    None => self.options,
                };
                let seed = footprint_seed(&footprint);
                stf_footprint(pyramid, &footprint, &options, seed, wrap_u, wrap_v)
            }
            // One footprint, one dispatch (the renderer batches a pass instead); NaN where
            // the adapter fails, so that no colour stands for an answer (callers ask
            // `unavailable_reason` first).
            FilterKind::Gpu => crate::filter::gpu::sample_footprint(
                prepared,
                &footprint,
                (wrap_u, wrap_v),
                self.options.max_anisotropy,
            )
            .unwrap_or(FilterSample {
                color: glam::Vec4::NAN,
                stats: FilterStats::default(),
            }),
        }
    }

    /// The quadtree filter with the walk's trace per fragment, for the inspector; the colour
    /// Σ weighted / Σ area equals [`FootprintFilter::filter_footprint`]'s for
    /// [`FilterKind::Quadtree`] up to rounding (the filter first moves the quad by whole
    /// periods; the fragments here keep the footprint's own coordinates).
    pub fn quadtree_details(
        &self,
        prepared: &PreparedTexture,
        footprint: &Footprint,
        wrap_u: WrapMode,
        wrap_v: WrapMode,
    ) -> (u32, Vec<FragmentDetail>) {
        quadtree_details(&self.options, prepared, footprint, wrap_u, wrap_v)
    }
}

/// One of the Gaussian kernel's nested squares ([`GAUSS_SQUARES`]) as the filter integrates
/// it for one pixel: a footprint of its own, weighted in the kernel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GaussSquare {
    /// Half the square's side, in pixels: [`GAUSS_SQUARES`]' half-width times the side of
    /// the request's footprint region.
    pub half_width_px: f64,
    /// Its weight in the kernel (the weights sum to one).
    pub weight: f64,
    /// The square's footprint on the hit triangle's plane.
    pub footprint: Footprint,
}

impl FootprintFilter {
    /// The Gaussian kernel's squares for request `r` on a pyramid whose finest level is
    /// `finest_level`, and the level k all of them are integrated on: what
    /// [`TextureFilter::sample`] filters and weights under [`PixelFilter::Gauss`] (and the
    /// inspector draws).
    pub fn gauss_squares(
        &self,
        r: &SampleRequest<'_>,
        finest_level: u32,
    ) -> (u32, [GaussSquare; 3]) {
        let block = r.region_side_px as f64;
        let centre = r.region_origin_px.as_dvec2() + DVec2::splat(block * 0.5);
        let (positions, uvs) = (r.triangle_positions(), r.triangle_uvs());
        // Every square takes k from the pixel's own footprint: the outer squares, 2.2 px
        // wide, would otherwise read coarser levels and blur what the kernel weights most.
        // "auto" means the automatic choice fitted for this kernel (see
        // [`crate::footprint::lod::DEFAULT_GAUSS_LOD_BIAS`]); an explicit bias or level is
        // kept.
        let lod = match self.options.lod {
            l if l == LodChoice::default() => LodChoice::Auto {
                bias: crate::footprint::lod::DEFAULT_GAUSS_LOD_BIAS,
            },
            l => l,
        };
        let k_pixel = lod.choose(&request_footprint(r), finest_level);
        let squares = GAUSS_SQUARES.map(|(half_px, weight)| {
            let h = half_px * block;
            let ray = |dx: f64, dy: f64| {
                let p = centre + DVec2::new(dx, dy);
                r.rays.ray(p.x as f32, p.y as f32)
            };
            let corners = [ray(-h, -h), ray(h, -h), ray(h, h), ray(-h, h)];
            GaussSquare {
                half_width_px: h,
                weight,
                footprint: Footprint::project(&corners, &r.ray, 2.0 * h, positions, uvs, r.uv),
            }
        });
        (k_pixel, squares)
    }
}

impl TextureFilter for FootprintFilter {
    fn name(&self) -> &str {
        self.kind.name()
    }

    fn identity(&self) -> Option<String> {
        Some(if self.kind.point_filter().is_some() {
            // The point filters read none of the options (nor the footprint).
            self.kind.name().to_owned()
        } else {
            format!("{}:{:?}", self.kind.name(), self.options)
        })
    }

    fn sample(&self, r: &SampleRequest<'_>) -> FilterSample {
        if let Some(point) = self.kind.point_filter() {
            return point.sample(r);
        }
        if self.kind == FilterKind::Reference {
            return reference_rays(&self.options, r);
        }
        self.cache
            .with(&r.scene.textures[r.binding.texture], |prepared| {
                self.sample_prepared(r, prepared)
            })
    }
}

impl FootprintFilter {
    /// [`TextureFilter::sample`] once the texture's pyramid is at hand.
    fn sample_prepared(&self, r: &SampleRequest<'_>, prepared: &PreparedTexture) -> FilterSample {
        if self.kind == FilterKind::Stf {
            return stf_request(prepared.pyramid(), &self.options, r);
        }
        let gauss = self.options.pixel_filter == PixelFilter::Gauss;
        if !gauss || !self.kind.integrates_box() {
            let footprint = request_footprint(r);
            return self.filter_footprint(prepared, &footprint, r.binding.wrap_u, r.binding.wrap_v);
        }
        // Nested squares about the region's centre, each its own footprint, on one k.
        let (k_pixel, squares) = self.gauss_squares(r, prepared.pyramid().finest_level());
        let mut color = DVec4::ZERO;
        let mut stats = FilterStats::default();
        for square in squares {
            let s = self.filter_footprint_on(
                prepared,
                &square.footprint,
                r.binding.wrap_u,
                r.binding.wrap_v,
                Some(k_pixel),
            );
            color += s.color.as_dvec4() * square.weight;
            stats.add_weighted(&s.stats, square.weight as f32);
        }
        FilterSample {
            color: color.as_vec4(),
            stats,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_name_parses_back_to_its_kind_and_names_are_unique() {
        for &kind in FilterKind::ALL {
            assert_eq!(FilterKind::from_name(kind.name()), Some(kind));
            assert_eq!(kind.build().name(), kind.name());
        }
        let mut names: Vec<&str> = FilterKind::ALL.iter().map(|k| k.name()).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), FilterKind::ALL.len());
        assert_eq!(FilterKind::from_name("cells"), None);
    }

    #[test]
    fn the_point_kinds_look_up_the_footprint_centre() {
        let texture = Arc::new(crate::testing::random_texture(16, 8, 3));
        let prepared = PreparedTexture::new(Arc::clone(&texture));
        let wrap = WrapMode::Repeat;
        let mut rng = crate::testing::Lcg::new(11);
        for _ in 0..200 {
            let centre = DVec2::new(rng.next_f64() * 3.0 - 1.0, rng.next_f64() * 3.0 - 1.0);
            let axis_x = DVec2::new(rng.next_f64() * 0.2, rng.next_f64() * 0.05);
            let axis_y = DVec2::new(rng.next_f64() * 0.05, rng.next_f64() * 0.2);
            let footprint = Footprint::parallelogram(centre, axis_x, axis_y);
            let filter = |kind| FootprintFilter::new(kind, FilterOptions::default());
            let nearest =
                filter(FilterKind::Nearest).filter_footprint(&prepared, &footprint, wrap, wrap);
            assert_eq!(nearest.color, texture.nearest(centre, wrap, wrap));
            assert_eq!(nearest.stats.cells_read, 1);
            let bilinear =
                filter(FilterKind::Bilinear).filter_footprint(&prepared, &footprint, wrap, wrap);
            assert_eq!(bilinear.color, texture.bilinear(centre, wrap, wrap));
            assert_eq!(bilinear.stats.cells_read, 4);
        }
    }
}
