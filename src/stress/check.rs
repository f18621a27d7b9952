//! The judges of the stress suite's outputs: the exact chords of a constant-τ case and
//! the chord error of an image, non-finite counts.

use super::Case;
use crate::camera::Ray;
use crate::film::Image;
use crate::reference::Scene;
use glam::DVec3;

/// A ray lying in a box's face plane to within this (relative to the box) may be taken
/// by either side: its exact chord is the slab's or 0.
const IN_PLANE: f64 = 1e-9;

/// The exact chord of every pixel of a constant-τ case, and the reference's f64 alpha.
pub struct Chords {
    pub tau: f64,
    /// Per pixel (row-major, row 0 at the top): the chord length, and whether the ray
    /// lies in a boundary plane (then 0 is as right as the length).
    pub exact: Vec<(f64, bool)>,
    /// The reference's alpha per pixel in f64 (`Scene::trace`, termination off).
    pub cpu_alpha: Vec<f64>,
    /// Whether `exact` is analytic (slabs) or the reference's.
    pub analytic: bool,
    /// The floor of the relative chord error: a tenth of the mesh's diagonal.
    pub floor: f64,
}

impl Chords {
    pub fn new(case: &Case, scene: &Scene, tau: f64) -> Self {
        let rays = case.camera.rays(case.width, case.height);
        let mut exact = Vec::new();
        let mut cpu_alpha = Vec::new();
        for j in 0..case.height {
            for i in 0..case.width {
                let ray = rays.ray(i, j);
                let alpha = scene.trace(&ray, None).alpha;
                cpu_alpha.push(alpha);
                exact.push(match &case.slabs {
                    Some(boxes) => boxes.iter().fold((0.0, false), |(l, amb), &(lo, hi)| {
                        let (length, ambiguous) = slab(&ray, lo, hi);
                        (l + length, amb || ambiguous)
                    }),
                    None => (-(-alpha).ln_1p() / tau, false),
                });
            }
        }
        let (lo, hi) = scene.mesh.bounds();
        Self {
            tau,
            exact,
            cpu_alpha,
            analytic: case.slabs.is_some(),
            floor: (hi - lo).length() / 10.0,
        }
    }

    /// The worst |α − (1 − exp(−τL))| of the reference, or None without analytic chords
    /// (the reference then defines L).
    pub fn cpu_worst_alpha_error(&self) -> Option<f64> {
        if !self.analytic {
            return None;
        }
        let alpha_of = |l: f64| -(-self.tau * l).exp_m1();
        let worst = self
            .exact
            .iter()
            .zip(&self.cpu_alpha)
            .map(|(&(l, ambiguous), &a)| {
                let e = (a - alpha_of(l)).abs();
                if ambiguous {
                    e.min(a.abs())
                } else {
                    e
                }
            })
            .fold(0.0, f64::max);
        Some(worst)
    }
}

/// The worst relative chord error of `image` (f32 alpha turned into −ln(1 − α)/τ)
/// against the exact chords, relative to max(L, floor), and where it is.
pub fn chord_errors(chords: &Chords, image: &Image) -> (f64, (u32, u32)) {
    let width = image.width.max(1) as usize;
    let mut worst = (0.0f64, 0usize);
    for (k, (&(l, ambiguous), p)) in chords.exact.iter().zip(&image.rgba).enumerate() {
        let measured = -(-f64::from(p[3])).ln_1p() / chords.tau;
        let rel = |l: f64| (measured - l).abs() / l.max(chords.floor);
        let mut e = rel(l);
        if ambiguous {
            e = e.min(rel(0.0));
        }
        if e.is_nan() {
            e = f64::INFINITY;
        }
        if e > worst.0 {
            worst = (e, k);
        }
    }
    (
        worst.0,
        ((worst.1 % width) as u32, (worst.1 / width) as u32),
    )
}

/// The length of `ray` (over [t_near, t_far]) inside the box `[lo, hi]`, and whether
/// the ray lies in one of the box's face planes.
pub fn slab(ray: &Ray, lo: DVec3, hi: DVec3) -> (f64, bool) {
    let (mut t0, mut t1) = (ray.t_near, ray.t_far);
    let size = (hi - lo).max_element();
    let mut ambiguous = false;
    for a in 0..3 {
        let (o, d) = (ray.origin[a], ray.dir[a]);
        if d.abs() <= IN_PLANE {
            let on_plane =
                (o - lo[a]).abs() <= IN_PLANE * size || (o - hi[a]).abs() <= IN_PLANE * size;
            ambiguous |= on_plane;
        }
        if d == 0.0 {
            if o < lo[a] || o > hi[a] {
                return (0.0, ambiguous);
            }
            continue;
        }
        let (u, v) = ((lo[a] - o) / d, (hi[a] - o) / d);
        t0 = t0.max(u.min(v));
        t1 = t1.min(u.max(v));
    }
    ((t1 - t0).max(0.0), ambiguous)
}

/// NaN or infinite values in colour and alpha, and NaN depths (depth is +∞ where a
/// ray meets nothing that counts, by the film's convention).
pub fn count_nonfinite(image: &Image) -> usize {
    image
        .rgba
        .iter()
        .flatten()
        .filter(|v| !v.is_finite())
        .count()
        + image.depth.iter().filter(|d| d.is_nan()).count()
}
