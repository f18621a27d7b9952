//! The numerical stress suite (issue 9): a deterministic catalogue of named cases — a
//! mesh, a camera, a transfer function, an image size, the integrators to run and the
//! bounds each property must hold to — and a runner that renders a case on one backend
//! (the f64 reference, the CPU twin or the GPU) and judges it.
//!
//! Properties, per case and backend ([`Property`]): every output finite; with constant τ,
//! alpha = 1 − exp(−τL) for the exact chord L (an analytic slab for box meshes, else the
//! reference's f64 trace); no step-cap hits; the same bits over three runs (one and two
//! rayon threads on the CPU backends); the twin's and GPU's images within the case's
//! bounds of the reference through the one tolerance helper (`crate::film::compare`), for
//! every integrator the case names. A case that f32 cannot bring to the default bounds
//! states its own (`bound_note`); a fault not fixed yet is a `known_failure`, reported
//! as KNOWN while it still fails and as a failure once it passes.
//!
//! `case.rs` holds the types (a case, its properties and bounds, the results),
//! `run.rs` the runner, `cases/` builds the catalogue, `meshes.rs` its meshes and
//! `check.rs` judges outputs; `sweep.rs` runs views at every size of a range.

mod case;
mod cases;
mod check;
mod meshes;
mod run;
pub mod sweep;

pub use case::{
    Backend, Bounds, Case, CaseResult, Check, MeshSpec, Property, Status, StressError, TfSpec,
};
pub use cases::{catalogue, find_case};
pub use meshes::build_mesh;
pub use run::{diff_image, render_case, run_case, Prepared, Session};

use std::path::{Path, PathBuf};

/// The folder of the shipped meshes and transfer functions.
pub fn data_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("data")
}
