//! The judges of the stress suite's outputs: the exact chords of a constant-τ case and
//! the chord error of an image, non-finite counts, and the verdict on every property of
//! a case's runs ([`judge`]).

use super::run::Run;
use super::{Backend, Case, CaseResult, Check, Prepared, Property, Status};
use crate::camera::Ray;
use crate::film::{compare, Image};
use crate::gpu::twin::Integrator;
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
    /// Per pixel, the smallest |cos| between the ray and the normal of a box face it
    /// enters or leaves by (analytic chords; 1 otherwise), and the radius of the mesh's
    /// sphere: the grazing term of the GPU's chord bound ([`chord_verdict`]).
    pub grazing: Vec<f64>,
    pub radius: f64,
}

impl Chords {
    pub fn new(case: &Case, scene: &Scene, tau: f64) -> Self {
        let rays = case.camera.rays(case.width, case.height);
        let mut exact = Vec::new();
        let mut cpu_alpha = Vec::new();
        let mut grazing = Vec::new();
        for j in 0..case.height {
            for i in 0..case.width {
                let ray = rays.ray(i, j);
                let alpha = scene.trace(&ray, None).alpha;
                cpu_alpha.push(alpha);
                let mut cos = 1.0f64;
                exact.push(match &case.slabs {
                    Some(boxes) => boxes.iter().fold((0.0, false), |(l, amb), &(lo, hi)| {
                        let (length, ambiguous, c) = slab(&ray, lo, hi);
                        cos = cos.min(c);
                        (l + length, amb || ambiguous)
                    }),
                    None => (-(-alpha).ln_1p() / tau, false),
                });
                grazing.push(cos);
            }
        }
        let (lo, hi) = scene.mesh.bounds();
        Self {
            tau,
            exact,
            cpu_alpha,
            analytic: case.slabs.is_some(),
            floor: (hi - lo).length() / 10.0,
            grazing,
            radius: (hi - lo).length() / 2.0,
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

/// Of `image` (f32 alpha turned into −ln(1 − α)/τ) against the exact chords: the worst
/// relative chord error (relative to max(L, floor)), where it is, and the largest ratio
/// of error to its pixel's bound, `chord_rel + 48 u · 2r / (max(L, floor) · |cos|)`:
/// the march places a boundary crossing from Plücker sides within 24 u (|p| + |o|) of
/// exact, which a ray at |cos| to the face turns into that over |cos| of t, at entry and
/// exit (interior crossings move no chord; src/stress/sweep.rs has the measured side).
pub fn chord_verdict(chords: &Chords, image: &Image, chord_rel: f64) -> (f64, (u32, u32), f64) {
    let width = image.width.max(1) as usize;
    let grazing_term = 48.0 * f64::from(f32::EPSILON / 2.0) * 2.0 * chords.radius;
    let mut worst = (0.0f64, 0usize);
    let mut over = 0.0f64;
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
        let bound = chord_rel + grazing_term / (l.max(chords.floor) * chords.grazing[k]);
        over = over.max(e / bound);
    }
    (
        worst.0,
        ((worst.1 % width) as u32, (worst.1 / width) as u32),
        over,
    )
}

/// The length of `ray` (over [t_near, t_far]) inside the box `[lo, hi]`, whether the ray
/// lies in one of the box's face planes, and the smaller |cos| between the ray and the
/// faces it enters and leaves by (1 for a miss or a near-plane start).
pub fn slab(ray: &Ray, lo: DVec3, hi: DVec3) -> (f64, bool, f64) {
    let (mut t0, mut t1) = (ray.t_near, ray.t_far);
    let (mut cos0, mut cos1) = (1.0f64, 1.0f64);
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
                return (0.0, ambiguous, 1.0);
            }
            continue;
        }
        let (u, v) = ((lo[a] - o) / d, (hi[a] - o) / d);
        if u.min(v) > t0 {
            (t0, cos0) = (u.min(v), d.abs());
        }
        if u.max(v) < t1 {
            (t1, cos1) = (u.max(v), d.abs());
        }
    }
    let length = (t1 - t0).max(0.0);
    let cos = if length > 0.0 { cos0.min(cos1) } else { 1.0 };
    (length, ambiguous, cos)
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

fn bits(image: &Image) -> (Vec<u32>, Vec<u32>) {
    (
        image.rgba.iter().flatten().map(|v| v.to_bits()).collect(),
        image.depth.iter().map(|v| v.to_bits()).collect(),
    )
}

/// Every property of `case` on `backend` from its `runs`, and the worst errors.
pub(super) fn judge(
    case: &Case,
    backend: Backend,
    p: &Prepared,
    runs: &[Run],
    seconds: f64,
) -> CaseResult {
    let b = &case.bounds;
    let mut checks = Vec::new();
    let first = &runs[0];
    let nonfinite: usize = runs
        .iter()
        .flat_map(|r| &r.images)
        .map(count_nonfinite)
        .sum();
    checks.push(Check {
        property: Property::Finite,
        passed: nonfinite == 0,
        measured: format!("{nonfinite} non-finite values"),
    });
    let cap_hits: u64 = runs.iter().map(|r| r.cap_hits).sum();
    checks.push(Check {
        property: Property::NoCapHits,
        passed: cap_hits == 0,
        measured: format!("{cap_hits} step-cap hits over {} runs", runs.len()),
    });
    let first_bits: Vec<_> = first.images.iter().map(bits).collect();
    let deterministic = runs
        .iter()
        .all(|r| r.images.iter().map(bits).collect::<Vec<_>>() == first_bits);
    checks.push(Check {
        property: Property::Deterministic,
        passed: deterministic,
        measured: format!("{} runs identical: {deterministic}", runs.len()),
    });
    let mut chord_err = None;
    if let Some(chords) = &p.chords {
        let (worst, passed, measured) = match backend {
            Backend::Cpu => match chords.cpu_worst_alpha_error() {
                Some(worst) => (
                    Some(worst),
                    worst <= b.cpu_chord_abs,
                    format!("|Δα| {worst:.2e} against 1 − exp(−τL), L analytic"),
                ),
                None => (
                    None,
                    true,
                    "n/a: no analytic chord, the reference defines L".into(),
                ),
            },
            _ => {
                let (worst, at, over) = chord_verdict(chords, &first.images[0], b.chord_rel);
                (
                    Some(worst),
                    over <= 1.0,
                    format!(
                        "relative chord error {worst:.2e} at pixel {at:?}, {over:.3} of its \
                         bound at worst"
                    ),
                )
            }
        };
        chord_err = worst;
        checks.push(Check {
            property: Property::Chord,
            passed,
            measured,
        });
    }
    let (mut psnr_db, mut max_abs, mut approx_psnr_db, mut approx_max_abs) =
        (None, None, None, None);
    if backend != Backend::Cpu {
        // A ray lying in a boundary face may be taken by either side (the chord check
        // accepts both): such pixels are left out of the image comparison.
        let in_plane: Vec<usize> = p.chords.as_ref().map_or(Vec::new(), |c| {
            (0..c.exact.len()).filter(|&k| c.exact[k].1).collect()
        });
        let masked = |image: &Image| {
            let mut m = image.clone();
            for &k in &in_plane {
                m.rgba[k] = [0.0; 4];
            }
            m
        };
        let reference = masked(&p.reference);
        for (k, (&integrator, image)) in case.integrators.iter().zip(&first.images).enumerate() {
            let d = compare(&masked(image), &reference).expect("same size");
            let exact = matches!(integrator, Integrator::Exact);
            let (min_db, max) = if exact {
                (b.min_psnr_db, b.max_abs)
            } else {
                (b.approx_min_psnr_db, b.approx_max_abs)
            };
            let (db_slot, abs_slot) = if exact {
                (&mut psnr_db, &mut max_abs)
            } else {
                (&mut approx_psnr_db, &mut approx_max_abs)
            };
            *db_slot = Some(db_slot.map_or(d.psnr_db, |v: f64| v.min(d.psnr_db)));
            *abs_slot = Some(abs_slot.map_or(d.max_abs, |v: f64| v.max(d.max_abs)));
            checks.push(Check {
                property: if exact {
                    Property::MatchesReference
                } else {
                    Property::ApproxMatchesReference
                },
                passed: d.within(min_db, max),
                measured: format!(
                    "integrator {k} {integrator:?}: {d}{}",
                    if in_plane.is_empty() {
                        String::new()
                    } else {
                        format!(", {} in-plane pixels left out", in_plane.len())
                    }
                ),
            });
        }
    }
    let failed: Vec<&str> = checks
        .iter()
        .filter(|c| !c.passed)
        .map(|c| c.property.name())
        .collect();
    // A known failure is the f32 path's (twin and GPU); it must fail exactly the
    // properties its note names before the colon, else it fails differently.
    let known = match backend {
        Backend::Cpu => None,
        b if b.parts().is_some() => case.known_failure_parts.or(case.known_failure),
        _ => case.known_failure,
    };
    let status = match (failed.is_empty(), known) {
        (true, None) => Status::Pass,
        (false, None) => Status::Fail,
        (false, Some(note)) if note.split(':').next() == Some(failed.join(", ").as_str()) => {
            Status::Known
        }
        (false, Some(_)) => Status::Fail,
        (true, Some(_)) => Status::Fixed,
    };
    CaseResult {
        case: case.name.clone(),
        backend,
        psnr_db,
        max_abs,
        approx_psnr_db,
        approx_max_abs,
        chord_err,
        step_cap_hits: cap_hits,
        nonfinite,
        deterministic,
        checks,
        status,
        seconds,
    }
}
