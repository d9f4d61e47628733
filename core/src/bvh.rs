//! The bounding volume hierarchy over all triangles of a scene (obvhs' compressed wide BVH),
//! closest hit with barycentrics, and the alpha-mask skip.
//!
//! Barycentrics come from our own Möller–Trumbore test rather than obvhs'
//! `Triangle::compute_barycentric`, which divides by the normalised normal and so scales u and
//! v wrongly (see docs/toolchain notes). The same test is used by the brute-force loop, so the
//! two can be compared exactly.

use std::time::Instant;

use glam::{Vec2, Vec3, Vec3A};
use obvhs::BvhBuildParams;
use obvhs::cwbvh::CwBvh;
use obvhs::ray::RayHit;

use crate::camera::Ray;
use crate::scene::{Scene, is_within_range};

// `Hit` and `TriangleRef` live with the scene they index (so `scene` does not depend on
// `bvh`); they are re-exported here, where the tracer produces them.
pub use crate::scene::{Hit, TriangleRef};

/// A triangle prepared for intersection: one corner and two edges.
#[derive(Clone, Copy, Debug)]
struct PreparedTriangle {
    v0: Vec3A,
    e1: Vec3A,
    e2: Vec3A,
}

impl PreparedTriangle {
    fn new([a, b, c]: [Vec3; 3]) -> Self {
        let v0 = Vec3A::from(a);
        Self {
            v0,
            e1: Vec3A::from(b) - v0,
            e2: Vec3A::from(c) - v0,
        }
    }

    /// Möller–Trumbore: `Some((t, u, v, front_facing))` for a hit with `t_min < t < t_max`,
    /// where u and v are the weights of the second and third corner. Both faces are hit; the
    /// determinant's sign tells which (it is −d · (e1 × e2), positive for a front face).
    #[inline(always)]
    fn intersect(
        &self,
        origin: Vec3A,
        direction: Vec3A,
        t_min: f32,
        t_max: f32,
    ) -> Option<(f32, f32, f32, bool)> {
        let p = direction.cross(self.e2);
        let det = self.e1.dot(p);
        // A zero determinant is a ray parallel to the plane (or a degenerate triangle): there
        // is no single hit point, so it counts as a miss.
        if det == 0.0 || !det.is_finite() {
            return None;
        }
        let inv_det = 1.0 / det;
        let s = origin - self.v0;
        let u = s.dot(p) * inv_det;
        if !(0.0..=1.0).contains(&u) {
            return None;
        }
        let q = s.cross(self.e1);
        let v = direction.dot(q) * inv_det;
        if v < 0.0 || u + v > 1.0 {
            return None;
        }
        let t = self.e2.dot(q) * inv_det;
        (t > t_min && t < t_max).then_some((t, u, v, det > 0.0))
    }
}

/// The BVH with its triangles stored in the BVH's leaf order.
pub struct Bvh {
    bvh: Option<CwBvh>,
    triangles: Vec<PreparedTriangle>,
    refs: Vec<TriangleRef>,
    triangle_count: usize,
    build_secs: f64,
    /// [`Scene::needs_any_hit_test`] of the scene built from, asked once instead of per ray.
    needs_any_hit_test: bool,
}

impl std::fmt::Debug for Bvh {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Bvh")
            .field("triangle_count", &self.triangle_count)
            .field("nodes", &self.bvh.as_ref().map_or(0, |b| b.nodes.len()))
            .field("build_secs", &self.build_secs)
            .finish()
    }
}

/// Rays start this far (relative to the direction's length) in front of their origin, so a
/// camera placed exactly on a surface does not see it.
const T_MIN: f32 = 1e-6;

impl Bvh {
    /// Builds the BVH over every triangle of `scene`; triangles with a corner that fails
    /// [`is_within_range`] are left out (they can never be hit).
    pub fn build(scene: &Scene) -> Self {
        let start = Instant::now();
        let mut refs = Vec::with_capacity(scene.triangle_count());
        let mut tris = Vec::with_capacity(scene.triangle_count());
        for (m, mesh) in scene.meshes.iter().enumerate() {
            for t in 0..mesh.triangles.len() as u32 {
                let corners = mesh.triangle_positions(t);
                // Non-finite or huge vertices would poison the BVH bounds and costs; such
                // triangles are dropped.
                if corners.iter().all(|&p| is_within_range(p)) {
                    refs.push(TriangleRef {
                        mesh: m as u32,
                        triangle: t,
                    });
                    tris.push(corners);
                }
            }
        }
        let triangle_count = tris.len();
        if tris.is_empty() {
            return Self {
                bvh: None,
                triangles: Vec::new(),
                refs,
                triangle_count,
                build_secs: start.elapsed().as_secs_f64(),
                needs_any_hit_test: scene.needs_any_hit_test(),
            };
        }
        let obvhs_tris: Vec<obvhs::triangle::Triangle> = tris
            .iter()
            .map(|&[a, b, c]| obvhs::triangle::Triangle {
                v0: a.into(),
                v1: b.into(),
                v2: c.into(),
            })
            .collect();
        // This is obvhs' `build_cwbvh_from_tris` without its debug-build validation, which
        // asserts on tolerances that a 400 m ground plane can exceed and is slow in tests.
        let config = BvhBuildParams::medium_build();
        let mut bvh2 = obvhs::ploc::PlocBuilder::with_capacity(obvhs_tris.len()).build(
            config.ploc_search_distance,
            &obvhs_tris,
            (0..obvhs_tris.len() as u32).collect(),
            config.sort_precision,
            config.search_depth_threshold,
        );
        obvhs::bvh2::reinsertion::ReinsertionOptimizer::default().run(
            &mut bvh2,
            config.reinsertion_batch_ratio,
            None,
        );
        let cwbvh = obvhs::cwbvh::bvh2_to_cwbvh::bvh2_to_cwbvh(
            &bvh2,
            config.max_prims_per_leaf.clamp(1, 3),
            true,
            false,
        );
        // Store triangles in leaf order so the traversal reads them sequentially instead of
        // through `primitive_indices`.
        let triangles = cwbvh
            .primitive_indices
            .iter()
            .map(|&i| PreparedTriangle::new(tris[i as usize]))
            .collect();
        let refs = cwbvh
            .primitive_indices
            .iter()
            .map(|&i| refs[i as usize])
            .collect();
        Self {
            bvh: Some(cwbvh),
            triangles,
            refs,
            triangle_count,
            build_secs: start.elapsed().as_secs_f64(),
            needs_any_hit_test: scene.needs_any_hit_test(),
        }
    }

    /// How many triangles the BVH holds.
    pub fn triangle_count(&self) -> usize {
        self.triangle_count
    }

    /// Wall-clock time the build took, in seconds.
    pub fn build_secs(&self) -> f64 {
        self.build_secs
    }

    /// The closest hit of `ray` that `scene` (the scene the BVH was built from, with the same
    /// materials) lets through: holes of alpha-masked materials and the back faces of
    /// single-sided materials are skipped, as glTF renders them.
    #[inline]
    pub fn closest_hit(&self, scene: &Scene, ray: &Ray) -> Option<Hit> {
        if self.needs_any_hit_test {
            self.closest_hit_where(ray, |hit| scene.is_visible(hit))
        } else {
            self.closest_hit_where(ray, |_| true)
        }
    }

    /// The closest hit of `ray` among the hits that `accept` accepts (the any-hit test:
    /// a rejected hit is passed through as if the triangle were not there).
    pub fn closest_hit_where(
        &self,
        ray: &Ray,
        mut accept: impl FnMut(&Hit) -> bool,
    ) -> Option<Hit> {
        let bvh = self.bvh.as_ref()?;
        if !ray.origin.is_finite() || !ray.direction.is_finite() || ray.direction == Vec3::ZERO {
            return None;
        }
        let origin = Vec3A::from(ray.origin);
        let direction = Vec3A::from(ray.direction);
        let mut best: Option<Hit> = None;
        let mut hit = RayHit::none();
        let o_ray = obvhs::ray::Ray::new(origin, direction, T_MIN, f32::INFINITY);
        bvh.ray_traverse(o_ray, &mut hit, |r, id| {
            let Some((t, u, v, front_facing)) =
                self.triangles[id].intersect(origin, direction, r.tmin, r.tmax)
            else {
                return f32::INFINITY;
            };
            let candidate = Hit {
                triangle: self.refs[id],
                t,
                barycentric: Vec2::new(u, v),
                front_facing,
            };
            if accept(&candidate) {
                best = Some(candidate);
                t
            } else {
                f32::INFINITY
            }
        });
        best
    }

    /// The closest hit by testing every triangle, for checking the BVH. Same intersection
    /// test and same `accept` rule as [`Bvh::closest_hit_where`].
    pub fn closest_hit_brute_force(
        &self,
        ray: &Ray,
        mut accept: impl FnMut(&Hit) -> bool,
    ) -> Option<Hit> {
        if !ray.origin.is_finite() || !ray.direction.is_finite() || ray.direction == Vec3::ZERO {
            return None;
        }
        let origin = Vec3A::from(ray.origin);
        let direction = Vec3A::from(ray.direction);
        let mut best: Option<Hit> = None;
        for (i, tri) in self.triangles.iter().enumerate() {
            let t_max = best.map_or(f32::INFINITY, |b| b.t);
            if let Some((t, u, v, front_facing)) = tri.intersect(origin, direction, T_MIN, t_max) {
                let candidate = Hit {
                    triangle: self.refs[i],
                    t,
                    barycentric: Vec2::new(u, v),
                    front_facing,
                };
                if accept(&candidate) {
                    best = Some(candidate);
                }
            }
        }
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{Mesh, Scene};
    use proptest::prelude::*;

    /// A scene of `n` random triangles in the cube [−1, 1]³, from the workspace's
    /// deterministic generator so the property test shrinks over the seed.
    fn soup(seed: u64, n: usize, double_sided: bool) -> Scene {
        let mut rng = crate::testing::Lcg::new(seed);
        let mut next = || rng.next_f32() * 2.0 - 1.0;
        let mut mesh = Mesh::default();
        for i in 0..n as u32 {
            let c = Vec3::new(next(), next(), next());
            for _ in 0..3 {
                mesh.positions
                    .push(c + Vec3::new(next(), next(), next()) * 0.3);
            }
            mesh.triangles.push([3 * i, 3 * i + 1, 3 * i + 2]);
        }
        Scene {
            meshes: vec![mesh],
            materials: vec![crate::scene::Material {
                double_sided,
                ..Default::default()
            }],
            ..Default::default()
        }
    }

    #[test]
    fn corners_near_f32_max_are_dropped_not_a_broken_bvh() {
        // The glTF fuzzer's scene: ordinary triangles beside ones reaching 1e37, which made
        // obvhs' costs infinite and tripped its CWBVH conversion.
        let mut scene = soup(7, 64, true);
        let mesh = &mut scene.meshes[0];
        for (i, far) in [1e37f32, 1.3e18, -7e36].into_iter().enumerate() {
            let base = mesh.positions.len() as u32;
            mesh.positions.extend([
                Vec3::new(far, 0.0, 0.1 * i as f32),
                Vec3::new(0.0, far, 0.0),
                Vec3::new(0.0, 0.0, far),
            ]);
            mesh.triangles.push([base, base + 1, base + 2]);
        }
        let bvh = Bvh::build(&scene);
        assert_eq!(
            bvh.triangle_count(),
            64,
            "the three far triangles are left out"
        );
        let cam = crate::camera::Camera::look_at(Vec3::new(0.0, 0.0, 4.0), Vec3::ZERO, 0.9, 1.0);
        for y in 0..16 {
            for x in 0..16 {
                let ray = cam.ray_through(x as f32 + 0.5, y as f32 + 0.5, 16, 16);
                let fast = bvh.closest_hit(&scene, &ray);
                let slow = bvh.closest_hit_brute_force(&ray, |_| true);
                assert!(same_hit(fast, slow), "pixel {x},{y}: {fast:?} vs {slow:?}");
            }
        }
    }

    fn same_hit(a: Option<Hit>, b: Option<Hit>) -> bool {
        match (a, b) {
            (None, None) => true,
            // Two triangles can tie at a shared edge; the distances must still agree.
            (Some(a), Some(b)) => {
                a.triangle == b.triangle && a == b || (a.t - b.t).abs() <= 1e-5 * a.t.max(1.0)
            }
            _ => false,
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(48))]
        #[test]
        fn bvh_matches_brute_force_on_random_rays(
            seed in any::<u64>(),
            n in 1usize..300,
            double_sided in any::<bool>(),
            rays in prop::collection::vec(
                (prop::array::uniform3(-2.0f32..2.0), prop::array::uniform3(-1.0f32..1.0)), 64),
        ) {
            let scene = soup(seed, n, double_sided);
            let bvh = Bvh::build(&scene);
            prop_assert_eq!(bvh.triangle_count(), n);
            for (o, d) in rays {
                let ray = Ray { origin: Vec3::from(o), direction: Vec3::from(d) };
                let fast = bvh.closest_hit(&scene, &ray);
                let slow = bvh.closest_hit_brute_force(&ray, |h| scene.is_visible(h));
                prop_assert!(same_hit(fast, slow), "ray {:?}: bvh {:?} brute {:?}", ray, fast, slow);
            }
            // A ray aimed straight at a triangle's centroid must hit something, so the test
            // cannot pass on rays that all miss.
            let [a, b, c] = scene.meshes[0].triangle_positions(0);
            let centroid = (a + b + c) / 3.0;
            let aimed = Ray { origin: centroid + Vec3::new(0.1, 0.2, 5.0), direction: centroid - (centroid + Vec3::new(0.1, 0.2, 5.0)) };
            let aimed_fast = bvh.closest_hit_where(&aimed, |_| true);
            prop_assert!(aimed_fast.is_some());
            prop_assert!(same_hit(aimed_fast, bvh.closest_hit_brute_force(&aimed, |_| true)));
        }
    }

    #[test]
    fn random_rays_into_builtin_scenes_agree_and_mostly_hit() {
        for name in crate::scene::BUILTIN_NAMES {
            let scene = Scene::load(&format!("builtin:{name}")).unwrap();
            let bvh = Bvh::build(&scene);
            let cam = scene.camera(0, 16.0 / 9.0).unwrap();
            let mut hits = 0;
            for j in 0..24 {
                for i in 0..40 {
                    let ray = cam.ray_through(i as f32 * 4.0 + 0.3, j as f32 * 3.7 + 0.2, 160, 90);
                    let accept = |h: &Hit| scene.is_visible(h);
                    let fast = bvh.closest_hit(&scene, &ray);
                    let slow = bvh.closest_hit_brute_force(&ray, accept);
                    assert!(same_hit(fast, slow), "{name} {ray:?}: {fast:?} vs {slow:?}");
                    hits += fast.is_some() as usize;
                }
            }
            assert!(hits > 96, "{name}: only {hits} of 960 rays hit");
        }
    }

    #[test]
    fn barycentrics_reconstruct_the_hit_point() {
        let mesh = Mesh {
            positions: vec![
                Vec3::new(0.0, 0.0, 0.0),
                Vec3::new(2.0, 0.0, 0.0),
                Vec3::new(0.0, 4.0, 0.0),
            ],
            triangles: vec![[0, 1, 2]],
            ..Default::default()
        };
        let scene = Scene {
            meshes: vec![mesh],
            materials: vec![Default::default()],
            ..Default::default()
        };
        let bvh = Bvh::build(&scene);
        let ray = Ray {
            origin: Vec3::new(0.5, 1.0, 3.0),
            direction: Vec3::new(0.0, 0.0, -2.0),
        };
        let hit = bvh.closest_hit(&scene, &ray).unwrap();
        assert!((hit.t - 1.5).abs() < 1e-6);
        assert!(
            (hit.barycentric - Vec2::new(0.25, 0.25)).length() < 1e-6,
            "{:?}",
            hit.barycentric
        );
        // Behind the origin and parallel rays miss.
        assert!(
            bvh.closest_hit(
                &scene,
                &Ray {
                    origin: Vec3::new(0.5, 1.0, -3.0),
                    direction: Vec3::NEG_Z
                }
            )
            .is_none()
        );
        assert!(
            bvh.closest_hit(
                &scene,
                &Ray {
                    origin: Vec3::new(0.5, 1.0, 1.0),
                    direction: Vec3::X
                }
            )
            .is_none()
        );
        assert!(hit.front_facing);
        // Seen from behind, the single-sided default material lets the ray through.
        let behind = Ray {
            origin: Vec3::new(0.5, 1.0, -3.0),
            direction: Vec3::Z,
        };
        assert!(bvh.closest_hit(&scene, &behind).is_none());
        let back = bvh.closest_hit_where(&behind, |_| true).unwrap();
        assert!(!back.front_facing);
        let empty = Bvh::build(&Scene::default());
        assert!(empty.closest_hit(&Scene::default(), &ray).is_none());
    }

    #[test]
    fn alpha_masked_holes_are_skipped() {
        // The room's grille stands in front of the back wall: a ray through a hole must reach
        // the wall, a ray through the frame must stop at the grille. At y = 1.078 the rays
        // cross the centre row of a line of holes (v = 0.5625, texel row 144 of 256).
        let scene = Scene::load("builtin:room").unwrap();
        let bvh = Bvh::build(&scene);
        let grille = scene
            .meshes
            .iter()
            .position(|m| m.name == "grille")
            .unwrap() as u32;
        let mut through = 0;
        let mut stopped = 0;
        for i in 0..64 {
            let x = 0.7 + 1.6 * (i as f32 + 0.5) / 64.0;
            let ray = Ray {
                origin: Vec3::new(x, 1.078, 0.0),
                direction: Vec3::NEG_Z,
            };
            let hit = bvh.closest_hit(&scene, &ray).unwrap();
            let unmasked = bvh.closest_hit_where(&ray, |_| true).unwrap();
            assert_eq!(
                unmasked.triangle.mesh, grille,
                "without the mask every ray stops"
            );
            if hit.triangle.mesh == grille {
                stopped += 1;
            } else {
                through += 1;
                assert!(hit.t > unmasked.t);
            }
        }
        assert!(
            through > 10 && stopped > 10,
            "through {through}, stopped {stopped}"
        );
    }
}
