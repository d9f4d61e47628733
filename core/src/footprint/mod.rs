//! The pixel footprint: the quadrilateral in texture space that a pixel (or a coarse pass's
//! block) covers on the hit surface.
//!
//! The four corner rays of the pixel meet the plane of the hit triangle; the hit points'
//! barycentrics, extrapolated beyond the triangle where a corner falls outside it, give four
//! uv points through the triangle's (already KHR_texture_transform-ed) uvs. The uv map is
//! affine on the plane, so the quad is exactly the pixel's projection as long as all four
//! corners meet the plane in front of the camera.
//!
//! **Fallback** (never NaN): when a corner ray misses the plane (parallel to it, or meeting it
//! behind the camera, which happens for pixels that straddle a plane's horizon), the quad is
//! the parallelogram of the ray differentials at the centre hit, uv ± ½·∂uv/∂x ± ½·∂uv/∂y
//! (scaled by the block size), with its shorter axis grown until the ratio of the axes is at
//! most [`FALLBACK_MAX_ANISOTROPY`]. Every footprint is then limited to
//! [`MAX_FOOTPRINT_EXTENT_UV`] texture periods from its centre, so that the integrator's
//! fixed-point and wrap arithmetic stay in range. A degenerate triangle (no plane, or no uv
//! map) gives a point footprint at the hit uv, which the filters treat as a point lookup.
//!
//! All geometry here is f64: grazing corners reach thousands of texture periods, where f32
//! would lose the footprint's shape.

pub mod fragments;
pub mod lod;

use glam::{DVec2, DVec3, Vec3};

use crate::camera::Ray;
use crate::geometry::{Rect, polygon_area};

/// The largest axis ratio of a fallback (ray-differential) footprint: the shorter axis is
/// grown to at least 1/16 of the longer one, as GPUs and pbrt clamp anisotropy.
pub const FALLBACK_MAX_ANISOTROPY: f64 = 16.0;

/// How far (in unit uv, i.e. texture periods) a footprint corner may lie from its centre.
/// Beyond this the footprint is shrunk uniformly towards its centre: at 256 periods every
/// filter already returns the texture's mean to within its texel noise, and the bound keeps
/// coordinates far from where f64 and the integrator's 32-bit fixed point lose cells.
pub const MAX_FOOTPRINT_EXTENT_UV: f64 = 256.0;

/// How a footprint was obtained.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FootprintKind {
    /// All four corner rays met the triangle's plane in front of the camera: the exact
    /// projection of the pixel.
    Exact,
    /// A corner missed the plane: the parallelogram of the ray differentials at the centre
    /// hit, anisotropy clamped to [`FALLBACK_MAX_ANISOTROPY`].
    Differentials,
    /// The triangle is degenerate (zero area or no uv map): a point at the hit uv.
    Point,
    /// Given directly as a parallelogram (batch lookups from screen-space derivatives).
    Parallelogram,
}

/// A footprint's quad in the texels of one texture ([`Footprint::texel_quad`]), a type of
/// its own beside the unit-uv corners of [`Footprint::uv`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TexelQuad {
    /// The corners in texels (texel i spans [i, i+1)), in the order of the pixel corners:
    /// top-left, top-right, bottom-right, bottom-left.
    pub corners_texels: [DVec2; 4],
}

/// A pixel footprint: a quadrilateral in texture space, as plain data.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Footprint {
    /// The corners in unit uv (after KHR_texture_transform; may lie outside [0,1) where the
    /// wrap modes apply), in the order of the pixel corners: top-left, top-right,
    /// bottom-right, bottom-left.
    pub uv: [DVec2; 4],
    /// The uv of the centre ray's hit (inside the quad for exact footprints).
    pub centre_uv: DVec2,
    /// How the quad was found.
    pub kind: FootprintKind,
}

impl Footprint {
    /// A point footprint (zero area) at `uv`.
    pub fn point(uv: DVec2) -> Self {
        Self {
            uv: [uv; 4],
            centre_uv: uv,
            kind: FootprintKind::Point,
        }
    }

    /// This footprint, or the point footprint at its centre (at the origin if that is not
    /// finite either) when a corner is not finite: no filter can integrate over such a quad,
    /// so every filter first takes its footprint through here.
    pub fn finite_or_point(&self) -> Self {
        if self.uv.iter().all(|p| p.is_finite()) {
            *self
        } else {
            Self::point(if self.centre_uv.is_finite() {
                self.centre_uv
            } else {
                DVec2::ZERO
            })
        }
    }

    /// The parallelogram centre ± ½·`axis_x` ± ½·`axis_y` (the lookup form of OpenImageIO's
    /// and pbrt's texture calls, `axis_x` = (ds/dx, dt/dx), `axis_y` = (ds/dy, dt/dy)).
    /// Non-finite input gives a point footprint at the centre (or at the origin).
    pub fn parallelogram(centre_uv: DVec2, axis_x: DVec2, axis_y: DVec2) -> Self {
        if !centre_uv.is_finite() {
            return Self::point(DVec2::ZERO);
        }
        if !axis_x.is_finite() || !axis_y.is_finite() {
            return Self::point(centre_uv);
        }
        let (hx, hy) = (axis_x * 0.5, axis_y * 0.5);
        let f = Self {
            uv: [
                centre_uv - hx - hy,
                centre_uv + hx - hy,
                centre_uv + hx + hy,
                centre_uv - hx + hy,
            ],
            centre_uv,
            kind: FootprintKind::Parallelogram,
        };
        f.limited()
    }

    /// The quad in texels of a `width_px`×`height_px` texture (texel i spans [i, i+1)):
    /// [`Footprint::uv`] scaled by the size, as a [`TexelQuad`] so that the two kinds of
    /// corners cannot be mixed up.
    pub fn texel_quad(&self, width_px: u32, height_px: u32) -> TexelQuad {
        let s = DVec2::new(width_px as f64, height_px as f64);
        TexelQuad {
            corners_texels: self.uv.map(|p| p * s),
        }
    }

    /// The quad's signed area by the shoelace formula, made positive (unit uv²). Exact for
    /// any simple quad, convex or not.
    pub fn area_uv(&self) -> f64 {
        polygon_area(&self.uv).abs()
    }

    /// The axis-aligned bounding box in unit uv.
    pub fn bounding_box(&self) -> Rect {
        crate::geometry::bounding_box(&self.uv)
    }

    /// The footprint's two pixel axes in unit uv: the vectors between the midpoints of
    /// opposite edges, along the pixel's x (left → right) and y (top → bottom). For a
    /// parallelogram they are the two edge vectors (the screen-space derivatives).
    pub fn axes_uv(&self) -> (DVec2, DVec2) {
        let [tl, tr, br, bl] = self.uv;
        (((tr + br) - (tl + bl)) * 0.5, ((bl + br) - (tl + tr)) * 0.5)
    }

    /// The longer axis's length and the quad's width across it (area / longer length), in
    /// cells of a 2^level × 2^level grid: what mip-level selection looks at.
    pub fn major_minor_in_cells(&self, level: u32) -> (f64, f64) {
        let cells = (1u64 << level) as f64;
        let (a, b) = self.axes_uv();
        // One square root: √ is monotone and correctly rounded, so this is the longer
        // length to the bit.
        let major = a.length_squared().max(b.length_squared()).sqrt() * cells;
        let area = self.area_uv() * cells * cells;
        let minor = if major > 0.0 { area / major } else { 0.0 };
        (major, minor.min(major))
    }

    /// Shrinks the quad uniformly towards its centre so that no corner lies further than
    /// [`MAX_FOOTPRINT_EXTENT_UV`] from it on either axis.
    fn limited(mut self) -> Self {
        let reach = self
            .uv
            .iter()
            .map(|p| (*p - self.centre_uv).abs().max_element())
            .fold(0.0, f64::max);
        if reach > MAX_FOOTPRINT_EXTENT_UV {
            let s = MAX_FOOTPRINT_EXTENT_UV / reach;
            let c = self.centre_uv;
            self.uv = self.uv.map(|p| c + (p - c) * s);
        }
        self
    }

    /// Projects a pixel onto the hit triangle's plane (see the module docs).
    ///
    /// `corners` are the rays through the corners of the square region the sample stands for
    /// (a pixel, a coarse pass's block, or a sub-pixel square), top-left, top-right,
    /// bottom-right, bottom-left; `centre` is the ray that hit, `region_side_px` the side of
    /// that region in pixels (not necessarily whole); `positions` and `uvs` are the
    /// triangle's corners.
    /// Never returns a non-finite point.
    pub fn project(
        corners: &[Ray; 4],
        centre: &Ray,
        region_side_px: f64,
        positions: [Vec3; 3],
        uvs: [DVec2; 3],
        hit_uv: DVec2,
    ) -> Self {
        let hit_uv = if hit_uv.is_finite() {
            hit_uv
        } else {
            DVec2::ZERO
        };
        let Some(map) = PlaneUvMap::new(positions, uvs) else {
            return Self::point(hit_uv);
        };
        let centre_uv = map
            .intersect(centre)
            .map(|(_, uv)| uv)
            .filter(|uv| uv.is_finite())
            .unwrap_or(hit_uv);
        let mut uv = [DVec2::ZERO; 4];
        let mut exact = true;
        for (out, ray) in uv.iter_mut().zip(corners) {
            match map.intersect(ray) {
                Some((_, p)) if p.is_finite() => *out = p,
                _ => {
                    exact = false;
                    break;
                }
            }
        }
        if exact {
            return Self {
                uv,
                centre_uv,
                kind: FootprintKind::Exact,
            }
            .limited();
        }
        // Ray differentials at the centre hit. The corner rays' directions are affine in the
        // pixel position, so their differences give the direction's derivatives per pixel.
        let dir = |r: &Ray| r.direction.as_dvec3();
        let side = if region_side_px > 0.0 {
            region_side_px
        } else {
            1.0
        };
        let ddx = (dir(&corners[1]) - dir(&corners[0])) / side;
        let ddy = (dir(&corners[3]) - dir(&corners[0])) / side;
        let Some((dx, dy)) = map.uv_derivatives(centre, ddx, ddy) else {
            return Self::point(centre_uv);
        };
        let (mut ax, mut ay) = (dx * side, dy * side);
        clamp_anisotropy(&mut ax, &mut ay, FALLBACK_MAX_ANISOTROPY);
        let mut f = Self::parallelogram(centre_uv, ax, ay);
        f.kind = FootprintKind::Differentials;
        f
    }
}

/// Grows the shorter of two axes so that longer / shorter ≤ `max_anisotropy` (pbrt's
/// clamp), keeping its direction; a zero shorter axis is given the perpendicular direction.
pub fn clamp_anisotropy(a: &mut DVec2, b: &mut DVec2, max_anisotropy: f64) {
    let (la, lb) = (a.length(), b.length());
    let (long, short, l_long, l_short) = if la >= lb {
        (*a, b, la, lb)
    } else {
        (*b, a, lb, la)
    };
    let want = l_long / max_anisotropy;
    if l_short < want {
        *short = if l_short > 0.0 {
            *short * (want / l_short)
        } else {
            long.perp() / max_anisotropy
        };
    }
}

/// The affine map from the triangle's plane to uv, in f64.
struct PlaneUvMap {
    p0: DVec3,
    normal: DVec3,
    /// Dual basis: barycentric b1 = dual1 · (p − p0), b2 = dual2 · (p − p0).
    dual1: DVec3,
    dual2: DVec3,
    uv0: DVec2,
    duv1: DVec2,
    duv2: DVec2,
}

impl PlaneUvMap {
    fn new(positions: [Vec3; 3], uvs: [DVec2; 3]) -> Option<Self> {
        let [p0, p1, p2] = positions.map(|p| p.as_dvec3());
        let (e1, e2) = (p1 - p0, p2 - p0);
        let normal = e1.cross(e2);
        let (d00, d01, d11) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
        let det = d00 * d11 - d01 * d01;
        // Relative test: a sliver whose area is below f64 noise has no usable plane.
        let usable =
            det > 1e-24 * d00 * d11 && det.is_finite() && uvs.iter().all(|u| u.is_finite());
        if !usable {
            return None;
        }
        let dual1 = (e1 * d11 - e2 * d01) / det;
        let dual2 = (e2 * d00 - e1 * d01) / det;
        Some(Self {
            p0,
            normal,
            dual1,
            dual2,
            uv0: uvs[0],
            duv1: uvs[1] - uvs[0],
            duv2: uvs[2] - uvs[0],
        })
    }

    fn uv_at(&self, p: DVec3) -> DVec2 {
        let w = p - self.p0;
        self.uv0 + self.duv1 * self.dual1.dot(w) + self.duv2 * self.dual2.dot(w)
    }

    /// The ray's parameter and uv where it meets the plane, if it does so in front of its
    /// origin.
    fn intersect(&self, ray: &Ray) -> Option<(f64, DVec2)> {
        let (o, d) = (ray.origin.as_dvec3(), ray.direction.as_dvec3());
        let denom = self.normal.dot(d);
        let t = self.normal.dot(self.p0 - o) / denom;
        // A ray nearly parallel to the plane meets it absurdly far away; the limit keeps the
        // uv finite and sends such corners to the fallback (t of 1e12 image-plane units).
        (t > 0.0 && t < 1e12).then(|| (t, self.uv_at(o + d * t)))
    }

    /// ∂uv/∂x and ∂uv/∂y at the centre ray's hit, for direction derivatives `ddx`, `ddy`.
    fn uv_derivatives(&self, centre: &Ray, ddx: DVec3, ddy: DVec3) -> Option<(DVec2, DVec2)> {
        let (t, _) = self.intersect(centre)?;
        let d = centre.direction.as_dvec3();
        let nd = self.normal.dot(d);
        // P(x) = o + t(x)·d(x) with t = n·(p0 − o)/(n·d): dP/dx = t·(d' − d·(n·d')/(n·d)).
        let dp = |dd: DVec3| (dd - d * (self.normal.dot(dd) / nd)) * t;
        let map = |v: DVec3| self.duv1 * self.dual1.dot(v) + self.duv2 * self.dual2.dot(v);
        let (dx, dy) = (map(dp(ddx)), map(dp(ddy)));
        (dx.is_finite() && dy.is_finite()).then_some((dx, dy))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ray(o: [f32; 3], d: [f32; 3]) -> Ray {
        Ray {
            origin: Vec3::from(o),
            direction: Vec3::from(d),
        }
    }

    /// A unit ground triangle pair's plane y = 0 with uv = (x, z).
    fn ground() -> ([Vec3; 3], [DVec2; 3]) {
        (
            [Vec3::ZERO, Vec3::X, Vec3::Z],
            [DVec2::ZERO, DVec2::X, DVec2::Y],
        )
    }

    #[test]
    fn looking_straight_down_gives_the_pixel_square() {
        let (p, uv) = ground();
        // Camera at height 1 looking down, corner directions spanning 0.1 × 0.1 at y = 0.
        let o = [0.5, 1.0, 0.5];
        let corners = [
            ray(o, [-0.05, -1.0, -0.05]),
            ray(o, [0.05, -1.0, -0.05]),
            ray(o, [0.05, -1.0, 0.05]),
            ray(o, [-0.05, -1.0, 0.05]),
        ];
        let f = Footprint::project(
            &corners,
            &ray(o, [0.0, -1.0, 0.0]),
            1.0,
            p,
            uv,
            DVec2::splat(0.5),
        );
        assert_eq!(f.kind, FootprintKind::Exact);
        assert!((f.area_uv() - 0.01).abs() < 1e-7, "{}", f.area_uv());
        assert!((f.centre_uv - DVec2::splat(0.5)).length() < 1e-7);
        let b = f.bounding_box();
        assert!((b.u_min - 0.45).abs() < 1e-7 && (b.v_max - 0.55).abs() < 1e-7);
        let (major, minor) = f.major_minor_in_cells(4);
        assert!((major - 1.6).abs() < 1e-5 && (minor - 1.6).abs() < 1e-5);
        assert_eq!(f.texel_quad(16, 32).corners_texels[0].y, f.uv[0].y * 32.0);
    }

    #[test]
    fn corners_past_the_horizon_fall_back_to_clamped_differentials() {
        let (p, uv) = ground();
        let o = [0.0, 1.0, 0.0];
        // The top corners point above the horizon and never meet the ground.
        let corners = [
            ray(o, [-0.01, 0.01, -1.0]),
            ray(o, [0.01, 0.01, -1.0]),
            ray(o, [0.01, -0.01, -1.0]),
            ray(o, [-0.01, -0.01, -1.0]),
        ];
        let centre = ray(o, [0.0, -0.001, -1.0]);
        let f = Footprint::project(&corners, &centre, 1.0, p, uv, DVec2::ZERO);
        assert_eq!(f.kind, FootprintKind::Differentials);
        assert!(f.uv.iter().all(|q| q.is_finite()));
        let (a, b) = f.axes_uv();
        let ratio = a.length().max(b.length()) / a.length().min(b.length());
        assert!(ratio <= FALLBACK_MAX_ANISOTROPY * (1.0 + 1e-9), "{ratio}");
        assert!(f.area_uv() > 0.0);
        for q in f.uv {
            assert!((q - f.centre_uv).abs().max_element() <= MAX_FOOTPRINT_EXTENT_UV * 1.0001);
        }
    }

    #[test]
    fn degenerate_triangles_and_nan_input_give_points_never_nan() {
        let o = [0.0, 1.0, 0.0];
        let corners = [ray(o, [0.0, -1.0, 0.0]); 4];
        let centre = corners[0];
        let line = [Vec3::ZERO, Vec3::X, Vec3::X * 2.0];
        let f = Footprint::project(&corners, &centre, 1.0, line, ground().1, DVec2::splat(0.3));
        assert_eq!(f.kind, FootprintKind::Point);
        assert_eq!(f.area_uv(), 0.0);
        let nan_uv = [DVec2::NAN, DVec2::ZERO, DVec2::ONE];
        let f = Footprint::project(&corners, &centre, 1.0, ground().0, nan_uv, DVec2::NAN);
        assert!(f.uv.iter().all(|q| q.is_finite()));
        // All uvs equal: a plane exists but the map collapses to a point.
        let same = [DVec2::splat(0.25); 3];
        let f = Footprint::project(&corners, &centre, 1.0, ground().0, same, DVec2::ZERO);
        assert_eq!(f.area_uv(), 0.0);
        assert!(f.uv.iter().all(|q| *q == DVec2::splat(0.25)));
        let f = Footprint::parallelogram(DVec2::ONE, DVec2::NAN, DVec2::X);
        assert_eq!(f.kind, FootprintKind::Point);
    }

    #[test]
    fn parallelogram_has_the_derivatives_as_axes_and_their_cross_as_area() {
        let f = Footprint::parallelogram(
            DVec2::new(0.5, 0.5),
            DVec2::new(0.1, 0.02),
            DVec2::new(-0.01, 0.05),
        );
        let (a, b) = f.axes_uv();
        assert!((a - DVec2::new(0.1, 0.02)).length() < 1e-12);
        assert!((b - DVec2::new(-0.01, 0.05)).length() < 1e-12);
        assert!((f.area_uv() - (0.1 * 0.05 + 0.02 * 0.01)).abs() < 1e-12);
        let mut a = DVec2::new(10.0, 0.0);
        let mut b = DVec2::ZERO;
        clamp_anisotropy(&mut a, &mut b, 8.0);
        assert!((b.length() - 1.25).abs() < 1e-12 && a.dot(b).abs() < 1e-12);
    }
}
