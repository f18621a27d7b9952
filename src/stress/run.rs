//! The stress runner: a [`Session`] prepares a case once (mesh, transfer function,
//! reference image, exact chords) and renders it on the reference, the twin or the GPU;
//! `check.rs` judges the runs.

use super::check::{judge, Chords};
use super::{build_mesh, data_dir, Backend, Case, CaseResult, MeshSpec, StressError, TfSpec};
use crate::film::Image;
use crate::gpu::device::{ensure_runtime_dir, GpuContext};
use crate::gpu::partitioned::PartitionedRenderer;
use crate::gpu::renderer::{GpuRenderOptions, GpuRenderer};
use crate::gpu::twin::{Integrator, TwinOptions, TwinScene};
use crate::mesh::TetMesh;
use crate::reference::{RenderOptions, Scene};
use crate::topology::Topology;
use crate::transfer::{load_transfer_function, TfContext, TransferFunction};
use std::collections::HashMap;
use std::sync::Arc;
use std::time::Instant;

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
pub(super) struct Run {
    pub(super) images: Vec<Image>,
    pub(super) cap_hits: u64,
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
        Backend::Gpu | Backend::GpuParts2 | Backend::GpuParts4 => {
            gpu_runs(case, &prepared, session, backend.parts()).map_err(|message| {
                StressError::Setup {
                    case: case.name.clone(),
                    message,
                }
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
        Backend::Gpu | Backend::GpuParts2 | Backend::GpuParts4 => {
            gpu_runs(case, &prepared, session, backend.parts())
                .map_err(|message| StressError::Setup {
                    case: case.name.clone(),
                    message,
                })?
                .remove(0)
                .images
                .remove(0)
        }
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

/// One GPU renderer for a case: the whole mesh, or `parts` parts (at most one per tet).
enum AnyRenderer {
    Whole(Box<GpuRenderer>),
    Parts(Box<PartitionedRenderer>),
}

impl AnyRenderer {
    fn render(
        &mut self,
        camera: &crate::camera::Camera,
        (width, height): (u32, u32),
        options: &GpuRenderOptions,
    ) -> Result<(Image, u64), String> {
        match self {
            AnyRenderer::Whole(r) => r
                .render(camera, width, height, options)
                .map(|(image, s)| (image, s.step_cap_hits)),
            AnyRenderer::Parts(r) => r
                .render(camera, width, height, options)
                .map(|(image, s)| (image, s.step_cap_hits())),
        }
        .map_err(|e| e.to_string())
    }
}

/// Three GPU frames per integrator on one renderer (of `parts` parts when given).
fn gpu_runs(
    case: &Case,
    p: &Prepared,
    session: &mut Session,
    parts: Option<usize>,
) -> Result<Vec<Run>, String> {
    session.gpu()?;
    let ctx = session.gpu.clone().expect("made above");
    let (mesh, topology) = (&p.mesh.0, &p.mesh.1);
    let mut renderer = match parts {
        None => AnyRenderer::Whole(Box::new(
            GpuRenderer::new(ctx, mesh, topology, &p.field, &p.tf).map_err(|e| e.to_string())?,
        )),
        Some(n) => {
            let n = n.min(mesh.tets.len()).max(1);
            let partition = crate::partition::partition(
                mesh,
                topology,
                n,
                crate::partition::Partitioner::Metis,
                None,
            )
            .map_err(|e| e.to_string())?;
            AnyRenderer::Parts(Box::new(
                PartitionedRenderer::new(ctx, mesh, topology, &p.field, &p.tf, &partition)
                    .map_err(|e| e.to_string())?,
            ))
        }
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
            match renderer.render(&case.camera, (case.width, case.height), &options) {
                Ok((image, cap_hits)) => {
                    run.images.push(image);
                    run.cap_hits += cap_hits;
                }
                Err(e) => {
                    result = Err(e);
                    break 'runs;
                }
            }
        }
        if let Ok(runs) = &mut result {
            runs.push(run);
        }
    }
    result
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
