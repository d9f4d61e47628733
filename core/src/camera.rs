//! The pinhole perspective camera, as plain data, with orbit and fly updates as pure
//! functions (the viewer calls them with mouse and key deltas and keeps the result).

use glam::{Mat4, Vec3};

/// A ray in world space. `direction` need not be unit length; hit distances are measured in
/// multiples of it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    /// Start point.
    pub origin: Vec3,
    /// Direction.
    pub direction: Vec3,
}

impl Ray {
    /// The point at parameter `t`.
    #[inline]
    pub fn at(&self, t: f32) -> Vec3 {
        self.origin + self.direction * t
    }
}

/// A pinhole camera: where it is, what it looks at, which way is up, how wide it sees.
#[derive(Clone, Debug, PartialEq)]
pub struct Camera {
    /// Eye position in world space.
    pub position: Vec3,
    /// The point looked at; orbiting turns around it.
    pub target: Vec3,
    /// Approximate up direction (made orthogonal to the view direction when used).
    pub up: Vec3,
    /// Vertical field of view in radians.
    pub vertical_fov_rad: f32,
    /// Width / height of the image plane.
    pub aspect: f32,
}

/// The smallest angle between the view direction and the up vector that orbiting or flying
/// may reach, so the view basis never degenerates.
const MIN_POLE_ANGLE_RAD: f32 = 0.01;

impl Camera {
    /// A camera at `position` looking at `target`, +Y up.
    pub fn look_at(position: Vec3, target: Vec3, vertical_fov_rad: f32, aspect: f32) -> Self {
        Self {
            position,
            target,
            up: Vec3::Y,
            vertical_fov_rad,
            aspect,
        }
    }

    /// The same camera with another aspect ratio (the image size decides it at render time).
    pub fn with_aspect(mut self, aspect: f32) -> Self {
        self.aspect = aspect;
        self
    }

    /// A camera that frames the box `lo..hi` from the front and slightly above, so the whole
    /// box is visible at the given field of view and aspect.
    pub fn frame_bounds(lo: Vec3, hi: Vec3, vertical_fov_rad: f32, aspect: f32) -> Self {
        let centre = (lo + hi) * 0.5;
        let radius = ((hi - lo).length() * 0.5).max(1e-3);
        // The bounding sphere fits when its radius subtends half the narrower field of view.
        let half_fov_horizontal = ((vertical_fov_rad * 0.5).tan() * aspect).atan();
        let half_fov = (vertical_fov_rad * 0.5).min(half_fov_horizontal);
        let distance = radius / half_fov.sin().max(1e-3);
        let direction = Vec3::new(0.35, 0.45, 1.0).normalize();
        Self::look_at(
            centre + direction * distance,
            centre,
            vertical_fov_rad,
            aspect,
        )
    }

    /// Unit view direction.
    pub fn forward(&self) -> Vec3 {
        (self.target - self.position).normalize_or(Vec3::NEG_Z)
    }

    /// The orthonormal camera basis (right, up, back) in world space, with back = −forward,
    /// as in glTF cameras which look down their −Z.
    pub fn basis(&self) -> (Vec3, Vec3, Vec3) {
        let back = -self.forward();
        let mut right = self.up.cross(back);
        if right.length_squared() < 1e-12 {
            // Looking straight along `up`: any perpendicular right vector will do.
            right = back.any_orthonormal_vector();
        }
        let right = right.normalize();
        let up = back.cross(right);
        (right, up, back)
    }

    /// The matrix taking camera-space points (x right, y up, looking down −z) to world space.
    pub fn world_from_camera(&self) -> Mat4 {
        let (right, up, back) = self.basis();
        Mat4::from_cols(
            right.extend(0.0),
            up.extend(0.0),
            back.extend(0.0),
            self.position.extend(1.0),
        )
    }

    /// The ray through the image point (`x_px`, `y_px`) of a `width_px`×`height_px` image,
    /// in continuous pixel coordinates: (0, 0) is the top-left corner of the top-left pixel,
    /// pixel (i, j) spans [i, i+1) × [j, j+1) and its centre is (i + 0.5, j + 0.5). The
    /// direction is not normalised: it reaches the image plane at distance 1.
    #[inline]
    pub fn ray_through(&self, x_px: f32, y_px: f32, width_px: u32, height_px: u32) -> Ray {
        self.rays(width_px, height_px).ray(x_px, y_px)
    }

    /// The ray generator for an image of `width_px` × `height_px`: the basis and the
    /// image plane's extents computed once, for the inner loops (a `tan` and two
    /// normalisations per ray were 3 % of a frame).
    pub fn rays(&self, width_px: u32, height_px: u32) -> RayGenerator {
        let (right, up, back) = self.basis();
        let half_h = (self.vertical_fov_rad * 0.5).tan();
        // The image's aspect wins over the stored one, so the pixels stay square.
        let half_w = half_h * width_px as f32 / height_px.max(1) as f32;
        RayGenerator {
            origin: self.position,
            right_per_px: right * (2.0 * half_w / width_px.max(1) as f32),
            down_per_px: up * (-2.0 * half_h / height_px.max(1) as f32),
            top_left: right * -half_w + up * half_h - back,
        }
    }

    /// The rays through the four corners of pixel (`x`, `y`), in the order top-left,
    /// top-right, bottom-right, bottom-left. With `block_px` > 1 the corners are those of the
    /// block of that many pixels starting at (`x`, `y`) (coarse passes shade one ray per
    /// block, and the footprint must cover the whole block).
    pub fn pixel_corner_rays(
        &self,
        x: u32,
        y: u32,
        block_px: u32,
        width_px: u32,
        height_px: u32,
    ) -> [Ray; 4] {
        self.rays(width_px, height_px)
            .square_corners(glam::Vec2::new(x as f32, y as f32), block_px as f32)
    }
}

/// A camera's primary rays for one image size (see [`Camera::rays`]): a pixel position maps
/// linearly to a direction on the image plane at distance 1.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RayGenerator {
    origin: Vec3,
    right_per_px: Vec3,
    down_per_px: Vec3,
    top_left: Vec3,
}

impl RayGenerator {
    /// The ray through (`x_px`, `y_px`) in continuous pixel coordinates, as
    /// [`Camera::ray_through`] describes them.
    #[inline]
    pub fn ray(&self, x_px: f32, y_px: f32) -> Ray {
        Ray {
            origin: self.origin,
            direction: self.top_left + self.right_per_px * x_px + self.down_per_px * y_px,
        }
    }

    /// The rays through the corners of the square of side `side_px` whose top-left corner
    /// is `origin_px`: top-left, top-right, bottom-right, bottom-left.
    #[inline]
    pub fn square_corners(&self, origin_px: glam::Vec2, side_px: f32) -> [Ray; 4] {
        let (x0, y0) = (origin_px.x, origin_px.y);
        let (x1, y1) = (x0 + side_px, y0 + side_px);
        [
            self.ray(x0, y0),
            self.ray(x1, y0),
            self.ray(x1, y1),
            self.ray(x0, y1),
        ]
    }
}

/// Orbits the camera around its target: `yaw_rad` turns around the world up (+Y, positive is
/// counter-clockwise seen from above), `pitch_rad` raises the eye (positive looks down more).
/// The distance to the target is kept and the pitch stops short of the poles.
pub fn orbit(camera: &Camera, yaw_rad: f32, pitch_rad: f32) -> Camera {
    let offset = camera.position - camera.target;
    let distance = offset.length();
    if distance < 1e-6 {
        return camera.clone();
    }
    let dir = offset / distance;
    let yaw = dir.z.atan2(dir.x) - yaw_rad;
    let polar = dir.y.clamp(-1.0, 1.0).acos() - pitch_rad;
    let polar = polar.clamp(
        MIN_POLE_ANGLE_RAD,
        std::f32::consts::PI - MIN_POLE_ANGLE_RAD,
    );
    let new_dir = Vec3::new(
        polar.sin() * yaw.cos(),
        polar.cos(),
        polar.sin() * yaw.sin(),
    );
    Camera {
        position: camera.target + new_dir * distance,
        up: Vec3::Y,
        ..camera.clone()
    }
}

/// Moves the camera and its target towards (factor < 1) or away from (factor > 1) the target
/// by scaling the distance between them.
pub fn dolly(camera: &Camera, factor: f32) -> Camera {
    let factor = if factor.is_finite() && factor > 0.0 {
        factor
    } else {
        1.0
    };
    Camera {
        position: camera.target + (camera.position - camera.target) * factor,
        ..camera.clone()
    }
}

/// Pans the camera: moves the eye and the target together by `right` and `up` world units
/// along the camera's right and up axes (what dragging the image with the middle button does).
pub fn pan(camera: &Camera, right: f32, up: f32) -> Camera {
    let (r, u, _) = camera.basis();
    let shift = r * right + u * up;
    if !shift.is_finite() {
        return camera.clone();
    }
    Camera {
        position: camera.position + shift,
        target: camera.target + shift,
        ..camera.clone()
    }
}

/// A fly-camera step: moves by `forward`, `right` and `up` (world units along the camera's
/// axes; up is world +Y), then turns by `yaw_rad` (positive turns left) and `pitch_rad`
/// (positive looks up). The target moves with the eye, keeping its distance.
pub fn fly(
    camera: &Camera,
    forward: f32,
    right: f32,
    up: f32,
    yaw_rad: f32,
    pitch_rad: f32,
) -> Camera {
    let (r, _, _) = camera.basis();
    let f = camera.forward();
    let distance = (camera.target - camera.position).length().max(1e-3);
    let position = camera.position + f * forward + r * right + Vec3::Y * up;
    let yaw = f.z.atan2(f.x) - yaw_rad;
    let polar = f.y.clamp(-1.0, 1.0).acos() - pitch_rad;
    let polar = polar.clamp(
        MIN_POLE_ANGLE_RAD,
        std::f32::consts::PI - MIN_POLE_ANGLE_RAD,
    );
    let new_f = Vec3::new(
        polar.sin() * yaw.cos(),
        polar.cos(),
        polar.sin() * yaw.sin(),
    );
    Camera {
        position,
        target: position + new_f * distance,
        up: Vec3::Y,
        ..camera.clone()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pan_moves_eye_and_target_together_across_the_view() {
        let c = Camera::look_at(Vec3::new(0.0, 1.0, 5.0), Vec3::new(0.0, 1.0, 0.0), 0.8, 1.5);
        let p = pan(&c, 2.0, -1.0);
        assert!((p.position - c.position - Vec3::new(2.0, -1.0, 0.0)).length() < 1e-5);
        assert!((p.target - c.target - Vec3::new(2.0, -1.0, 0.0)).length() < 1e-5);
        assert!((p.forward() - c.forward()).length() < 1e-6);
        assert_eq!(pan(&c, f32::NAN, 0.0), c);
    }

    fn cam() -> Camera {
        Camera::look_at(
            Vec3::new(0.0, 1.0, 5.0),
            Vec3::new(0.0, 1.0, 0.0),
            60f32.to_radians(),
            2.0,
        )
    }

    #[test]
    fn centre_ray_hits_target_and_corners_span_the_fov() {
        let c = cam();
        let r = c.ray_through(100.0, 50.0, 200, 100);
        assert!((r.direction.normalize() - c.forward()).length() < 1e-6);
        // The top edge centre is half the vertical fov above the view direction.
        let top = c.ray_through(100.0, 0.0, 200, 100).direction.normalize();
        let angle = top.angle_between(c.forward());
        assert!((angle - 30f32.to_radians()).abs() < 1e-5, "{angle}");
        assert!(top.y > 0.0, "row 0 is at the top");
        let left = c.ray_through(0.0, 50.0, 200, 100).direction;
        assert!(left.x < 0.0, "column 0 is on the left");
        let corners = c.pixel_corner_rays(0, 0, 1, 200, 100);
        let close =
            |a: Ray, b: Ray| (a.direction - b.direction).length() < 1e-6 && a.origin == b.origin;
        assert!(close(corners[0], c.ray_through(0.0, 0.0, 200, 100)));
        assert!(close(corners[2], c.ray_through(1.0, 1.0, 200, 100)));
        let m = c.world_from_camera();
        assert!((m.transform_point3(Vec3::ZERO) - c.position).length() < 1e-6);
        assert!((m.transform_vector3(Vec3::NEG_Z) - c.forward()).length() < 1e-6);
    }

    #[test]
    fn orbit_keeps_distance_and_target_and_round_trips() {
        let c = cam();
        let o = orbit(&c, 0.7, 0.3);
        assert_eq!(o.target, c.target);
        assert!(((o.position - o.target).length() - 5.0).abs() < 1e-4);
        assert!(o.position.y > c.position.y, "positive pitch raises the eye");
        let back = orbit(&o, -0.7, -0.3);
        assert!(
            (back.position - c.position).length() < 1e-4,
            "{:?}",
            back.position
        );
        // Pitching far past the pole stops short of it.
        let p = orbit(&c, 0.0, 10.0);
        assert!(p.forward().y > -1.0 && p.forward().y < -0.99);
        assert!(p.basis().0.is_finite());
    }

    #[test]
    fn fly_moves_along_view_and_turns() {
        let c = cam();
        let f = fly(&c, 2.0, 0.0, 0.0, 0.0, 0.0);
        assert!((f.position - Vec3::new(0.0, 1.0, 3.0)).length() < 1e-5);
        assert!((f.forward() - c.forward()).length() < 1e-5);
        let t = fly(&c, 0.0, 0.0, 0.0, std::f32::consts::FRAC_PI_2, 0.0);
        assert!(
            (t.forward() - Vec3::NEG_X).length() < 1e-5,
            "{}",
            t.forward()
        );
        let d = dolly(&c, 0.5);
        assert!((d.position - Vec3::new(0.0, 1.0, 2.5)).length() < 1e-5);
    }

    #[test]
    fn framing_sees_the_whole_box() {
        let (lo, hi) = (Vec3::new(-1.0, 0.0, -2.0), Vec3::new(3.0, 1.0, 0.5));
        let c = Camera::frame_bounds(lo, hi, 45f32.to_radians(), 16.0 / 9.0);
        let (r, u, b) = c.basis();
        let half_h = (c.vertical_fov_rad * 0.5).tan();
        let half_w = half_h * c.aspect;
        for i in 0..8 {
            let p = Vec3::new(
                if i & 1 == 0 { lo.x } else { hi.x },
                if i & 2 == 0 { lo.y } else { hi.y },
                if i & 4 == 0 { lo.z } else { hi.z },
            );
            let d = p - c.position;
            let depth = -d.dot(b);
            assert!(depth > 0.0);
            assert!(d.dot(r).abs() / depth <= half_w + 1e-4);
            assert!(d.dot(u).abs() / depth <= half_h + 1e-4);
        }
    }
}
