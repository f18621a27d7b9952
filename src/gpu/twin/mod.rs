//! CPU twins of the entry-list raster (`entries.rs`) and the cell-to-cell march
//! (`march.rs`, with its decisions in `plucker.rs` and its integrators in
//! `integrate.rs`): f32 over exactly the arrays the GPU holds ([`MeshArrays`],
//! [`CameraUniform`], the transfer function as control points), one function per shader
//! invocation, so that they read like the WGSL that follows and a GPU/CPU mismatch
//! narrows to one stage. They share no ray–tet code with `crate::reference`, which
//! judges them.
//!
//! A frame: visible faces (`crate::gpu::visible_faces`'s twin) → entry lists (count,
//! scan, fill, sort) → the eye's tet when a perspective eye is in the mesh → per pixel,
//! the march from each start, composited front to back.

pub mod entries;
pub mod integrate;
pub mod march;
pub mod plucker;
pub mod preintegrate;
pub mod skip;

use crate::camera::Camera;
use crate::film::Image;
use crate::gpu::layout::CameraUniform;
use crate::gpu::mesh_buffers::MeshArrays;
use crate::gpu::visible_faces::cpu_visible_faces;
use crate::mesh::TetMesh;
use crate::topology::Topology;
use crate::transfer::TransferFunction;
use entries::{locate_eye, rasterize, EntryLists, EyeStart};
use glam::Vec3;
use integrate::{TfLut, TfTable};
use march::{march_pixel, MarchInputs, PixelResult};
use plucker::DecisionLine;
use preintegrate::{MeshExtent, PreintegratedTable, TableLayout};
use rayon::prelude::*;

/// Early ray termination by default: stop at this opacity. A terminated pixel's error is
/// at most 1 − A (what is left to see behind it), so 0.999 keeps it within the image
/// tolerance's 2e-3 (src/film: 60 dB / 2e-3); 0.995 did not, by `bench skip`'s dense TF
/// (cube 512² max abs 5.0e-3, 55 dB).
pub const DEFAULT_TERMINATION: f32 = 0.999;

/// How each ray–tet segment is integrated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Integrator {
    /// Transfer-function pieces integrated exactly (series emission on thin sub-pieces).
    Exact,
    /// The paper's fixed Δt = 0.5 · min(l_x, l_y, l_z) / ∛n_e, times `dt_scale`.
    Fixed { dt_scale: f32 },
    /// The paper's adaptive rate: per tet, trapezoid steps from the TF's variation over
    /// the tet's scalar range (`integrate::adaptive_segment`); error bound per step
    /// `ADAPTIVE_EPSILON · dt_scale`.
    Adaptive { dt_scale: f32 },
    /// One lookup per tet segment in a table of the exact integral over (front s, back
    /// s, length), `size` samples per s axis (`preintegrate.rs`).
    Preintegrated { size: u32 },
}

impl Integrator {
    /// The march's step parameter (`MarchParams.dt`): Δt in world units for `Fixed`
    /// (`base_dt` is the mesh's [`base_dt`]), the per-step error bound ε for
    /// `Adaptive`, 0 for `Exact`.
    pub fn step_parameter(&self, base_dt: f32) -> f32 {
        match *self {
            Integrator::Exact | Integrator::Preintegrated { .. } => 0.0,
            Integrator::Fixed { dt_scale } => base_dt * dt_scale,
            Integrator::Adaptive { dt_scale } => integrate::ADAPTIVE_EPSILON * dt_scale,
        }
    }

    /// The name `--integrator` takes.
    pub fn name(&self) -> &'static str {
        match self {
            Integrator::Exact => "exact",
            Integrator::Fixed { .. } => "fixed",
            Integrator::Adaptive { .. } => "adaptive",
            Integrator::Preintegrated { .. } => "preintegrated",
        }
    }

    /// What the GPU path integrates with, for an image's metadata.
    pub fn description(&self) -> String {
        match *self {
            Integrator::Exact => {
                "exact (GPU f32: per-tet segments split at TF breakpoints)".to_string()
            }
            Integrator::Fixed { dt_scale } => format!(
                "fixed (GPU f32: paper's dt x {dt_scale}, one global lattice, trapezoid rule)"
            ),
            Integrator::Adaptive { dt_scale } => format!(
                "adaptive (GPU f32: trapezoid steps per tet from the TF's variation, \
                 error bound x {dt_scale})"
            ),
            Integrator::Preintegrated { size } => format!(
                "preintegrated (GPU f32: one lookup per tet segment in a {size}^2 x {} table \
                 of the exact integral over front s, back s and length)",
                (size / 4).max(8)
            ),
        }
    }

    /// The flag of this integrator's accuracy knob, if it has one.
    pub fn knob_flag(&self) -> Option<&'static str> {
        match self {
            Integrator::Exact => None,
            Integrator::Fixed { .. } | Integrator::Adaptive { .. } => Some("dt-scale"),
            Integrator::Preintegrated { .. } => Some("table-size"),
        }
    }

    /// The accuracy knob's value (`--dt-scale`, `--table-size`), if this integrator
    /// has one.
    pub fn knob(&self) -> Option<f32> {
        match *self {
            Integrator::Exact => None,
            Integrator::Fixed { dt_scale } | Integrator::Adaptive { dt_scale } => Some(dt_scale),
            Integrator::Preintegrated { size } => Some(size as f32),
        }
    }
}

/// Settings of a twin frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TwinOptions {
    pub integrator: Integrator,
    /// Stop a ray once A reaches this; 1 (or more) turns termination off.
    pub termination: f32,
}

impl Default for TwinOptions {
    fn default() -> Self {
        Self {
            integrator: Integrator::Exact,
            termination: DEFAULT_TERMINATION,
        }
    }
}

/// Counts of one twin frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct TwinStats {
    /// Pixels with at least one start.
    pub rays: u64,
    /// Starts: entries marched plus eye starts.
    pub entries: u64,
    pub tet_steps: u64,
    pub step_cap_hits: u64,
    /// Steps whose exit face came from the fallback (see `march.rs`).
    pub fallback_steps: u64,
}

/// `[f32; 3]` or `[f32; 4]` (a `vec4` point) as a `Vec3`.
pub(crate) fn v3(p: impl AsRef<[f32]>) -> Vec3 {
    let p = p.as_ref();
    Vec3::new(p[0], p[1], p[2])
}

/// A pixel's ray in mesh-local f32: `origin + t · dir` for t in `[t_near, t_far]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TwinRay {
    pub origin: Vec3,
    pub dir: Vec3,
    pub t_near: f32,
    pub t_far: f32,
    /// t from the eye (or view plane) to the ray's origin: added back to depths.
    pub t_offset: f32,
    pub right: Vec3,
    pub up: Vec3,
    pub orthographic: bool,
}

impl TwinRay {
    /// The line the march's and the raster's decisions are about.
    pub fn decision_line(&self) -> DecisionLine {
        DecisionLine::new(
            self.origin,
            self.dir,
            self.right,
            self.up,
            self.orthographic,
        )
    }
}

/// The ray through the centre of pixel (i, j), row j from the top: the camera module's
/// conventions, in f32 from the camera uniform, its origin on the uniform's rebased plane
/// (`CameraUniform::rebased`; t runs from there, `t_offset` more from the eye).
pub fn pixel_ray(camera: &CameraUniform, i: u32, j: u32) -> TwinRay {
    let x = 2.0 * (i as f32 + 0.5) / camera.width as f32 - 1.0;
    let y = 1.0 - 2.0 * (j as f32 + 0.5) / camera.height as f32;
    let (f, r, u) = (v3(camera.forward), v3(camera.right), v3(camera.up));
    let far = if camera.far >= f32::MAX {
        f32::INFINITY
    } else {
        camera.far
    };
    let origin = v3(camera.ray_base) + r * (x * camera.base_x) + u * (y * camera.base_y);
    let shift = camera.ray_shift;
    let (dir, t_near, t_far, t_offset) = if camera.is_orthographic() {
        (f, camera.near - shift, far - shift, shift)
    } else {
        let tan = camera.tan_half;
        let dir = (f + r * (x * tan * camera.aspect) + u * (y * tan)).normalize();
        let cos = dir.dot(f);
        (
            dir,
            (camera.near - shift) / cos,
            (far - shift) / cos,
            shift / cos,
        )
    };
    TwinRay {
        origin,
        dir,
        t_near,
        t_far,
        t_offset,
        right: r,
        up: u,
        orthographic: camera.is_orthographic(),
    }
}

/// The most tet steps one ray may take, all its starts together: 64 × ∛n + 256 (a ray
/// through a uniform mesh crosses about 2∛n tets).
pub fn step_cap(tets: usize) -> u32 {
    (64.0 * (tets as f64).cbrt().ceil() + 256.0).min(u32::MAX as f64) as u32
}

/// The paper's Δt before `dt_scale`: 0.5 · min(l_x, l_y, l_z) / ∛n_e.
pub fn base_dt(mesh: &TetMesh) -> f32 {
    let (lo, hi) = mesh.bounds();
    base_dt_of(lo, hi, mesh.tets.len())
}

/// [`base_dt`] of a mesh with bounds `lo`, `hi` and `tets` tets.
pub fn base_dt_of(lo: glam::DVec3, hi: glam::DVec3, tets: usize) -> f32 {
    let l = hi - lo;
    (0.5 * l.min_element() / (tets.max(1) as f64).cbrt()) as f32
}

/// Everything the twin needs for one mesh, field and transfer function.
pub struct TwinScene {
    pub arrays: MeshArrays,
    pub tf: TfTable,
    pub lut: TfLut,
    pub base_dt: f32,
    pub step_cap: u32,
    /// Rays start on the sphere of this radius about the arrays' origin (as the GPU's).
    pub radius: f64,
    /// The mesh's field range and longest edge, for `Preintegrated`'s table.
    extent: MeshExtent,
    /// `Preintegrated`'s table, built for the last size asked for.
    preintegrated: std::sync::Mutex<Option<std::sync::Arc<PreintegratedTable>>>,
}

/// One twin frame's intermediate products, for the tests.
pub struct TwinFrame {
    pub camera: CameraUniform,
    pub visible: Vec<u32>,
    pub entries: EntryLists,
    pub eye: Option<EyeStart>,
}

impl TwinScene {
    /// # Panics
    /// If the mesh does not fit the GPU arrays' u32 indices or `field` is not one value
    /// per point.
    pub fn new(mesh: &TetMesh, topology: &Topology, field: &[f64], tf: &TransferFunction) -> Self {
        let arrays = MeshArrays::new(mesh, topology, field).expect("mesh arrays");
        let tf = TfTable::new(tf);
        Self {
            lut: TfLut::new(&tf),
            tf,
            base_dt: base_dt(mesh),
            step_cap: step_cap(mesh.tets.len()),
            radius: crate::gpu::renderer::PartGlobals::of(mesh).radius,
            extent: MeshExtent::of(&arrays),
            arrays,
            preintegrated: Default::default(),
        }
    }

    /// `Preintegrated`'s table of `size` samples per s axis (built once per size).
    pub fn preintegrated_table(&self, size: u32) -> std::sync::Arc<PreintegratedTable> {
        let mut slot = self.preintegrated.lock().unwrap_or_else(|e| e.into_inner());
        match slot.as_ref() {
            Some(table) if table.layout.size == size => table.clone(),
            _ => {
                let layout = TableLayout::new(self.extent, &self.tf, size);
                let table = std::sync::Arc::new(PreintegratedTable::new(&self.tf, layout));
                *slot = Some(table.clone());
                table
            }
        }
    }

    /// The raster stage and the eye's tet for `camera` at `width` × `height`.
    pub fn prepare(&self, camera: &Camera, width: u32, height: u32) -> TwinFrame {
        let uniform =
            CameraUniform::rebased(camera, width, height, self.arrays.origin, self.radius);
        let visible = cpu_visible_faces(&uniform, &self.arrays);
        let entries = rasterize(&uniform, &self.arrays, &visible);
        let eye = if uniform.is_orthographic() {
            None
        } else {
            locate_eye(&self.arrays, v3(uniform.origin))
        };
        TwinFrame {
            camera: uniform,
            visible,
            entries,
            eye,
        }
    }

    /// Marches every pixel of a prepared frame, rows in parallel.
    pub fn march(&self, frame: &TwinFrame, opts: &TwinOptions) -> (Image, TwinStats) {
        let camera = &frame.camera;
        let dt = opts.integrator.step_parameter(self.base_dt);
        let table = match opts.integrator {
            Integrator::Preintegrated { size } => Some(self.preintegrated_table(size)),
            _ => None,
        };
        let inputs = MarchInputs {
            mesh: &self.arrays,
            tf: &self.tf,
            lut: &self.lut,
            preintegrated: table.as_deref(),
            integrator: opts.integrator,
            dt,
            termination: opts.termination,
            step_cap: self.step_cap,
        };
        let (width, height) = (camera.width, camera.height);
        let mut image = Image::new(width, height);
        let row = (width as usize).max(1);
        let stats = image
            .rgba
            .par_chunks_mut(row)
            .zip(image.depth.par_chunks_mut(row))
            .enumerate()
            .map(|(j, (rgba, depth))| {
                let mut stats = TwinStats::default();
                for (i, (rgba, depth)) in rgba.iter_mut().zip(depth).enumerate() {
                    let (i, j) = (i as u32, j as u32);
                    let ray = pixel_ray(camera, i, j);
                    let r: PixelResult =
                        march_pixel(&inputs, &ray, frame.entries.pixel(i, j), frame.eye);
                    *rgba = r.rgba;
                    *depth = r.depth;
                    stats.rays += (r.starts > 0) as u64;
                    stats.entries += r.starts as u64;
                    stats.tet_steps += r.steps as u64;
                    stats.step_cap_hits += r.step_cap_hit as u64;
                    stats.fallback_steps += r.fallback_steps as u64;
                }
                stats
            })
            .reduce(TwinStats::default, |a, b| TwinStats {
                rays: a.rays + b.rays,
                entries: a.entries + b.entries,
                tet_steps: a.tet_steps + b.tet_steps,
                step_cap_hits: a.step_cap_hits + b.step_cap_hits,
                fallback_steps: a.fallback_steps + b.fallback_steps,
            });
        (image, stats)
    }
}

/// Renders one image with the twins: scene, raster, march.
#[allow(clippy::too_many_arguments)]
pub fn render_twin(
    mesh: &TetMesh,
    topology: &Topology,
    field: &[f64],
    tf: &TransferFunction,
    camera: &Camera,
    width: u32,
    height: u32,
    opts: &TwinOptions,
) -> (Image, TwinStats) {
    let scene = TwinScene::new(mesh, topology, field, tf);
    let frame = scene.prepare(camera, width, height);
    scene.march(&frame, opts)
}
