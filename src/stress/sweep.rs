//! The stress sweep (issue 9's "done when"): a few views at every image size of a range,
//! which no catalogue can hold, judged without the f64 reference renderer.
//!
//! - **Entries, at every size.** Per pixel, every exterior face through which the
//!   march's Plücker signs enter the mesh ([`entered_faces`], brute force) must be
//!   proposed by the GPU's raster and by the twin's (watertight: a face entered but not
//!   proposed is a lost stretch of the ray). Their number must equal the number of
//!   boundary faces an f64 ray enters ([`boundary_crossings`]) wherever that ray passes
//!   further than [`NEAR_EDGE_PX`] of a pixel from every boundary edge; nearer, either
//!   decision is right (the stretch it changes has a length of that order).
//! - **Chords, at every `march_every`-th size.** The GPU image under a constant τ
//!   (termination off) against 1 − exp(−τL) at every pixel, L the f64 sum over the
//!   boundary faces of exit t minus entry t (the mesh's boundary is closed), judged like
//!   the catalogue's chord property: relative to max(L, diagonal / 10), within 1e-5 plus
//!   the march's own Plücker error bound over the most grazing boundary crossing's
//!   |cos| ([`SweepSettings::chord_rel`]).
//!
//! The views lie in front of their cameras (no near-plane cut), as the chord sum assumes.

use super::{build_mesh, MeshSpec};
use crate::camera::Camera;
use crate::film::Image;
use crate::gpu::device::GpuContext;
use crate::gpu::entries::{Entries, EntriesPipelines};
use crate::gpu::layout::CameraUniform;
use crate::gpu::renderer::{GpuRenderOptions, GpuRenderer, PartGlobals};
use crate::gpu::twin::entries::rasterize;
use crate::gpu::twin::march::entered_faces;
use crate::gpu::visible_faces::{VisibleFaces, VisibleFacesPipelines};
use crate::gpu::{GpuMesh, MeshArrays};
use crate::mesh::TetMesh;
use crate::topology::Topology;
use crate::transfer::TransferFunction;
use glam::DVec3;
use rayon::prelude::*;
use serde::Serialize;
use std::time::Instant;

/// A ray nearer than this many pixels (at the crossing's depth) to a boundary edge may be
/// entered by either face of the edge, or by neither at a silhouette.
pub const NEAR_EDGE_PX: f64 = 1e-3;

/// |cos| between a ray and a face's normal below which the face counts as edge-on.
const EDGE_ON_COS: f64 = 1e-9;

/// One view of the sweep.
#[derive(Debug, Clone)]
pub struct SweepView {
    pub name: &'static str,
    pub about: &'static str,
    pub camera: Camera,
}

fn ortho(position: DVec3, focal: DVec3, up: DVec3, scale: f64) -> Camera {
    Camera {
        parallel: true,
        parallel_scale: scale,
        ..Camera::new(position, focal, up)
    }
}

/// The reported view (issue 9: the forebody along +x, zoomed on the cavity) and three
/// other axis views of the whole forebody box.
pub fn sweep_views() -> Vec<SweepView> {
    let centre = DVec3::new(1.0, 0.0, 0.0);
    vec![
        SweepView {
            name: "fb-x",
            about: "the reported view: +x, ortho scale 1.2, rays tangent to the cavity",
            camera: ortho(DVec3::new(-6.0, 0.0, 0.0), DVec3::ZERO, DVec3::Z, 1.2),
        },
        SweepView {
            name: "fb-nx",
            about: "-x, the whole box",
            camera: ortho(centre + DVec3::X * 12.0, centre, DVec3::Z, 4.2),
        },
        SweepView {
            name: "fb-y",
            about: "+y, the whole box",
            camera: ortho(centre - DVec3::Y * 12.0, centre, DVec3::Z, 4.2),
        },
        SweepView {
            name: "fb-z",
            about: "+z, the whole box",
            camera: ortho(centre - DVec3::Z * 12.0, centre, DVec3::Y, 4.2),
        },
    ]
}

/// What the sweep runs.
#[derive(Debug, Clone)]
pub struct SweepSettings {
    /// Square image sizes, both ends included.
    pub sizes: (u32, u32),
    /// March (chord check) every this many sizes from the first, and always the last;
    /// 1 marches every size.
    pub march_every: u32,
    /// The constant τ of the chord check (per world unit).
    pub tau: f64,
    /// The chord bound, relative to max(L, diagonal / 10):
    /// `chord_rel + grazing_ulps · u · R / (max(L, diagonal / 10) · |cos|)` at a pixel
    /// whose most grazing boundary crossing has |cos| between ray and face normal, R
    /// twice the mesh's sphere radius (a bound on |p| + |o| in the rebased frame). Only
    /// boundary crossings move a chord (interior ones hand t on unchanged), and the march
    /// places one from Plücker sides whose error is at most 24 u (|p| + |o|) times an
    /// edge (`plucker::side_error_bound`): along a ray at |cos| to the face that is
    /// 24 u R / |cos| of t, for each of the entry and the exit. Measured: relative
    /// error × |cos| ≤ 4.1e-8 on the reported view at 1023², 4.6e-7 at the worst pixel
    /// of all (fb-nx 896², a ray within 1e-3 px of an edge of the body, |cos| 3.0e-4):
    /// about 5.5 u R, within the 48 u R allowed.
    pub chord_rel: f64,
    pub grazing_ulps: f64,
}

impl Default for SweepSettings {
    fn default() -> Self {
        Self {
            sizes: (64, 1024),
            march_every: 16,
            tau: 0.2,
            // The 1e-5, and the Plücker error bound's 24 u for entry and exit.
            chord_rel: 1e-5,
            grazing_ulps: 48.0,
        }
    }
}

impl SweepSettings {
    /// Whether size `n` gets the march and its chord check.
    pub fn marches(&self, n: u32) -> bool {
        n == self.sizes.1 || (n - self.sizes.0) % self.march_every.max(1) == 0
    }
}

/// The boundary as the f64 ray of one pixel sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Crossings {
    /// Boundary faces entered and left, away from every edge.
    pub entries: u32,
    pub exits: u32,
    /// Σ exit t − Σ entry t over the crossings f64 finds (inside each face's three
    /// edges): the length of the ray inside the mesh.
    pub chord: f64,
    /// The ray passes within [`NEAR_EDGE_PX`] of a boundary edge, or along a face.
    pub near_edge: bool,
    /// The smallest |cos| between the ray and the normal of a face it crosses (1 for
    /// none): f32 places a crossing to within its error over this.
    pub grazing: f64,
}

/// Per pixel (row-major, row 0 at the top), the f64 crossings of the pixel's ray with the
/// mesh's boundary faces (`Topology::exterior_faces`, counter-clockwise from outside).
pub fn boundary_crossings(
    mesh: &TetMesh,
    topology: &Topology,
    camera: &Camera,
    width: u32,
    height: u32,
) -> Vec<Crossings> {
    let rays = camera.rays(width, height);
    let aspect = f64::from(width) / f64::from(height);
    let tan_half = (camera.view_angle.to_radians() * 0.5).tan();
    // World size of a pixel at ray parameter t.
    let pixel = |t: f64| {
        2.0 * if camera.parallel {
            camera.parallel_scale
        } else {
            t * tan_half
        } / f64::from(height)
    };
    let mut by_row: Vec<Vec<(u32, u32, u32)>> = vec![Vec::new(); height as usize];
    for (f, face) in topology.exterior_faces.iter().enumerate() {
        let ndc = face
            .vertices
            .map(|v| camera.to_ndc(mesh.points[v as usize], aspect));
        let (cols, rows) = if camera.parallel || ndc.iter().all(|p| p.z > 0.0) {
            let range = |v: [f64; 3], n: u32| {
                let lo = (v[0].min(v[1]).min(v[2]) - 2.0).floor().max(0.0);
                let hi = (v[0].max(v[1]).max(v[2]) + 2.0)
                    .ceil()
                    .min(f64::from(n) - 1.0);
                (lo as i64, hi as i64)
            };
            let xs = ndc.map(|p| (p.x + 1.0) * 0.5 * f64::from(width) - 0.5);
            let ys = ndc.map(|p| (1.0 - p.y) * 0.5 * f64::from(height) - 0.5);
            (range(xs, width), range(ys, height))
        } else {
            ((0, i64::from(width) - 1), (0, i64::from(height) - 1))
        };
        if cols.0 > cols.1 {
            continue;
        }
        for j in rows.0..=rows.1 {
            by_row[j as usize].push((f as u32, cols.0 as u32, cols.1 as u32));
        }
    }
    let rows: Vec<Vec<Crossings>> = by_row
        .par_iter()
        .enumerate()
        .map(|(j, faces)| {
            let none = Crossings {
                entries: 0,
                exits: 0,
                chord: 0.0,
                near_edge: false,
                grazing: 1.0,
            };
            let mut row = vec![none; width as usize];
            for &(f, c0, c1) in faces {
                let ids = topology.exterior_faces[f as usize].vertices;
                let p = ids.map(|v| mesh.points[v as usize]);
                let normal = (p[1] - p[0]).cross(p[2] - p[0]);
                for i in c0..=c1 {
                    let ray = rays.ray(i, j as u32);
                    let (o, d) = (ray.origin, ray.dir);
                    let denom = normal.dot(d);
                    let t = if denom != 0.0 {
                        normal.dot(p[0] - o) / denom
                    } else {
                        (p[0] - o).dot(d)
                    };
                    // The edges' Plücker sides and each edge line's distance from the ray.
                    let mut side = [0.0; 3];
                    let mut reach = [0.0; 3];
                    for k in 0..3 {
                        let (a, b) = (p[k], p[(k + 1) % 3]);
                        side[k] = d.dot((a - o).cross(b - a));
                        reach[k] = NEAR_EDGE_PX * pixel(t.abs()) * d.cross(b - a).length();
                    }
                    let within = |sign: f64| (0..3).all(|k| sign * side[k] >= -reach[k]);
                    if !within(1.0) && !within(-1.0) || t < ray.t_near || t > ray.t_far {
                        continue;
                    }
                    let cell = &mut row[i as usize];
                    // The chord takes every crossing f64 decides (near an edge both
                    // faces give the same t; at a silhouette the stretch is short). A
                    // ray exactly on an edge belongs to the face that runs the edge
                    // from its smaller vertex id, so two faces never both take it…
                    let inside = |sign: f64| {
                        (0..3).all(|k| {
                            sign * side[k] > 0.0 || side[k] == 0.0 && ids[k] < ids[(k + 1) % 3]
                        })
                    };
                    if denom != 0.0 && (inside(1.0) || inside(-1.0)) {
                        cell.chord += if denom < 0.0 { -t } else { t };
                        cell.grazing = cell.grazing.min(denom.abs() / normal.length());
                    }
                    // … the count only those clear of every edge.
                    let clear = |sign: f64| (0..3).all(|k| sign * side[k] > reach[k]);
                    let edge_on = denom.abs() <= EDGE_ON_COS * normal.length();
                    if edge_on || !(clear(1.0) || clear(-1.0)) {
                        cell.near_edge = true;
                    } else if denom < 0.0 {
                        cell.entries += 1;
                    } else {
                        cell.exits += 1;
                    }
                }
            }
            row
        })
        .collect();
    rows.into_iter().flatten().collect()
}

/// One view at one size.
#[derive(Debug, Clone, Serialize)]
pub struct SizeOutcome {
    pub view: &'static str,
    pub size: u32,
    /// Entries the march's signs take, over the image.
    pub sign_entries: u64,
    /// Entries the GPU's raster proposed (its total).
    pub gpu_candidates: u64,
    /// Faces the signs enter that the GPU's / the twin's raster did not propose.
    pub unproposed_gpu: u64,
    pub unproposed_twin: u64,
    /// Pixels away from every edge whose number of sign entries differs from the f64
    /// count of boundary faces entered, and pixels near an edge (not judged by count).
    pub count_mismatches: u64,
    pub near_edge_pixels: u64,
    /// The first pixel of a failure of the entry checks.
    pub first_bad_pixel: Option<(u32, u32)>,
    /// The worst relative chord error and its pixel, where the size was marched.
    pub chord_rel: Option<f64>,
    pub chord_at: Option<(u32, u32)>,
    /// The largest error over its pixel's bound (below 1 passes).
    pub chord_over_bound: Option<f64>,
    /// Pixels over the chord bound (away from edges, and near them: both fail).
    pub chord_failures: u64,
    pub chord_failures_near_edge: u64,
    pub seconds: f64,
}

impl SizeOutcome {
    pub fn passed(&self) -> bool {
        self.unproposed_gpu == 0
            && self.unproposed_twin == 0
            && self.count_mismatches == 0
            && self.chord_failures + self.chord_failures_near_edge == 0
    }

    pub fn header() -> String {
        format!(
            "{:<6} {:>5} {:>9} {:>9} {:>6} {:>6} {:>6} {:>6} {:>9} {:>6} {:>5} {:>7} {}",
            "view",
            "size",
            "entries",
            "cands",
            "unp-g",
            "unp-t",
            "count",
            "edge",
            "chord",
            "/bound",
            "fail",
            "s",
            "verdict"
        )
    }

    pub fn row(&self) -> String {
        let chord = self
            .chord_rel
            .map_or_else(|| "-".into(), |c| format!("{c:.2e}"));
        let over = self
            .chord_over_bound
            .map_or_else(|| "-".into(), |c| format!("{c:.3}"));
        format!(
            "{:<6} {:>5} {:>9} {:>9} {:>6} {:>6} {:>6} {:>6} {:>9} {:>6} {:>5} {:>7.2} {}",
            self.view,
            self.size,
            self.sign_entries,
            self.gpu_candidates,
            self.unproposed_gpu,
            self.unproposed_twin,
            self.count_mismatches,
            self.near_edge_pixels,
            chord,
            over,
            self.chord_failures + self.chord_failures_near_edge,
            self.seconds,
            if self.passed() { "pass" } else { "FAIL" }
        )
    }
}

/// The forebody with what every size shares: arrays and GPU pipelines for the entry
/// check, and a renderer under a constant τ for the chord check.
pub struct Sweep {
    mesh: TetMesh,
    topology: Topology,
    arrays: MeshArrays,
    ctx: GpuContext,
    gpu_mesh: GpuMesh,
    visible: VisibleFaces,
    entries: EntriesPipelines,
    renderer: GpuRenderer,
    globals: PartGlobals,
    settings: SweepSettings,
}

impl Sweep {
    pub fn new(ctx: GpuContext, settings: SweepSettings) -> Result<Self, String> {
        let mesh = build_mesh(&MeshSpec::Shipped("forebody.vtu"))?;
        let topology = Topology::build(&mesh);
        let field = mesh
            .default_field()
            .ok_or("the forebody has no field")?
            .values
            .clone();
        let arrays = MeshArrays::new(&mesh, &topology, &field).map_err(|e| e.to_string())?;
        let gpu_mesh = GpuMesh::from_arrays(&ctx, &arrays).map_err(|e| e.to_string())?;
        let pipelines = VisibleFacesPipelines::new(&ctx).map_err(|e| e.to_string())?;
        let visible = VisibleFaces::new(&ctx, &pipelines, &gpu_mesh).map_err(|e| e.to_string())?;
        let entries = EntriesPipelines::new(&ctx).map_err(|e| e.to_string())?;
        let tf = TransferFunction {
            color: vec![(-1e30, [1.0; 3]), (1e30, [1.0; 3])],
            tau: vec![(-1e30, settings.tau), (1e30, settings.tau)],
        };
        let renderer = GpuRenderer::new(ctx.clone(), &mesh, &topology, &field, &tf)
            .map_err(|e| e.to_string())?;
        let globals = PartGlobals::of(&mesh);
        Ok(Self {
            mesh,
            topology,
            arrays,
            ctx,
            gpu_mesh,
            visible,
            entries,
            renderer,
            globals,
            settings,
        })
    }

    pub fn settings(&self) -> &SweepSettings {
        &self.settings
    }

    /// Both checks of `view` at `n` × `n` (the chord one where [`SweepSettings::marches`]).
    pub fn run(&mut self, view: &SweepView, n: u32) -> Result<SizeOutcome, String> {
        let start = Instant::now();
        let camera = &view.camera;
        let cam = CameraUniform::rebased(camera, n, n, self.globals.origin, self.globals.radius);
        let mut entries = Entries::new(
            &self.ctx,
            &self.entries,
            &self.gpu_mesh,
            &self.visible,
            n,
            n,
        )
        .map_err(|e| e.to_string())?;
        let candidates = entries
            .build(&self.ctx, &self.visible, &cam)
            .map_err(|e| e.to_string())?;
        let visible = self
            .visible
            .select_visible(&self.ctx, &cam)
            .map_err(|e| e.to_string())?;
        let gpu = entries.read_lists(&self.ctx).map_err(|e| e.to_string())?;
        let twin = rasterize(&cam, &self.arrays, &visible);
        let truth = entered_faces(&cam, &self.arrays);
        let exact = boundary_crossings(&self.mesh, &self.topology, camera, n, n);

        let mut out = SizeOutcome {
            view: view.name,
            size: n,
            sign_entries: 0,
            gpu_candidates: u64::from(candidates),
            unproposed_gpu: 0,
            unproposed_twin: 0,
            count_mismatches: 0,
            near_edge_pixels: 0,
            first_bad_pixel: None,
            chord_rel: None,
            chord_at: None,
            chord_over_bound: None,
            chord_failures: 0,
            chord_failures_near_edge: 0,
            seconds: 0.0,
        };
        for j in 0..n {
            for i in 0..n {
                let p = (j * n + i) as usize;
                let (g, t) = (gpu.pixel(i, j), twin.pixel(i, j));
                let mut bad = false;
                for &f in &truth[p] {
                    if !g.iter().any(|e| e.face == f) {
                        out.unproposed_gpu += 1;
                        bad = true;
                    }
                    if !t.iter().any(|e| e.face == f) {
                        out.unproposed_twin += 1;
                        bad = true;
                    }
                }
                out.sign_entries += truth[p].len() as u64;
                if exact[p].near_edge {
                    out.near_edge_pixels += 1;
                } else if truth[p].len() != exact[p].entries as usize {
                    out.count_mismatches += 1;
                    bad = true;
                }
                if bad && out.first_bad_pixel.is_none() {
                    out.first_bad_pixel = Some((i, j));
                }
            }
        }
        if self.settings.marches(n) {
            let options = GpuRenderOptions {
                termination: 1.0,
                ..GpuRenderOptions::default()
            };
            let (image, _) = self
                .renderer
                .render(camera, n, n, &options)
                .map_err(|e| e.to_string())?;
            self.judge_chords(&image, &exact, &mut out);
        }
        out.seconds = start.elapsed().as_secs_f64();
        Ok(out)
    }

    fn judge_chords(&self, image: &Image, exact: &[Crossings], out: &mut SizeOutcome) {
        let (lo, hi) = self.mesh.bounds();
        let floor = (hi - lo).length() / 10.0;
        let mut worst = (0.0, (0, 0));
        // grazing_ulps · u · R (R = 2 × radius bounds |p| + |o|, rebased).
        let grazing =
            self.settings.grazing_ulps * f64::from(f32::EPSILON / 2.0) * 2.0 * self.globals.radius;
        let mut over = 0.0f64;
        for (k, (c, px)) in exact.iter().zip(&image.rgba).enumerate() {
            let measured = -(-f64::from(px[3])).ln_1p() / self.settings.tau;
            let rel = (measured - c.chord).abs() / c.chord.max(floor);
            let at = ((k as u32) % image.width, (k as u32) / image.width);
            if rel > worst.0 || rel.is_nan() {
                worst = (rel, at);
            }
            let bound = self.settings.chord_rel + grazing / (c.chord.max(floor) * c.grazing);
            over = over.max(rel / bound);
            if rel.is_nan() || rel > bound {
                if c.near_edge {
                    out.chord_failures_near_edge += 1;
                } else {
                    out.chord_failures += 1;
                }
            }
        }
        out.chord_rel = Some(worst.0);
        out.chord_at = Some(worst.1);
        out.chord_over_bound = Some(over);
    }
}
