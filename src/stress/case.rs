//! The stress suite's types: a case (mesh, camera, transfer function, size, integrators,
//! bounds), the properties it checks, and how it fared on a backend.

use crate::camera::Camera;
use crate::gpu::twin::Integrator;
use crate::transfer::TransferFunction;
use glam::DVec3;
use serde::Serialize;
use std::fmt;

/// How a case's mesh is made (see `meshes.rs`).
#[derive(Debug, Clone, PartialEq)]
pub enum MeshSpec {
    /// A Kuhn grid of `cells` over the box `lo..hi`, field `radial`.
    Kuhn {
        cells: [usize; 3],
        lo: DVec3,
        hi: DVec3,
    },
    /// A Kuhn grid n³ over the unit cube with every interior coordinate moved by up to
    /// `amplitude` cells (boundary coordinates stay, so the mesh is still the box).
    Jittered { n: usize, seed: u64, amplitude: f64 },
    /// A Kuhn grid n³ over the unit cube whose z-plane `layer + 1` is moved to `gap`
    /// (a fraction of a cell) above plane `layer`: slivers for a small gap, zero-volume
    /// tets for 0, inside a good mesh.
    Squashed { n: usize, layer: usize, gap: f64 },
    /// One of the shipped meshes in `data/` (`cube.vtu`, `forebody.vtu`).
    Shipped(&'static str),
    /// The tet (0,0,0), (1,0,0), (0,1,0), (0,0,1) with field 0 at the origin, 1 elsewhere.
    OneTet,
    /// Two Kuhn boxes n³, the unit cube and the unit cube moved by (1.5, 0, 0).
    TwoParts { n: usize },
}

/// A case's transfer function, resolved against the mesh's field when the case runs.
#[derive(Debug, Clone, PartialEq)]
pub enum TfSpec {
    /// White with the same τ everywhere: the chord property applies.
    Constant { tau: f64 },
    /// Given in field units.
    Explicit(TransferFunction),
    /// A shipped `data/tf_*.json`, in the field's units.
    Shipped(&'static str),
}

/// Which renderer a result is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Backend {
    /// The exact f64 reference (`crate::reference`).
    Cpu,
    /// The f32 CPU twin of the GPU stages (`crate::gpu::twin`).
    Twin,
    /// The WGSL path (`crate::gpu::renderer`).
    Gpu,
    /// The WGSL path in 2 and 4 parts (`crate::gpu::partitioned`, METIS; fewer parts
    /// for meshes with fewer tets): cut faces are new entry faces, and the leaks the
    /// suite looks for live where they meet.
    GpuParts2,
    GpuParts4,
}

impl Backend {
    pub const ALL: [Backend; 5] = [
        Backend::Cpu,
        Backend::Twin,
        Backend::Gpu,
        Backend::GpuParts2,
        Backend::GpuParts4,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Backend::Cpu => "cpu",
            Backend::Twin => "twin",
            Backend::Gpu => "gpu",
            Backend::GpuParts2 => "gpu-p2",
            Backend::GpuParts4 => "gpu-p4",
        }
    }

    /// Parts of a partitioned GPU backend (`None` for the others).
    pub fn parts(self) -> Option<usize> {
        match self {
            Backend::GpuParts2 => Some(2),
            Backend::GpuParts4 => Some(4),
            _ => None,
        }
    }
}

/// The bounds a case is judged by. [`Bounds::DEFAULT`] is the issue's.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Bounds {
    /// Exact integrator against the reference: PSNR at least this (dB) …
    pub min_psnr_db: f64,
    /// … and no channel of any pixel further than this.
    pub max_abs: f64,
    /// The reference's alpha against 1 − exp(−τL), absolute (constant τ only).
    pub cpu_chord_abs: f64,
    /// The twin's / GPU's chord −ln(1 − α)/τ against L, relative to max(L, diagonal/10)
    /// (below a tenth of the mesh's diagonal, f32 alpha's own rounding dominates), plus,
    /// where the chords are analytic, the Plücker error bound over the grazing |cos| of
    /// the box faces a ray enters and leaves by (`check::chord_verdict`).
    pub chord_rel: f64,
    /// The approximating integrators (fixed Δt, adaptive, preintegrated) against the
    /// reference: PSNR and max abs.
    pub approx_min_psnr_db: f64,
    pub approx_max_abs: f64,
}

impl Bounds {
    pub const DEFAULT: Bounds = Bounds {
        min_psnr_db: 60.0,
        max_abs: 2e-3,
        cpu_chord_abs: 1e-12,
        chord_rel: 1e-5,
        // Fixed Δt = ½ the paper's: measured 39–80 dB on the suite's meshes (its error
        // is the lattice's, first order in Δt; tests/gpu_twin.rs shows it converging).
        // Adaptive (× 0.5) and preintegrated (64²) are held to the same bound.
        approx_min_psnr_db: 30.0,
        approx_max_abs: 0.1,
    };
}

/// One case of the catalogue.
#[derive(Debug, Clone, PartialEq)]
pub struct Case {
    pub name: String,
    /// What it exercises, one line.
    pub about: &'static str,
    pub mesh: MeshSpec,
    pub camera: Camera,
    pub tf: TfSpec,
    pub width: u32,
    pub height: u32,
    /// GPU / twin integrators to run (the first is the exact one judged by `min_psnr_db`).
    pub integrators: Vec<Integrator>,
    /// The boxes whose union is the mesh, for the analytic chord (slab test).
    pub slabs: Option<Vec<(DVec3, DVec3)>>,
    pub bounds: Bounds,
    /// Why this case's bounds differ from [`Bounds::DEFAULT`].
    pub bound_note: Option<&'static str>,
    /// A fault of the f32 path (twin and GPU) not fixed yet: "PROPERTY, PROPERTY: what
    /// was measured and where the twin narrows it". The runner reports KNOWN while
    /// exactly those properties fail, and a failure otherwise (a fix is noticed).
    pub known_failure: Option<&'static str>,
    /// The same for the partitioned GPU backends only (a fault of the parts' path).
    pub known_failure_parts: Option<&'static str>,
    /// In the CI subset.
    pub ci: bool,
}

impl Case {
    /// The properties this case checks.
    pub fn properties(&self) -> Vec<Property> {
        let mut p = vec![
            Property::Finite,
            Property::NoCapHits,
            Property::Deterministic,
        ];
        if matches!(self.tf, TfSpec::Constant { .. }) {
            p.push(Property::Chord);
        }
        p.push(Property::MatchesReference);
        if self
            .integrators
            .iter()
            .any(|i| !matches!(i, Integrator::Exact))
        {
            p.push(Property::ApproxMatchesReference);
        }
        p
    }

    /// One line for `tetcast stress --list`.
    pub fn describe(&self) -> String {
        let c = &self.camera;
        let projection = if c.parallel {
            format!("ortho scale {}", c.parallel_scale)
        } else {
            format!("persp {}°", c.view_angle)
        };
        let props: Vec<&str> = self.properties().iter().map(|p| p.name()).collect();
        format!(
            "{:<28} {:>4}x{:<4} {:<3} {} | mesh {} | eye {:?} → {:?} {} | tf {} | {}{}",
            self.name,
            self.width,
            self.height,
            if self.ci { "ci" } else { "" },
            self.about,
            mesh_label(&self.mesh),
            c.position.to_array(),
            c.focal_point.to_array(),
            projection,
            tf_label(&self.tf),
            props.join(","),
            self.known_failure
                .or(self.known_failure_parts)
                .map(|k| format!(" | KNOWN: {k}"))
                .unwrap_or_default()
        )
    }
}

fn mesh_label(m: &MeshSpec) -> String {
    match m {
        MeshSpec::Kuhn { cells, lo, hi } => {
            format!("kuhn {cells:?} {:?}..{:?}", lo.to_array(), hi.to_array())
        }
        MeshSpec::Jittered { n, seed, amplitude } => {
            format!("kuhn {n}³ jitter {amplitude} seed {seed}")
        }
        MeshSpec::Squashed { n, layer, gap } => format!("kuhn {n}³ layer {layer} gap {gap:e}"),
        MeshSpec::Shipped(f) => f.to_string(),
        MeshSpec::OneTet => "one tet".into(),
        MeshSpec::TwoParts { n } => format!("two kuhn {n}³ boxes"),
    }
}

fn tf_label(t: &TfSpec) -> String {
    match t {
        TfSpec::Constant { tau } => format!("constant τ {tau:e}"),
        TfSpec::Explicit(tf) => format!("{} τ points", tf.tau.len()),
        TfSpec::Shipped(f) => f.to_string(),
    }
}

/// A property a case must show.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Property {
    /// No NaN or infinite value in colour, alpha or depth.
    Finite,
    /// Constant τ: alpha = 1 − exp(−τL) at every pixel.
    Chord,
    /// `step_cap_hits` = 0.
    NoCapHits,
    /// The same bits over three runs.
    Deterministic,
    /// Exact integrator against the reference (twin and GPU).
    MatchesReference,
    /// The approximating integrators (fixed Δt, adaptive, preintegrated) against the
    /// reference (twin and GPU).
    ApproxMatchesReference,
}

impl Property {
    pub fn name(self) -> &'static str {
        match self {
            Property::Finite => "finite",
            Property::Chord => "chord",
            Property::NoCapHits => "no-cap-hits",
            Property::Deterministic => "deterministic",
            Property::MatchesReference => "matches-reference",
            Property::ApproxMatchesReference => "approx-matches-reference",
        }
    }
}

/// One property's verdict with what was measured.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Check {
    pub property: Property,
    pub passed: bool,
    pub measured: String,
}

/// How a case fared on one backend.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    Pass,
    Fail,
    /// A known failure that still fails.
    Known,
    /// A known failure that now passes: the catalogue should drop its `known_failure`.
    Fixed,
}

impl Status {
    /// What a test or the CLI accepts.
    pub fn ok(self) -> bool {
        matches!(self, Status::Pass | Status::Known)
    }
}

impl fmt::Display for Status {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Status::Pass => "pass",
            Status::Fail => "FAIL",
            Status::Known => "KNOWN",
            Status::Fixed => "FIXED?",
        })
    }
}

/// The measured worst errors of one case on one backend, and the verdicts.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CaseResult {
    pub case: String,
    pub backend: Backend,
    /// Exact integrator against the reference (None on the CPU backend: it is the
    /// reference).
    pub psnr_db: Option<f64>,
    pub max_abs: Option<f64>,
    /// The worst approximating integrator against the reference.
    pub approx_psnr_db: Option<f64>,
    pub approx_max_abs: Option<f64>,
    /// Worst chord error (absolute alpha on the CPU, relative chord otherwise).
    pub chord_err: Option<f64>,
    pub step_cap_hits: u64,
    pub nonfinite: usize,
    pub deterministic: bool,
    pub checks: Vec<Check>,
    pub status: Status,
    pub seconds: f64,
}

impl CaseResult {
    /// The table's header, matching [`CaseResult::row`].
    pub fn header() -> String {
        format!(
            "{:<28} {:<5} {:>9} {:>9} {:>9} {:>9} {:>9} {:>4} {:>6}  status",
            "case", "back", "PSNR dB", "max abs", "approx dB", "approx abs", "chord", "cap", "secs"
        )
    }

    pub fn row(&self) -> String {
        let db = |x: Option<f64>| match x {
            Some(v) if v.is_infinite() && v > 0.0 => "inf".to_string(),
            Some(v) => format!("{v:.1}"),
            None => "-".into(),
        };
        let e = |x: Option<f64>| x.map_or("-".into(), |v| format!("{v:.1e}"));
        let failed: Vec<&str> = self
            .checks
            .iter()
            .filter(|c| !c.passed)
            .map(|c| c.property.name())
            .collect();
        format!(
            "{:<28} {:<5} {:>9} {:>9} {:>9} {:>9} {:>9} {:>4} {:>6.2}  {}{}",
            self.case,
            self.backend.name(),
            db(self.psnr_db),
            e(self.max_abs),
            db(self.approx_psnr_db),
            e(self.approx_max_abs),
            e(self.chord_err),
            self.step_cap_hits,
            self.seconds,
            self.status,
            if failed.is_empty() {
                String::new()
            } else {
                format!(" ({})", failed.join(", "))
            }
        )
    }
}

/// Why a case could not run at all.
#[derive(Debug, thiserror::Error)]
pub enum StressError {
    #[error("no case named \"{0}\" (tetcast stress --list)")]
    UnknownCase(String),
    #[error("case {case}: {message}")]
    Setup { case: String, message: String },
}
