//! Cameras (VTK's conventions) and the rays they shoot through pixel centres.
//!
//! Conventions, fixed here for the whole project:
//! - `view_angle` is the full vertical field of view in degrees; `parallel_scale` is half
//!   the view height in world units; the aspect ratio is width / height.
//! - `up` is re-orthogonalised against the view direction.
//! - Pixel (i, j) has column i from the left and row j from the *top*; its ray goes through
//!   the pixel's centre (i + ½, j + ½).
//! - `near` and `far` (the clipping range) are planes perpendicular to the view direction
//!   at those distances from `position`, as in VTK: a perspective ray at angle θ to the
//!   view direction covers ray distances [near / cos θ, far / cos θ]. Orthographic rays
//!   start on the plane through `position` and cover [near, far]. Default [0, ∞).
//! - Ray parameters `t` are world distances along a unit direction from the ray origin.

use glam::DVec3;

/// A ray: `origin + t · dir` for `t` in `[t_near, t_far]`, `dir` of unit length.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ray {
    pub origin: DVec3,
    pub dir: DVec3,
    pub t_near: f64,
    pub t_far: f64,
}

impl Ray {
    pub fn at(&self, t: f64) -> DVec3 {
        self.origin + self.dir * t
    }
}

/// A VTK-style camera.
#[derive(Debug, Clone, PartialEq)]
pub struct Camera {
    pub position: DVec3,
    pub focal_point: DVec3,
    pub up: DVec3,
    /// Full vertical field of view, degrees (perspective only).
    pub view_angle: f64,
    pub parallel: bool,
    /// Half the view height in world units (orthographic only).
    pub parallel_scale: f64,
    /// (near, far) plane distances from `position` along the view direction.
    pub clipping_range: (f64, f64),
}

/// The camera's orthonormal frame: `forward` (towards the focal point), `right`, `up`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ViewBasis {
    pub forward: DVec3,
    pub right: DVec3,
    pub up: DVec3,
}

impl Camera {
    /// The orthonormal view frame; `up` re-orthogonalised. The camera must be valid
    /// (position ≠ focal point, up not parallel to the view direction).
    pub fn basis(&self) -> ViewBasis {
        let forward = (self.focal_point - self.position).normalize();
        let right = forward.cross(self.up).normalize();
        let up = right.cross(forward);
        ViewBasis { forward, right, up }
    }

    /// The ray through the centre of pixel (i, j) of a `width` × `height` image
    /// (row j from the top).
    pub fn ray(&self, i: u32, j: u32, width: u32, height: u32) -> Ray {
        let b = self.basis();
        let aspect = width as f64 / height as f64;
        // Pixel centre in normalised device coordinates, x right, y up, in [-1, 1].
        let x = 2.0 * (i as f64 + 0.5) / width as f64 - 1.0;
        let y = 1.0 - 2.0 * (j as f64 + 0.5) / height as f64;
        let (near, far) = self.clipping_range;
        if self.parallel {
            let h = self.parallel_scale;
            Ray {
                origin: self.position + b.right * (x * h * aspect) + b.up * (y * h),
                dir: b.forward,
                t_near: near,
                t_far: far,
            }
        } else {
            let tan_half = (self.view_angle.to_radians() * 0.5).tan();
            let dir = (b.forward + b.right * (x * tan_half * aspect) + b.up * (y * tan_half))
                .normalize();
            let cos_theta = dir.dot(b.forward);
            Ray {
                origin: self.position,
                dir,
                t_near: near / cos_theta,
                t_far: far / cos_theta,
            }
        }
    }
}
