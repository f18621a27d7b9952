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
//! `cases.rs` builds the catalogue, `meshes.rs` its meshes, `check.rs` judges outputs.

mod cases;
mod check;
mod meshes;

pub use cases::catalogue;
pub use meshes::build_mesh;

use crate::camera::Camera;
use crate::film::{compare, Image};
use crate::gpu::device::{ensure_runtime_dir, GpuContext};
use crate::gpu::renderer::{GpuRenderOptions, GpuRenderer};
use crate::gpu::twin::{Integrator, TwinOptions, TwinScene};
use crate::mesh::TetMesh;
use crate::reference::{RenderOptions, Scene};
use crate::topology::Topology;
use crate::transfer::{load_transfer_function, TfContext, TransferFunction};
use check::{chord_errors, count_nonfinite, Chords};
use glam::DVec3;
use serde::Serialize;
use std::collections::HashMap;
use std::fmt;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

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
}

impl Backend {
    pub const ALL: [Backend; 3] = [Backend::Cpu, Backend::Twin, Backend::Gpu];

    pub fn name(self) -> &'static str {
        match self {
            Backend::Cpu => "cpu",
            Backend::Twin => "twin",
            Backend::Gpu => "gpu",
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
    /// (below a tenth of the mesh's diagonal, f32 alpha's own rounding dominates).
    pub chord_rel: f64,
    /// Fixed-Δt integrators against the reference: PSNR and max abs.
    pub fixed_min_psnr_db: f64,
    pub fixed_max_abs: f64,
}

impl Bounds {
    pub const DEFAULT: Bounds = Bounds {
        min_psnr_db: 60.0,
        max_abs: 2e-3,
        cpu_chord_abs: 1e-12,
        chord_rel: 1e-5,
        // Fixed Δt = ½ the paper's: measured 39–80 dB on the suite's meshes (its error
        // is the lattice's, first order in Δt; tests/gpu_twin.rs shows it converging).
        fixed_min_psnr_db: 30.0,
        fixed_max_abs: 0.1,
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
            .any(|i| matches!(i, Integrator::Fixed { .. }))
        {
            p.push(Property::FixedMatchesReference);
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
    /// Fixed-Δt integrators against the reference (twin and GPU).
    FixedMatchesReference,
}

impl Property {
    pub fn name(self) -> &'static str {
        match self {
            Property::Finite => "finite",
            Property::Chord => "chord",
            Property::NoCapHits => "no-cap-hits",
            Property::Deterministic => "deterministic",
            Property::MatchesReference => "matches-reference",
            Property::FixedMatchesReference => "fixed-matches-reference",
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
    /// The worst fixed-Δt integrator against the reference.
    pub fixed_psnr_db: Option<f64>,
    pub fixed_max_abs: Option<f64>,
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
            "case", "back", "PSNR dB", "max abs", "fixed dB", "fixed abs", "chord", "cap", "secs"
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
            db(self.fixed_psnr_db),
            e(self.fixed_max_abs),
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

/// A case's mesh and transfer function made once, with the reference image and the
/// exact chords, shared by the backends.
pub struct Prepared {
    pub mesh: Arc<(TetMesh, Topology)>,
    pub field: Vec<f64>,
    pub tf: TransferFunction,
    /// The reference image (termination off) and its counts.
    pub reference: Image,
    pub reference_cap_hits: u64,
    /// Per pixel: the exact chord (constant τ only).
    pub chords: Option<Chords>,
}

/// What runs of several cases share: the GPU context, shipped meshes, the last case's
/// preparation.
#[derive(Default)]
pub struct Session {
    gpu: Option<GpuContext>,
    shipped: HashMap<&'static str, Arc<(TetMesh, Topology)>>,
    prepared: Option<(String, Arc<Prepared>)>,
}

/// The folder of the shipped meshes and transfer functions.
pub fn data_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("data")
}

/// The catalogue's case called `name`.
pub fn find_case(name: &str) -> Result<Case, StressError> {
    catalogue()
        .into_iter()
        .find(|c| c.name == name)
        .ok_or_else(|| StressError::UnknownCase(name.to_string()))
}

impl Session {
    pub fn new() -> Self {
        Self::default()
    }

    /// The GPU context, made on first use (lavapipe when there is no hardware adapter).
    pub fn gpu(&mut self) -> Result<&GpuContext, String> {
        if self.gpu.is_none() {
            ensure_runtime_dir();
            self.gpu = Some(GpuContext::new(None).map_err(|e| e.to_string())?);
        }
        Ok(self.gpu.as_ref().expect("made above"))
    }

    fn mesh(&mut self, spec: &MeshSpec) -> Result<Arc<(TetMesh, Topology)>, String> {
        if let MeshSpec::Shipped(file) = spec {
            if let Some(m) = self.shipped.get(file) {
                return Ok(m.clone());
            }
        }
        let mesh = build_mesh(spec)?;
        let topology = Topology::build(&mesh);
        let made = Arc::new((mesh, topology));
        if let MeshSpec::Shipped(file) = spec {
            self.shipped.insert(file, made.clone());
        }
        Ok(made)
    }

    /// The case's mesh, transfer function, reference image and chords (cached for the
    /// next backend of the same case).
    pub fn prepare(&mut self, case: &Case) -> Result<Arc<Prepared>, StressError> {
        if let Some((name, p)) = &self.prepared {
            if *name == case.name {
                return Ok(p.clone());
            }
        }
        let setup = |message: String| StressError::Setup {
            case: case.name.clone(),
            message,
        };
        let mesh = self.mesh(&case.mesh).map_err(setup)?;
        let field = mesh
            .0
            .default_field()
            .ok_or_else(|| setup("the mesh has no field".into()))?;
        let tf = resolve_tf(&case.tf, &mesh.0, field.values.as_slice()).map_err(setup)?;
        let field = field.values.clone();
        let scene = Scene::new(&mesh.0, &mesh.1, &field, &tf);
        let options = RenderOptions::new(case.width, case.height);
        let (reference, stats) = scene.render(&case.camera, &options, &|| {});
        let chords = match case.tf {
            TfSpec::Constant { tau } => Some(Chords::new(case, &scene, tau)),
            _ => None,
        };
        let p = Arc::new(Prepared {
            mesh,
            field,
            tf,
            reference,
            reference_cap_hits: stats.step_cap_hits,
            chords,
        });
        self.prepared = Some((case.name.clone(), p.clone()));
        Ok(p)
    }
}

fn resolve_tf(spec: &TfSpec, mesh: &TetMesh, field: &[f64]) -> Result<TransferFunction, String> {
    Ok(match spec {
        TfSpec::Constant { tau } => TransferFunction {
            color: vec![(-1e30, [1.0; 3]), (1e30, [1.0; 3])],
            tau: vec![(-1e30, *tau), (1e30, *tau)],
        },
        TfSpec::Explicit(tf) => tf.clone(),
        TfSpec::Shipped(file) => {
            let (lo, hi) = field
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                    (a.min(v), b.max(v))
                });
            let _ = mesh;
            let ctx = TfContext {
                field_range: (lo, hi),
                range: None,
                unit_distance: 1.0,
            };
            load_transfer_function(&data_dir().join(file), &ctx)
                .map_err(|e| e.to_string())?
                .tf
        }
    })
}

/// The images and counts of one run of every integrator.
struct Run {
    images: Vec<Image>,
    cap_hits: u64,
}

fn bits(image: &Image) -> (Vec<u32>, Vec<u32>) {
    (
        image.rgba.iter().flatten().map(|v| v.to_bits()).collect(),
        image.depth.iter().map(|v| v.to_bits()).collect(),
    )
}

/// Renders `case` on `backend` three times and judges every property. Setup errors
/// (no GPU, a mesh the GPU cannot hold) are failures of the run, not of a property.
pub fn run_case(
    case: &Case,
    backend: Backend,
    session: &mut Session,
) -> Result<CaseResult, StressError> {
    let prepared = session.prepare(case)?;
    let start = Instant::now();
    let runs = match backend {
        Backend::Cpu => cpu_runs(case, &prepared),
        Backend::Twin => twin_runs(case, &prepared),
        Backend::Gpu => {
            gpu_runs(case, &prepared, session).map_err(|message| StressError::Setup {
                case: case.name.clone(),
                message,
            })?
        }
    };
    let seconds = start.elapsed().as_secs_f64();
    Ok(judge(case, backend, &prepared, &runs, seconds))
}

/// The images of one case on one backend (first run, every integrator), for `--case`.
pub fn render_case(
    case: &Case,
    backend: Backend,
    session: &mut Session,
) -> Result<(Image, Image), StressError> {
    let prepared = session.prepare(case)?;
    let image = match backend {
        Backend::Cpu => prepared.reference.clone(),
        Backend::Twin => twin_images(case, &prepared).0.remove(0),
        Backend::Gpu => gpu_runs(case, &prepared, session)
            .map_err(|message| StressError::Setup {
                case: case.name.clone(),
                message,
            })?
            .remove(0)
            .images
            .remove(0),
    };
    Ok((image, prepared.reference.clone()))
}

/// The reference under the global pool, one thread and two threads.
fn cpu_runs(case: &Case, p: &Prepared) -> Vec<Run> {
    let scene = Scene::new(&p.mesh.0, &p.mesh.1, &p.field, &p.tf);
    let options = RenderOptions::new(case.width, case.height);
    let mut runs = vec![Run {
        images: vec![p.reference.clone()],
        cap_hits: p.reference_cap_hits,
    }];
    for threads in [1, 2] {
        let (image, stats) = with_threads(threads, || scene.render(&case.camera, &options, &|| {}));
        runs.push(Run {
            images: vec![image],
            cap_hits: stats.step_cap_hits,
        });
    }
    runs
}

fn with_threads<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("a rayon pool")
        .install(f)
}

fn twin_options(integrator: Integrator) -> TwinOptions {
    TwinOptions {
        integrator,
        termination: 1.0,
    }
}

fn twin_images(case: &Case, p: &Prepared) -> (Vec<Image>, u64) {
    let scene = TwinScene::new(&p.mesh.0, &p.mesh.1, &p.field, &p.tf);
    let frame = scene.prepare(&case.camera, case.width, case.height);
    let mut cap_hits = 0;
    let images = case
        .integrators
        .iter()
        .map(|&i| {
            let (image, stats) = scene.march(&frame, &twin_options(i));
            cap_hits += stats.step_cap_hits;
            image
        })
        .collect();
    (images, cap_hits)
}

/// The twin under the global pool, one thread and two threads.
fn twin_runs(case: &Case, p: &Prepared) -> Vec<Run> {
    let (images, cap_hits) = twin_images(case, p);
    let mut runs = vec![Run { images, cap_hits }];
    for threads in [1, 2] {
        let (images, cap_hits) = with_threads(threads, || twin_images(case, p));
        runs.push(Run { images, cap_hits });
    }
    runs
}

/// Three GPU frames per integrator on one renderer.
fn gpu_runs(case: &Case, p: &Prepared, session: &mut Session) -> Result<Vec<Run>, String> {
    session.gpu()?;
    let ctx = session.gpu.take().expect("made above");
    let mut renderer = match GpuRenderer::new(ctx, &p.mesh.0, &p.mesh.1, &p.field, &p.tf) {
        Ok(r) => r,
        Err(e) => return Err(e.to_string()),
    };
    let mut result = Ok(Vec::new());
    'runs: for _ in 0..3 {
        let mut run = Run {
            images: Vec::new(),
            cap_hits: 0,
        };
        for &integrator in &case.integrators {
            let options = GpuRenderOptions {
                integrator,
                termination: 1.0,
            };
            match renderer.render(&case.camera, case.width, case.height, &options) {
                Ok((image, stats)) => {
                    run.images.push(image);
                    run.cap_hits += stats.step_cap_hits;
                }
                Err(e) => {
                    result = Err(e.to_string());
                    break 'runs;
                }
            }
        }
        if let Ok(runs) = &mut result {
            runs.push(run);
        }
    }
    session.gpu = Some(renderer.into_context());
    result
}

fn judge(case: &Case, backend: Backend, p: &Prepared, runs: &[Run], seconds: f64) -> CaseResult {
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
                let (worst, at) = chord_errors(chords, &first.images[0]);
                (
                    Some(worst),
                    worst <= b.chord_rel,
                    format!("relative chord error {worst:.2e} at pixel {at:?}"),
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
    let (mut psnr_db, mut max_abs, mut fixed_psnr_db, mut fixed_max_abs) = (None, None, None, None);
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
                (b.fixed_min_psnr_db, b.fixed_max_abs)
            };
            let (db_slot, abs_slot) = if exact {
                (&mut psnr_db, &mut max_abs)
            } else {
                (&mut fixed_psnr_db, &mut fixed_max_abs)
            };
            *db_slot = Some(db_slot.map_or(d.psnr_db, |v: f64| v.min(d.psnr_db)));
            *abs_slot = Some(abs_slot.map_or(d.max_abs, |v: f64| v.max(d.max_abs)));
            checks.push(Check {
                property: if exact {
                    Property::MatchesReference
                } else {
                    Property::FixedMatchesReference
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
    let known = case.known_failure.filter(|_| backend != Backend::Cpu);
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
        fixed_psnr_db,
        fixed_max_abs,
        chord_err,
        step_cap_hits: cap_hits,
        nonfinite,
        deterministic,
        checks,
        status,
        seconds,
    }
}

/// |actual − expected| per channel, scaled so that the largest difference is 1 (alpha 1
/// everywhere), for `tetcast stress --case`.
pub fn diff_image(actual: &Image, expected: &Image) -> Image {
    let mut out = Image::new(actual.width, actual.height);
    let mut largest = 0.0f32;
    for (a, e) in actual.rgba.iter().zip(&expected.rgba) {
        for c in 0..4 {
            largest = largest.max((a[c] - e[c]).abs());
        }
    }
    let scale = if largest > 0.0 { 1.0 / largest } else { 0.0 };
    for ((o, a), e) in out.rgba.iter_mut().zip(&actual.rgba).zip(&expected.rgba) {
        let d = |c: usize| (a[c] - e[c]).abs().max((a[3] - e[3]).abs()) * scale;
        *o = [d(0), d(1), d(2), 1.0];
    }
    out
}
