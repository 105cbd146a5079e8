//! The camera contract: every tool that reads convpipe's depth maps computes the same rays.
//!
//! `forward = normalize(target − eye)`, `right = normalize(forward × up)`,
//! `up' = right × forward`. Pixel `(i, j)`, `j = 0` the top row, looks through
//! `u = (2i + 1)/W − 1`, `v = 1 − (2j + 1)/H`. Perspective rays leave the eye along
//! `normalize(forward + u·tan(fov_y/2)·(W/H)·right + v·tan(fov_y/2)·up')`; orthographic rays
//! leave `eye + u·half_height·(W/H)·right + v·half_height·up'` along `forward`. `near` and
//! `far` bound the depth along `forward`; `t` is the distance along the unit direction.

use crate::scene::{CameraSpec, Projection};
use glam::{DMat4, DVec3, DVec4};

/// A ray with a unit direction and the `t` range between the near and far planes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    /// Where the ray starts: the eye (perspective) or the pixel's point on the eye plane
    /// (orthographic).
    pub origin: DVec3,
    /// Unit length.
    pub dir: DVec3,
    /// `t` at the near plane.
    pub t_near: f64,
    /// `t` at the far plane.
    pub t_far: f64,
}

impl Ray {
    /// The point at distance `t`.
    #[inline]
    pub fn at(&self, t: f64) -> DVec3 {
        self.origin + self.dir * t
    }
}

/// A camera for one image size.
#[derive(Clone, Debug)]
pub struct Camera {
    /// Perspective or orthographic (the scene file's `camera.projection`).
    pub projection: Projection,
    /// The eye position, scene units (`camera.eye`).
    pub eye: DVec3,
    /// Unit view direction, `normalize(target − eye)`; depth is measured along it.
    pub forward: DVec3,
    /// Unit screen-right direction, `normalize(forward × up)`.
    pub right: DVec3,
    /// Unit screen-up direction, `right × forward` (the file's `up` made perpendicular).
    pub up: DVec3,
    /// Half-extent of the view at unit depth (perspective) or in scene units
    /// (orthographic), horizontally and vertically: `tx = ty · W/H`.
    pub tx: f64,
    /// Vertical half-extent: `tan(fov_y/2)` (perspective) or `half_height` (orthographic).
    pub ty: f64,
    /// Depth of the near plane along `forward`, scene units (`camera.near`).
    pub near: f64,
    /// Depth of the far plane along `forward`, scene units (`camera.far`).
    pub far: f64,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
}

impl Camera {
    /// The camera of `spec` for a `width × height` image.
    pub fn new(spec: &CameraSpec, width: u32, height: u32) -> Self {
        let forward = (spec.target - spec.eye).normalize();
        let right = forward.cross(spec.up).normalize();
        let up = right.cross(forward);
        let aspect = width as f64 / height as f64;
        let ty = match spec.projection {
            Projection::Perspective => (spec.fov_y_deg.to_radians() * 0.5).tan(),
            Projection::Orthographic => spec.half_height,
        };
        Self {
            projection: spec.projection,
            eye: spec.eye,
            forward,
            right,
            up,
            tx: ty * aspect,
            ty,
            near: spec.near,
            far: spec.far,
            width,
            height,
        }
    }

    /// Screen coordinates `(u, v)` of pixel `(i, j)`'s centre, in `(-1, 1)`.
    #[inline]
    pub fn pixel_uv(&self, i: u32, j: u32) -> (f64, f64) {
        (
            (2 * i + 1) as f64 / self.width as f64 - 1.0,
            1.0 - (2 * j + 1) as f64 / self.height as f64,
        )
    }

    /// The ray through pixel `(i, j)`'s centre.
    pub fn ray(&self, i: u32, j: u32) -> Ray {
        let (u, v) = self.pixel_uv(i, j);
        match self.projection {
            Projection::Perspective => {
                let dir = (self.forward + self.right * (u * self.tx) + self.up * (v * self.ty))
                    .normalize();
                let c = dir.dot(self.forward);
                Ray {
                    origin: self.eye,
                    dir,
                    t_near: self.near / c,
                    t_far: self.far / c,
                }
            }
            Projection::Orthographic => Ray {
                origin: self.eye + self.right * (u * self.tx) + self.up * (v * self.ty),
                dir: self.forward,
                t_near: self.near,
                t_far: self.far,
            },
        }
    }

    /// World → eye space: eye at the origin, x right, y up, z forward.
    pub fn world_to_eye(&self) -> DMat4 {
        let r = self.right;
        let u = self.up;
        let f = self.forward;
        let e = self.eye;
        DMat4::from_cols(
            DVec4::new(r.x, u.x, f.x, 0.0),
            DVec4::new(r.y, u.y, f.y, 0.0),
            DVec4::new(r.z, u.z, f.z, 0.0),
            DVec4::new(-r.dot(e), -u.dot(e), -f.dot(e), 1.0),
        )
    }

    /// Eye space → NDC (docs/algorithm.md §3.1): `X = x/(z tx)`, `Y = y/(z ty)`,
    /// `Z = a − b/z` (perspective) or the affine map of `[near, far]` to `[-1, 1]`
    /// (orthographic). The homogeneous weight is `z` (perspective) or 1.
    pub fn eye_to_ndc(&self) -> DMat4 {
        let (n, f) = (self.near, self.far);
        match self.projection {
            Projection::Perspective => {
                let b = 2.0 / (1.0 / n - 1.0 / f);
                let a = b / n - 1.0;
                DMat4::from_cols(
                    DVec4::new(1.0 / self.tx, 0.0, 0.0, 0.0),
                    DVec4::new(0.0, 1.0 / self.ty, 0.0, 0.0),
                    DVec4::new(0.0, 0.0, a, 1.0),
                    DVec4::new(0.0, 0.0, -b, 0.0),
                )
            }
            Projection::Orthographic => DMat4::from_cols(
                DVec4::new(1.0 / self.tx, 0.0, 0.0, 0.0),
                DVec4::new(0.0, 1.0 / self.ty, 0.0, 0.0),
                DVec4::new(0.0, 0.0, 2.0 / (f - n), 0.0),
                DVec4::new(0.0, 0.0, -(f + n) / (f - n), 1.0),
            ),
        }
    }

    /// Eye depth `z` of NDC depth `Z`.
    #[inline]
    pub fn ndc_to_eye_z(&self, zn: f64) -> f64 {
        let (n, f) = (self.near, self.far);
        match self.projection {
            Projection::Perspective => {
                let b = 2.0 / (1.0 / n - 1.0 / f);
                let a = b / n - 1.0;
                b / (a - zn)
            }
            Projection::Orthographic => 0.5 * (zn + 1.0) * (f - n) + n,
        }
    }

    /// Distance `t` along `ray` at eye depth `z`.
    #[inline]
    pub fn t_at_eye_z(&self, ray: &Ray, z: f64) -> f64 {
        match self.projection {
            Projection::Perspective => z / ray.dir.dot(self.forward),
            Projection::Orthographic => z,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(projection: Projection) -> CameraSpec {
        CameraSpec {
            projection,
            eye: DVec3::new(0.3, 1.0, -6.0),
            target: DVec3::new(0.0, 0.2, 0.0),
            up: DVec3::Y,
            fov_y_deg: 40.0,
            half_height: 2.0,
            near: 1.0,
            far: 20.0,
        }
    }

    #[test]
    fn pixel_rays_land_on_their_ndc_pixel_centres() {
        for proj in [Projection::Perspective, Projection::Orthographic] {
            let cam = Camera::new(&spec(proj), 7, 5);
            let m = cam.eye_to_ndc() * cam.world_to_eye();
            for (i, j) in [(0, 0), (6, 4), (3, 2)] {
                let ray = cam.ray(i, j);
                let (u, v) = cam.pixel_uv(i, j);
                for t in [ray.t_near, 0.5 * (ray.t_near + ray.t_far), ray.t_far] {
                    let p = m * ray.at(t).extend(1.0);
                    let q = p.truncate() / p.w;
                    assert!((q.x - u).abs() < 1e-12 && (q.y - v).abs() < 1e-12, "{q:?}");
                }
                let pn = m * ray.at(ray.t_near).extend(1.0);
                let pf = m * ray.at(ray.t_far).extend(1.0);
                assert!((pn.z / pn.w + 1.0).abs() < 1e-12);
                assert!((pf.z / pf.w - 1.0).abs() < 1e-12);
            }
        }
    }
}
