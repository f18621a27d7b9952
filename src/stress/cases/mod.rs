//! The stress catalogue: every case built in code from fixed numbers and seeds, so two
//! builds are identical. Names read mesh-view-size (`kuhn8-axis-z-ortho`,
//! `fb-axis-x-256`, `cube-axis-ny-97`); `ci` marks the subset CI runs.
//!
//! This module holds the builders every group uses; the groups are `grids.rs` (Kuhn
//! grid views, degenerate tets, jittered grids), `shipped.rs` (the shipped meshes),
//! `numerics.rs` (transforms and transfer functions) and `views.rs` (eyes and sizes).

mod grids;
mod numerics;
mod shipped;
mod views;

use super::{Bounds, Case, MeshSpec, StressError, TfSpec};
use crate::camera::Camera;
use crate::gpu::twin::Integrator;
use crate::transfer::TransferFunction;
use glam::DVec3;

const EXACT: Integrator = Integrator::Exact;
/// Half the paper's Δt: the fixed integrator every case with a fixed run uses.
const FIXED: Integrator = Integrator::Fixed { dt_scale: 0.5 };
/// Half the adaptive error bound, and a 64² table: the other approximating integrators.
const ADAPTIVE: Integrator = Integrator::Adaptive { dt_scale: 0.5 };
const PREINTEGRATED: Integrator = Integrator::Preintegrated { size: 64 };
/// A τ that gives the unit cube's longest chords (√3) an alpha of 0.93: the chord
/// −ln(1 − α)/τ stays well conditioned in f32.
const TAU_UNIT: f64 = 1.5;

fn case(
    name: impl Into<String>,
    about: &'static str,
    mesh: MeshSpec,
    camera: Camera,
    tf: TfSpec,
    (width, height): (u32, u32),
) -> Case {
    Case {
        name: name.into(),
        about,
        mesh,
        camera,
        tf,
        width,
        height,
        integrators: vec![EXACT, FIXED, ADAPTIVE, PREINTEGRATED],
        slabs: None,
        bounds: Bounds::DEFAULT,
        bound_note: None,
        known_failure: None,
        known_failure_parts: None,
        ci: false,
    }
}

impl Case {
    fn ci(mut self) -> Self {
        self.ci = true;
        self
    }

    /// The mesh is the box `lo..hi`: its chords are analytic.
    fn slab(mut self, lo: DVec3, hi: DVec3) -> Self {
        self.slabs.get_or_insert_with(Vec::new).push((lo, hi));
        self
    }

    fn unit_slab(self) -> Self {
        self.slab(DVec3::ZERO, DVec3::ONE)
    }

    fn exact_only(mut self) -> Self {
        self.integrators = vec![EXACT];
        self
    }
}

fn kuhn_unit(n: usize) -> MeshSpec {
    MeshSpec::Kuhn {
        cells: [n; 3],
        lo: DVec3::ZERO,
        hi: DVec3::ONE,
    }
}

fn constant(tau: f64) -> TfSpec {
    TfSpec::Constant { tau }
}

/// Steep τ with breakpoints inside the radial field's [0, 1] (as tests/support's).
fn steep() -> TfSpec {
    TfSpec::Explicit(TransferFunction {
        color: vec![
            (-0.2, [1.0, 0.0, 0.0]),
            (0.3, [0.0, 1.0, 0.0]),
            (0.7, [0.0, 0.0, 1.0]),
            (1.2, [1.0, 1.0, 1.0]),
        ],
        tau: vec![(-0.2, 0.5), (0.1, 3.0), (0.5, 0.2), (0.9, 6.0), (1.2, 1.0)],
    })
}

/// The colour ramp of `steep` with the given τ points.
fn with_tau(tau: Vec<(f64, f64)>) -> TfSpec {
    let TfSpec::Explicit(mut tf) = steep() else {
        unreachable!()
    };
    tf.tau = tau;
    TfSpec::Explicit(tf)
}

const CENTRE: DVec3 = DVec3::splat(0.5);

/// An orthographic view of the unit cube along `forward`, parallel scale ¼, shifted by
/// 1/256 across: at 64² the pixel centres lie exactly on multiples of 1/128, so on
/// every vertex and edge of 4³, 8³ and 16³ Kuhn grids seen end-on.
fn axis_ortho(forward: DVec3, up: DVec3) -> Camera {
    let across = DVec3::ONE - forward.abs();
    let centre = CENTRE + across / 256.0;
    Camera {
        parallel: true,
        parallel_scale: 0.25,
        ..Camera::new(centre - forward * 3.0, centre, up)
    }
}

/// A perspective view along `forward` from 2.5 before the near face, on the grid line
/// through the centre (an odd image puts its middle ray along edges).
fn axis_persp(forward: DVec3, up: DVec3) -> Camera {
    Camera {
        view_angle: 25.0,
        ..Camera::new(CENTRE - forward * 3.0, CENTRE, up)
    }
}

fn ortho(position: DVec3, focal: DVec3, up: DVec3, scale: f64) -> Camera {
    Camera {
        parallel: true,
        parallel_scale: scale,
        ..Camera::new(position, focal, up)
    }
}

fn persp(position: DVec3, focal: DVec3, up: DVec3, view_angle: f64) -> Camera {
    Camera {
        view_angle,
        ..Camera::new(position, focal, up)
    }
}

/// The view angle (degrees) that fits a sphere of `radius` seen from `distance`.
fn fit_angle(radius: f64, distance: f64) -> f64 {
    2.0 * (radius / distance).asin().to_degrees()
}

/// The six axis directions with a name and an up vector.
fn axes() -> [(&'static str, DVec3, DVec3); 6] {
    [
        ("x", DVec3::X, DVec3::Z),
        ("nx", -DVec3::X, DVec3::Z),
        ("y", DVec3::Y, DVec3::Z),
        ("ny", -DVec3::Y, DVec3::Z),
        ("z", DVec3::Z, DVec3::Y),
        ("nz", -DVec3::Z, DVec3::Y),
    ]
}

/// The whole catalogue, in a fixed order.
pub fn catalogue() -> Vec<Case> {
    let mut c = Vec::new();
    grids::kuhn_views(&mut c);
    shipped::shipped_views(&mut c);
    grids::degenerate(&mut c);
    numerics::transforms_and_tfs(&mut c);
    views::eyes_and_sizes(&mut c);
    grids::random(&mut c);
    c
}

/// The catalogue's case called `name`.
pub fn find_case(name: &str) -> Result<Case, StressError> {
    catalogue()
        .into_iter()
        .find(|c| c.name == name)
        .ok_or_else(|| StressError::UnknownCase(name.to_string()))
}
