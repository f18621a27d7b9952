//! Cameras (VTK's conventions), the rays they shoot through pixel centres, and the
//! `--orbit` framing of a mesh.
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
//!
//! The JSON form (read, validated, written) lives in `json.rs`.

mod json;
pub mod sequence;

pub use json::CameraError;

use glam::DVec3;

/// The `--orbit AZ,EL` used when neither `--camera` nor `--orbit` is given.
pub const DEFAULT_ORBIT: (f64, f64) = (30.0, 20.0);

/// The full vertical field of view `--orbit` fits the bounding sphere into, degrees.
pub const ORBIT_VIEW_ANGLE: f64 = 30.0;

/// How much room `--orbit` leaves around the bounding sphere (its radius is scaled by this).
pub const ORBIT_MARGIN: f64 = 1.05;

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
    /// A perspective camera with VTK's defaults for everything but the three vectors:
    /// view angle 30°, parallel scale 1, clipping range [0, ∞).
    pub fn new(position: DVec3, focal_point: DVec3, up: DVec3) -> Self {
        Self {
            position,
            focal_point,
            up,
            view_angle: 30.0,
            parallel: false,
            parallel_scale: 1.0,
            clipping_range: (0.0, f64::INFINITY),
        }
    }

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
        self.rays(width, height).ray(i, j)
    }

    /// A ray generator for a `width` × `height` image with the view frame computed once;
    /// `rays(w, h).ray(i, j)` equals `ray(i, j, w, h)`.
    pub fn rays(&self, width: u32, height: u32) -> PixelRays {
        PixelRays {
            camera: self.clone(),
            basis: self.basis(),
            width,
            height,
            aspect: width as f64 / height as f64,
            tan_half: (self.view_angle.to_radians() * 0.5).tan(),
        }
    }

    /// `point` in normalised device coordinates for an image of the given aspect ratio:
    /// x right and y up, both in [-1, 1] across the view, and z the distance in front of
    /// the camera along the view direction (negative behind it). Perspective x and y are
    /// meaningless for z ≤ 0.
    pub fn to_ndc(&self, point: DVec3, aspect: f64) -> DVec3 {
        let b = self.basis();
        let d = point - self.position;
        let (x, y, z) = (d.dot(b.right), d.dot(b.up), d.dot(b.forward));
        if self.parallel {
            let h = self.parallel_scale;
            DVec3::new(x / (h * aspect), y / h, z)
        } else {
            let tan_half = (self.view_angle.to_radians() * 0.5).tan();
            DVec3::new(x / (z * tan_half * aspect), y / (z * tan_half), z)
        }
    }

    /// Whether any ray of a `width` × `height` image can meet the box `[lo, hi]` (world
    /// coordinates): false only when all eight corners lie outside one plane of the view
    /// frustum (its sides through the image's edges, near and far), so a box it rejects
    /// holds no point a pixel ray reaches. `margin` widens the frustum by that distance
    /// on every side (for the renderer's f32 rounding).
    pub fn sees_box(&self, lo: DVec3, hi: DVec3, width: u32, height: u32, margin: f64) -> bool {
        let b = self.basis();
        let aspect = width as f64 / height.max(1) as f64;
        let corners = (0..8).map(|k| {
            let c = DVec3::new(
                if k & 1 == 0 { lo.x } else { hi.x },
                if k & 2 == 0 { lo.y } else { hi.y },
                if k & 4 == 0 { lo.z } else { hi.z },
            );
            let d = c - self.position;
            (d.dot(b.right), d.dot(b.up), d.dot(b.forward))
        });
        let corners: Vec<(f64, f64, f64)> = corners.collect();
        let outside =
            |f: &dyn Fn(f64, f64, f64) -> f64| corners.iter().all(|&(x, y, z)| f(x, y, z) > margin);
        let (near, far) = self.clipping_range;
        if outside(&|_, _, z| near - z) || outside(&|_, _, z| z - far) {
            return false;
        }
        if self.parallel {
            let (h, w) = (self.parallel_scale, self.parallel_scale * aspect);
            return !(outside(&|x, _, _| x - w)
                || outside(&|x, _, _| -x - w)
                || outside(&|_, y, _| y - h)
                || outside(&|_, y, _| -y - h));
        }
        // Side planes through the eye, as signed distances (unit normals).
        let tan_y = (self.view_angle.to_radians() * 0.5).tan();
        let tan_x = tan_y * aspect;
        let (nx, ny) = ((1.0 + tan_x * tan_x).sqrt(), (1.0 + tan_y * tan_y).sqrt());
        !(outside(&|x, _, z| (x - z * tan_x) / nx)
            || outside(&|x, _, z| (-x - z * tan_x) / nx)
            || outside(&|_, y, z| (y - z * tan_y) / ny)
            || outside(&|_, y, z| (-y - z * tan_y) / ny))
    }

    /// The `--orbit AZ,EL` camera framing the box `[bounds_min, bounds_max]`: z up,
    /// azimuth from +x toward +y, elevation from the xy-plane, both in degrees. The box's
    /// bounding sphere (centre = box centre, radius = half diagonal) fits a 30° view at
    /// 1.05× its radius: distance = 1.05 r / sin 15°, looking at the centre. `up` is +z,
    /// or +y when looking straight down or up (|elevation| = 90). Clipping range [0, ∞).
    ///
    /// The 30° is the vertical field of view: on images taller than wide the sphere can
    /// be cut at the sides, as with any fixed vertical angle. A box of zero size (or with
    /// non-finite corners) is framed as a sphere of radius 1.
    pub fn orbit(
        bounds_min: DVec3,
        bounds_max: DVec3,
        azimuth_deg: f64,
        elevation_deg: f64,
    ) -> Camera {
        let centre = (bounds_min + bounds_max) * 0.5;
        let centre = if centre.is_finite() {
            centre
        } else {
            DVec3::ZERO
        };
        let mut radius = (bounds_max - bounds_min).length() * 0.5;
        if !(radius.is_finite() && radius > 0.0) {
            radius = 1.0;
        }
        let distance = ORBIT_MARGIN * radius / (ORBIT_VIEW_ANGLE.to_radians() * 0.5).sin();
        let (az, el) = (azimuth_deg.to_radians(), elevation_deg.to_radians());
        // From the centre towards the camera.
        let towards = DVec3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin());
        // Straight down or up, +z is parallel to the view; the spec's fallback is +y.
        let up = if (elevation_deg.abs() - 90.0).abs() < 1e-9 {
            DVec3::Y
        } else {
            DVec3::Z
        };
        Camera {
            view_angle: ORBIT_VIEW_ANGLE,
            ..Camera::new(centre + towards * distance, centre, up)
        }
    }
}

/// Degrees of azimuth between the frames of [`orbit_frames`].
pub const ORBIT_STEP_DEG: f64 = 36.0;

/// The paper's orbit, defined once (the distributed bench and `--frames orbit:N` use
/// it): `frames` cameras, the eye turned [`ORBIT_STEP_DEG`] degrees of azimuth apart
/// about the focal point, around `camera`'s view-up, the first being `camera`.
pub fn orbit_frames(camera: &Camera, frames: usize) -> Vec<Camera> {
    let axis = camera.basis().up;
    (0..frames)
        .map(|k| {
            let angle = (ORBIT_STEP_DEG * k as f64).to_radians();
            let turn = glam::DQuat::from_axis_angle(axis, angle);
            Camera {
                position: camera.focal_point + turn * (camera.position - camera.focal_point),
                up: turn * camera.up,
                ..camera.clone()
            }
        })
        .collect()
}

/// Parses the `--orbit` argument "AZ,EL" (degrees).
pub fn parse_orbit(text: &str) -> Result<(f64, f64), String> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    let [az, el] = parts.as_slice() else {
        return Err(format!(
            "--orbit wants AZ,EL (two numbers in degrees), got \"{text}\""
        ));
    };
    let number = |s: &str, what: &str| -> Result<f64, String> {
        match s.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => Err(format!("--orbit: {what} \"{s}\" is not a finite number")),
        }
    };
    let (az, el) = (number(az, "azimuth")?, number(el, "elevation")?);
    if !(-90.0..=90.0).contains(&el) {
        return Err(format!(
            "--orbit: elevation {el} is outside [-90, 90] degrees"
        ));
    }
    Ok((az, el))
}

/// Rays for one image size, with the camera's frame computed once (see [`Camera::rays`]).
#[derive(Debug, Clone)]
pub struct PixelRays {
    camera: Camera,
    basis: ViewBasis,
    width: u32,
    height: u32,
    aspect: f64,
    tan_half: f64,
}

impl PixelRays {
    pub fn basis(&self) -> ViewBasis {
        self.basis
    }

    /// The ray through the centre of pixel (i, j), row j from the top.
    pub fn ray(&self, i: u32, j: u32) -> Ray {
        let b = &self.basis;
        let aspect = self.aspect;
        // Pixel centre in normalised device coordinates, x right, y up, in [-1, 1].
        let x = 2.0 * (i as f64 + 0.5) / self.width as f64 - 1.0;
        let y = 1.0 - 2.0 * (j as f64 + 0.5) / self.height as f64;
        let (near, far) = self.camera.clipping_range;
        if self.camera.parallel {
            let h = self.camera.parallel_scale;
            Ray {
                origin: self.camera.position + b.right * (x * h * aspect) + b.up * (y * h),
                dir: b.forward,
                t_near: near,
                t_far: far,
            }
        } else {
            let tan_half = self.tan_half;
            let dir =
                (b.forward + b.right * (x * tan_half * aspect) + b.up * (y * tan_half)).normalize();
            let cos_theta = dir.dot(b.forward);
            Ray {
                origin: self.camera.position,
                dir,
                t_near: near / cos_theta,
                t_far: far / cos_theta,
            }
        }
    }
}
