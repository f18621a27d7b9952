//! The exact CPU reference renderer, the project's ground truth: f64 cell-to-cell ray
//! casting (Ma 1996 §3.3) with the optical model of [`crate::optics`] integrated exactly
//! on every piece where colour and extinction are linear. It shares no ray–tet code with
//! the GPU path: it exists to catch that path's bugs.
//!
//! Per ray:
//! 1. A deterministically perturbed copy of the ray is made for *decisions only* (below):
//!    it turns the exact degeneracies that test meshes are full of (axis rays along
//!    Kuhn-grid edges, through vertices, inside faces; an eye on a vertex) into general
//!    position. All geometry (t, field values, depth) stays the exact ray's.
//! 2. Starts (`starts.rs`): if the first counting point (t_near) lies in the mesh, the
//!    tet the line is in there (a BVH over tets); then every inward crossing of an
//!    exterior face within [t_near, t_far] (a BVH over exterior faces), in increasing t.
//!    Rays that leave a non-convex mesh and come back, or cross a cavity, simply have
//!    several entries.
//! 3. From each start, cell-to-cell marching through the neighbour array (`march.rs`)
//!    until the ray leaves the mesh; t never goes back, so nothing is counted twice.
//! 4. Each ray–tet segment is split at the transfer function's breakpoints and each piece
//!    integrated exactly ([`crate::optics::integrate_piece`]).
//!
//! Robustness (`line.rs`): every decision (which face a ray enters or leaves a tet
//! through, which exterior faces it enters) is the sign of a per-edge Plücker product
//! with the perturbed line, computed the same way by every tet and face that has the
//! edge, so neighbours never disagree: a ray cannot slip between two tets (leak) or be
//! handed to two (double count), and at a silhouette edge exactly one of the two faces
//! takes it. Exact zeros are broken consistently by edge direction (ascending ids count
//! as positive). A face's crossing is a function of its three edges alone, so the exit
//! of one tet is bit for bit the entry of the next. The step cap ([`step_cap`]) bounds
//! every walk, so there is never a hang; a tet whose signs admit no exit (possible only
//! if rounding beats the perturbation) exits by its face planes and is counted.
//!
//! Perturbation: the decision line's origin moves by [`PERTURBATION`] × the mesh's
//! bounding-box diagonal and its direction turns by [`PERTURBATION`] radians, each along
//! a fixed irrational combination of two axes normal to the ray (a deterministic basis of
//! the ray direction, the same for all parallel rays). Edge products that were exactly
//! zero become ~1e-11 × scene × edge length, against rounding of ~1e-16 × scene × edge
//! length. The crossings are the exact ray's barycentric weights (its own edge
//! products), so rays in general position get exactly their own integral, and an exact
//! ray through a vertex or along an edge gets zero weights there (zero-length segments,
//! whichever tets the decisions pick). An exact weight that contradicts a decision (the
//! exact ray passes outside the face by rounding, or by less than ~1e-11 × scene) is
//! clamped to zero, moving the crossing onto the face's boundary next to the exact one;
//! only for an exact ray in a face's plane is the perturbed crossing used, an error of at
//! most ~1e-11 × scene × the image's sensitivity to ray position, on such rays only. A
//! pixel centre exactly on a silhouette (a ray along a boundary face) falls on the side
//! the perturbation picks.
//!
//! Measured: within 1e-12 of every analytic truth in `tests/reference.rs` (rays along
//! edges and through vertices of Kuhn grids and of the unstructured cube included), 5e-15
//! from brute-force tet clipping on the shared meshes; integrating along the perturbed
//! ray instead gave errors of ~1e-11.

mod line;
mod march;
mod starts;

use crate::camera::{Camera, Ray};
use crate::film::Image;
use crate::mesh::TetMesh;
use crate::topology::Topology;
use crate::transfer::TransferFunction;
use glam::DVec3;
use line::Line;
use march::{march, RayState, Shading};
use rayon::prelude::*;
use starts::{Entry, EntryFinder, Locator};
use std::time::Instant;

/// Relative size of the deterministic perturbation of the decision line (of the scene
/// size for the origin, in radians for the direction).
pub const PERTURBATION: f64 = 1e-11;

/// Fixed irrational coefficients of the perturbation along the two normal axes:
/// √2 − 1 and (√5 − 1)/2 for the origin, 1/π and the Euler–Mascheroni constant for the
/// direction.
const ORIGIN_MIX: [f64; 2] = [0.414_213_562_373_095_1, 0.618_033_988_749_894_9];
const DIR_MIX: [f64; 2] = [std::f64::consts::FRAC_1_PI, 0.577_215_664_901_532_9];

/// The most tet steps one ray may take, all entries together: 64 × ∛n + 256. A ray
/// through a uniform mesh of n tets crosses about 2∛n tets; 32 times that leaves room
/// for strongly graded meshes.
pub fn step_cap(tets: usize) -> u32 {
    (64.0 * (tets as f64).cbrt().ceil() + 256.0).min(u32::MAX as f64) as u32
}

/// How to render an image. The field is chosen by the caller (the `field` slice).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RenderOptions {
    pub width: u32,
    pub height: u32,
    /// Early ray termination: stop once A reaches this opacity. `None` (the reference's
    /// default) integrates every ray to the end.
    pub termination: Option<f64>,
}

impl RenderOptions {
    pub fn new(width: u32, height: u32) -> Self {
        Self {
            width,
            height,
            termination: None,
        }
    }
}

/// Counts and timings of one render.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct RenderStats {
    pub pixels: u64,
    /// Pixels whose ray had at least one entry (inside start included).
    pub rays: u64,
    /// Entries through exterior faces plus inside starts.
    pub entries: u64,
    /// Inside starts (t_near in the mesh), also counted in `entries`.
    pub inside_starts: u64,
    pub tet_steps: u64,
    /// Rays stopped by [`step_cap`].
    pub step_cap_hits: u64,
    /// Steps whose exit came from face planes, not edge signs (see `march.rs`).
    pub fallback_steps: u64,
    /// Building the scene (BVHs); zero for [`Scene::render`].
    pub prep_seconds: f64,
    pub march_seconds: f64,
}

impl RenderStats {
    fn add(&mut self, sample: &RaySample) {
        self.pixels += 1;
        self.rays += (sample.entries > 0) as u64;
        self.entries += sample.entries as u64;
        self.inside_starts += sample.inside_start as u64;
        self.tet_steps += sample.steps as u64;
        self.step_cap_hits += sample.step_cap_hit as u64;
        self.fallback_steps += sample.fallback_steps as u64;
    }

    fn merge(&mut self, other: &RenderStats) {
        self.pixels += other.pixels;
        self.rays += other.rays;
        self.entries += other.entries;
        self.inside_starts += other.inside_starts;
        self.tet_steps += other.tet_steps;
        self.step_cap_hits += other.step_cap_hits;
        self.fallback_steps += other.fallback_steps;
    }
}

/// One ray's result, in f64.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RaySample {
    /// Premultiplied colour (the ray's light over black).
    pub rgb: DVec3,
    /// Opacity A = 1 − T.
    pub alpha: f64,
    /// t of the first point inside the mesh within [t_near, t_far]; +∞ if none.
    pub depth: f64,
    /// Entries through exterior faces plus the inside start.
    pub entries: u32,
    pub inside_start: bool,
    pub steps: u32,
    pub fallback_steps: u32,
    pub step_cap_hit: bool,
}

/// Everything the reference needs for one mesh, field and transfer function: the BVHs
/// over exterior faces and over tets, the scene's size, the transfer function and its
/// breakpoints. Build once, render many frames (a new transfer function does not
/// rebuild the BVHs: [`Scene::set_transfer_function`]).
pub struct Scene<'a> {
    pub mesh: &'a TetMesh,
    pub topology: &'a Topology,
    /// One value per mesh point.
    pub field: &'a [f64],
    tf: &'a TransferFunction,
    breakpoints: Vec<f64>,
    entries: EntryFinder,
    locator: Locator,
    centre: DVec3,
    /// Bounding-box diagonal (1 for an empty or single-point mesh).
    scale: f64,
    step_cap: u32,
}

impl<'a> Scene<'a> {
    /// # Panics
    /// If `field` does not have one value per point or `topology` is not the mesh's.
    pub fn new(
        mesh: &'a TetMesh,
        topology: &'a Topology,
        field: &'a [f64],
        tf: &'a TransferFunction,
    ) -> Self {
        assert_eq!(field.len(), mesh.points.len(), "one field value per point");
        assert_eq!(
            topology.neighbors.len(),
            mesh.tets.len(),
            "topology of this mesh"
        );
        let (lo, hi) = mesh.bounds();
        let diagonal = (hi - lo).length();
        let (centre, scale) = if diagonal.is_finite() && diagonal > 0.0 {
            ((lo + hi) * 0.5, diagonal)
        } else if lo.is_finite() {
            (lo, 1.0)
        } else {
            (DVec3::ZERO, 1.0)
        };
        Self {
            mesh,
            topology,
            field,
            tf,
            breakpoints: tf.breakpoints(),
            entries: EntryFinder::new(mesh, topology, scale),
            locator: Locator::new(mesh, scale),
            centre,
            scale,
            step_cap: step_cap(mesh.tets.len()),
        }
    }

    /// Replaces the transfer function, keeping the BVHs.
    pub fn set_transfer_function(&mut self, tf: &'a TransferFunction) {
        self.tf = tf;
        self.breakpoints = tf.breakpoints();
    }

    pub fn transfer_function(&self) -> &TransferFunction {
        self.tf
    }

    /// The mesh's bounding-box diagonal, the unit of the perturbation.
    pub fn scale(&self) -> f64 {
        self.scale
    }

    /// The most tet steps one ray may take ([`step_cap`] of the mesh).
    pub fn step_cap(&self) -> u32 {
        self.step_cap
    }

    fn shading(&self, termination: Option<f64>) -> Shading<'_> {
        Shading {
            tf: self.tf,
            breakpoints: &self.breakpoints,
            termination,
        }
    }

    /// Traces one ray in f64, stopping early at opacity `termination` if given.
    pub fn trace(&self, ray: &Ray, termination: Option<f64>) -> RaySample {
        trace_with(
            self,
            &self.shading(termination),
            ray,
            &mut Scratch::default(),
        )
    }

    /// Renders an image, rows in parallel; `row_done` is called once per finished row
    /// (for progress bars).
    pub fn render(
        &self,
        camera: &Camera,
        opts: &RenderOptions,
        row_done: &(dyn Fn() + Sync),
    ) -> (Image, RenderStats) {
        let start = Instant::now();
        let shading = self.shading(opts.termination);
        let (width, height) = (opts.width, opts.height);
        let mut image = Image::new(width, height);
        let row = (width as usize).max(1);
        let mut stats = image
            .rgba
            .par_chunks_mut(row)
            .zip(image.depth.par_chunks_mut(row))
            .enumerate()
            .map_init(Scratch::default, |scratch, (j, (rgba, depth))| {
                let mut stats = RenderStats::default();
                for (i, (rgba, depth)) in rgba.iter_mut().zip(depth).enumerate() {
                    let ray = camera.ray(i as u32, j as u32, width, height);
                    let s = trace_with(self, &shading, &ray, scratch);
                    stats.add(&s);
                    *rgba = [s.rgb.x, s.rgb.y, s.rgb.z, s.alpha].map(|v| v as f32);
                    *depth = s.depth as f32;
                }
                row_done();
                stats
            })
            .reduce(RenderStats::default, |mut a, b| {
                a.merge(&b);
                a
            });
        stats.march_seconds = start.elapsed().as_secs_f64();
        (image, stats)
    }
}

/// Reusable per-thread buffers.
#[derive(Default)]
struct Scratch {
    entries: Vec<Entry>,
    stack: Vec<u32>,
}

/// Two unit vectors normal to unit `n` and to each other, a smooth deterministic
/// function of `n` away from n.z = −1 (Duff et al. 2017).
fn normal_basis(n: DVec3) -> (DVec3, DVec3) {
    let sign = 1f64.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    (
        DVec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x),
        DVec3::new(b, sign + n.y * n.y * a, -n.y),
    )
}

/// The exact ray with its perturbed copy for decisions (see the module doc).
fn perturbed_line(scene: &Scene, ray: &Ray) -> Line {
    let (u, v) = normal_basis(ray.dir);
    let origin =
        ray.origin + (u * ORIGIN_MIX[0] + v * ORIGIN_MIX[1]) * (PERTURBATION * scene.scale);
    let dir = (ray.dir + (u * DIR_MIX[0] + v * DIR_MIX[1]) * PERTURBATION).normalize();
    Line::new(ray.origin, ray.dir, origin, dir, scene.centre)
}

/// Traces one ray through the scene in f64, with no early termination (the reference's
/// default).
pub fn trace_ray(scene: &Scene, ray: &Ray) -> RaySample {
    scene.trace(ray, None)
}

fn trace_with(scene: &Scene, shading: &Shading, ray: &Ray, scratch: &mut Scratch) -> RaySample {
    let (t_near, t_far) = (ray.t_near, ray.t_far);
    let mut sample = RaySample {
        rgb: DVec3::ZERO,
        alpha: 0.0,
        depth: f64::INFINITY,
        entries: 0,
        inside_start: false,
        steps: 0,
        fallback_steps: 0,
        step_cap_hit: false,
    };
    // Also refuses NaN ranges.
    let valid_range = t_near <= t_far;
    if !valid_range || ray.dir.length_squared() == 0.0 {
        return sample;
    }
    let line = perturbed_line(scene, ray);
    let (mesh, topology, field) = (scene.mesh, scene.topology, scene.field);
    let inside = scene
        .locator
        .locate(mesh, field, &line, t_near, &mut scratch.stack);
    let margin = 1e-6 * scene.scale;
    scene.entries.find(
        mesh,
        topology,
        field,
        &line,
        (t_near, t_far),
        margin,
        &mut scratch.stack,
        &mut scratch.entries,
    );
    let mut state = RayState::new(t_near);
    sample.inside_start = inside.is_some();
    for (k, start) in inside.iter().chain(scratch.entries.iter()).enumerate() {
        if state.finished {
            break;
        }
        if k == 0 {
            sample.depth = start.at.t.max(t_near);
        }
        sample.entries += 1;
        march(scene, shading, &line, *start, t_far, &mut state);
    }
    sample.rgb = state.composite.rgb;
    sample.alpha = state.composite.alpha();
    sample.steps = state.steps;
    sample.fallback_steps = state.fallback_steps;
    sample.step_cap_hit = state.step_cap_hit;
    sample
}

/// Builds the scene and renders one image: the reference's whole pipeline, with the
/// scene's construction timed as `prep_seconds`.
pub fn render(
    mesh: &TetMesh,
    topology: &Topology,
    field: &[f64],
    tf: &TransferFunction,
    camera: &Camera,
    opts: &RenderOptions,
) -> (Image, RenderStats) {
    let start = Instant::now();
    let scene = Scene::new(mesh, topology, field, tf);
    let prep_seconds = start.elapsed().as_secs_f64();
    let (image, mut stats) = scene.render(camera, opts, &|| {});
    stats.prep_seconds = prep_seconds;
    (image, stats)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normal_basis_is_orthonormal() {
        for n in [
            DVec3::Z,
            DVec3::NEG_Z,
            DVec3::X,
            DVec3::new(0.3, -0.4, 0.5).normalize(),
            DVec3::new(-1e-9, 2e-9, -1.0).normalize(),
        ] {
            let (u, v) = normal_basis(n);
            for (a, b) in [(u, v), (u, n), (v, n)] {
                assert!(a.dot(b).abs() < 1e-15);
            }
            assert!((u.length() - 1.0).abs() < 1e-15 && (v.length() - 1.0).abs() < 1e-15);
        }
    }

    #[test]
    fn an_empty_mesh_renders_transparent() {
        let mesh = TetMesh {
            points: vec![],
            tets: vec![],
            fields: vec![],
            report: Default::default(),
        };
        let topology = Topology::from_parts(&[], &[]).unwrap();
        let tf = TransferFunction {
            color: vec![(0.0, [1.0; 3])],
            tau: vec![(0.0, 1.0)],
        };
        let camera = Camera::new(DVec3::new(0.0, 0.0, 5.0), DVec3::ZERO, DVec3::Y);
        let (image, stats) = render(
            &mesh,
            &topology,
            &[],
            &tf,
            &camera,
            &RenderOptions::new(3, 2),
        );
        assert!(image.rgba.iter().all(|p| *p == [0.0; 4]));
        assert!(image.depth.iter().all(|d| *d == f32::INFINITY));
        assert_eq!((stats.pixels, stats.rays, stats.entries), (6, 0, 0));
    }

    #[test]
    fn a_corrupt_neighbour_loop_ends_at_the_step_cap() {
        let mesh = TetMesh {
            points: vec![DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::Z],
            tets: vec![[0, 1, 2, 3]],
            fields: vec![],
            report: Default::default(),
        };
        let mut topology = Topology::build(&mesh);
        // Leaving through the slanted face comes back in through the bottom, for ever.
        topology.neighbors[0][0] = 0;
        topology.neighbor_faces[0][0] = 3;
        let field = vec![0.0; 4];
        let tf = TransferFunction {
            color: vec![(0.0, [1.0; 3])],
            tau: vec![(0.0, 1.0)],
        };
        let scene = Scene::new(&mesh, &topology, &field, &tf);
        let ray = Ray {
            origin: DVec3::new(0.2, 0.3, -1.0),
            dir: DVec3::Z,
            t_near: 0.0,
            t_far: f64::INFINITY,
        };
        let sample = trace_ray(&scene, &ray);
        assert!(sample.step_cap_hit);
        assert_eq!(sample.steps, scene.step_cap());
        // Still only the one real chord: t never goes back.
        assert!((sample.alpha - -(-0.5f64).exp_m1()).abs() < 1e-15);
    }

    #[test]
    fn step_cap_grows_with_the_cube_root() {
        assert_eq!(step_cap(1), 320);
        assert_eq!(step_cap(1000), 64 * 10 + 256);
    }
}
