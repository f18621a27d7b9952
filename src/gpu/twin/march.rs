//! CPU twin of the march shader: from each of a pixel's starts (the eye's tet, then its
//! entries front to back), cell to cell through the neighbour array until the ray leaves
//! the mesh, integrating only over the ray's `[t_near, t_far]` and never over a stretch
//! twice, with early ray termination and a step cap. Per pixel, over plain slices.
//!
//! **Exit face.** In each tet the six edges' sides are taken from [`edge_side`] (canonical
//! order, ties by the one perturbation of `plucker.rs`); the exit face is the one whose
//! three edges, run in its outward order, all have the line on their positive side (for
//! the crossing line, the side products of an outward triangle's edges all share the sign
//! of `d · n`). A shared face gets the same three sides in both its tets, so the exit of
//! one is the entry of the next bit for bit: rays through edges and vertices neither leak
//! nor loop. When rounding (or an entry the raster gave by its own rule beside an edge)
//! leaves no face all positive, the face other than the entry face with the largest
//! smallest side is taken and counted as a fallback step; `t` never goes back, so
//! nothing is counted twice, and the step cap ends any walk.
//!
//! **Crossings.** The point where the line crosses a face has barycentric weights
//! proportional to the side products of the opposite edges; `t` and the field there are
//! the weighted means of the vertices' `(p − o) · d` and scalars.

use super::entries::{entry_t, project, Entry, EyeStart};
use super::integrate::{
    adaptive_segment, exact_segment, fixed_segment, termination_depth, Composite, TfCursor, TfLut,
    TfTable,
};
use super::plucker::{edge_side, DecisionLine, Side};
use super::preintegrate::{preintegrated_segment, PreintegratedTable};
use super::{pixel_ray, v3, Integrator, TwinRay};
use crate::gpu::layout::CameraUniform;
use crate::gpu::mesh_buffers::MeshArrays;
use crate::topology::{FACE_VERTICES, NO_NEIGHBOR};
use glam::Vec3;
use rayon::prelude::*;

/// Local vertex pairs of a tet's six edges; [`EDGE_OF`] maps a pair back to its index.
const EDGES: [[usize; 2]; 6] = [[0, 1], [0, 2], [0, 3], [1, 2], [1, 3], [2, 3]];
const EDGE_OF: [[usize; 4]; 4] = [[6, 0, 1, 2], [0, 6, 3, 4], [1, 3, 6, 5], [2, 4, 5, 6]];

/// "No local face" (a start at the eye has no entry face).
const NO_LOCAL_FACE: usize = 4;

/// What the march reads: the mesh arrays, the transfer function and the frame's settings.
pub struct MarchInputs<'a> {
    pub mesh: &'a MeshArrays,
    pub tf: &'a TfTable,
    /// The sampled TF of `Fixed` and `Adaptive`.
    pub lut: &'a TfLut,
    /// `Preintegrated`'s table (`None` for the other integrators).
    pub preintegrated: Option<&'a PreintegratedTable>,
    pub integrator: Integrator,
    /// [`Integrator::step_parameter`]: Δt of `Fixed` (world units), ε of `Adaptive`.
    pub dt: f32,
    /// Stop once A reaches this; ≥ 1 never stops.
    pub termination: f32,
    pub step_cap: u32,
}

/// One pixel's result.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PixelResult {
    /// Premultiplied RGBA.
    pub rgba: [f32; 4],
    /// t of the first point integrated (+∞ if none).
    pub depth: f32,
    /// Starts marched: entries plus the eye start.
    pub starts: u32,
    pub steps: u32,
    pub fallback_steps: u32,
    pub step_cap_hit: bool,
}

/// A tet's vertices as the march sees them, and the line's side of each edge.
struct TetView {
    ids: [u32; 4],
    points: [Vec3; 4],
    sides: [Side; 6],
}

impl TetView {
    fn new(mesh: &MeshArrays, line: &DecisionLine, tet: u32) -> Self {
        let ids = mesh.tets[tet as usize];
        let points = ids.map(|v| v3(mesh.points[v as usize]));
        let sides = EDGES.map(|[i, j]| {
            if ids[i] < ids[j] {
                edge_side(line, points[i], points[j])
            } else {
                edge_side(line, points[j], points[i]).reversed()
            }
        });
        Self { ids, points, sides }
    }

    /// The side of the directed edge from local vertex `i` to `j`.
    fn side(&self, i: usize, j: usize) -> Side {
        let s = self.sides[EDGE_OF[i][j]];
        if i < j {
            s
        } else {
            s.reversed()
        }
    }

    /// The directed sides of local face `face`'s edges v0→v1, v1→v2, v2→v0 (outward).
    fn face_sides(&self, face: usize) -> [Side; 3] {
        let [a, b, c] = FACE_VERTICES[face];
        [self.side(a, b), self.side(b, c), self.side(c, a)]
    }

    /// Whether the line enters the tet through local face `face`: its three edges, run in
    /// the face's outward order, all have the line on their negative side (the exit test
    /// of the reversed line). The one decision of which entries start a stretch.
    fn enters_through(&self, face: usize) -> bool {
        self.face_sides(face).iter().all(|s| !s.positive)
    }

    /// The exit face (never `entry`) and whether it came from the fallback.
    fn exit_face(&self, entry: usize) -> (usize, bool) {
        let mut best = (NO_LOCAL_FACE, f32::NEG_INFINITY);
        for face in 0..4 {
            if face == entry {
                continue;
            }
            let sides = self.face_sides(face);
            if sides.iter().all(|s| s.positive) {
                return (face, false);
            }
            let worst = sides.iter().map(|s| s.value).fold(f32::INFINITY, f32::min);
            if worst > best.1 || best.0 == NO_LOCAL_FACE {
                best = (face, worst);
            }
        }
        (best.0, true)
    }

    /// `(t, s)` where the line crosses local face `face`; `sign` +1 for an exit, −1 for
    /// an entry. `None` when all weights vanish (the line in the face's plane).
    fn crossing(
        &self,
        mesh: &MeshArrays,
        ray: &TwinRay,
        face: usize,
        sign: f32,
    ) -> Option<(f32, f32)> {
        let v = FACE_VERTICES[face];
        let [s01, s12, s20] = self.face_sides(face);
        // The weight of a vertex is the side of the edge opposite it.
        let w = [s12.value, s20.value, s01.value].map(|x| (x * sign).max(0.0));
        let sum = w[0] + w[1] + w[2];
        if sum.is_nan() || sum <= 0.0 {
            return None;
        }
        let mut t = 0.0;
        let mut s = 0.0;
        for k in 0..3 {
            t += w[k] * (self.points[v[k]] - ray.origin).dot(ray.dir);
            s += w[k] * mesh.scalars[self.ids[v[k]] as usize];
        }
        Some((t / sum, s / sum))
    }
}

/// Whether the decision line enters `tet` through its local face `face`, as the march
/// decides it at a start (for tests that check the raster's candidates against it).
pub fn line_enters_face(mesh: &MeshArrays, line: &DecisionLine, tet: u32, face: usize) -> bool {
    TetView::new(mesh, line, tet).enters_through(face)
}

/// Per pixel (row-major), every exterior face (visible or not) through which the pixel's
/// decision line enters the mesh as the march decides it ([`line_enters_face`]), by brute
/// force over each face's projected box grown by 2 px (the whole image for a face reaching
/// behind a perspective eye; there only crossings in front of the eye count). The truth
/// that the raster's candidates must cover (watertightness), for tests and the sweep.
pub fn entered_faces(camera: &CameraUniform, mesh: &MeshArrays) -> Vec<Vec<u32>> {
    let (w, h) = (camera.width, camera.height);
    // Faces by the rows of their boxes, so that rows can be judged in parallel.
    let mut by_row: Vec<Vec<(u32, u32, u32)>> = vec![Vec::new(); h as usize];
    for (f, face) in mesh.exterior_faces.iter().enumerate() {
        let hp = [face.v0, face.v1, face.v2].map(|v| project(camera, v3(mesh.points[v as usize])));
        let (cols, rows) = if hp.iter().all(|p| p[2] > 0.0) {
            let range = |k: usize, n: u32| {
                let v = hp.map(|p| f64::from(p[k] / p[2]));
                let lo = (v[0].min(v[1]).min(v[2]) - 2.0).floor().max(0.0);
                let hi = (v[0].max(v[1]).max(v[2]) + 2.0)
                    .ceil()
                    .min(f64::from(n) - 1.0);
                (lo as i64, hi as i64)
            };
            (range(0, w), range(1, h))
        } else {
            ((0, i64::from(w) - 1), (0, i64::from(h) - 1))
        };
        if cols.0 > cols.1 {
            continue;
        }
        for j in rows.0..=rows.1 {
            by_row[j as usize].push((f as u32, cols.0 as u32, cols.1 as u32));
        }
    }
    let rows: Vec<Vec<Vec<u32>>> = by_row
        .par_iter()
        .enumerate()
        .map(|(j, faces)| {
            let j = j as u32;
            let mut row = vec![Vec::new(); w as usize];
            for &(f, c0, c1) in faces {
                let face = mesh.exterior_faces[f as usize];
                for i in c0..=c1 {
                    let line = pixel_ray(camera, i, j).decision_line();
                    // A perspective ray is the half line in front of the eye.
                    let ahead = camera.is_orthographic() || entry_t(camera, mesh, f, i, j) > 0.0;
                    if ahead
                        && line_enters_face(mesh, &line, face.tet(), face.local_face() as usize)
                    {
                        row[i as usize].push(f);
                    }
                }
            }
            row
        })
        .collect();
    rows.into_iter().flatten().collect()
}

/// The local face of `tet` across which `from` lies, or [`NO_LOCAL_FACE`].
fn face_towards(mesh: &MeshArrays, tet: u32, from: u32) -> usize {
    let n = mesh.neighbors[tet as usize];
    (0..4).find(|&f| n[f] == from).unwrap_or(NO_LOCAL_FACE)
}

/// Marks the start of a stretch in a recorded path ([`march_pixel_path`]).
pub const STRETCH_START: u32 = u32::MAX;

/// The compositing state of one pixel across its starts.
struct PixelState<'p> {
    acc: Composite,
    /// Everything before this t is integrated (or before `t_near`).
    t_done: f32,
    depth: f32,
    done: bool,
    /// [`termination_depth`] of the inputs' termination.
    stop_depth: f32,
    /// The TF at the field where the ray is (exact only; set at each stretch's start).
    cursor: Option<TfCursor>,
    /// Where to record each tet stepped, if anywhere ([`march_pixel_path`]).
    path: Option<&'p mut Vec<u32>>,
}

impl PixelState<'_> {
    /// Integrates the piece of the tet segment `[t0, t1]` (field `s0 → s1`) that lies
    /// in `[t_done, t_far]`.
    fn segment(
        &mut self,
        inputs: &MarchInputs,
        ray: &TwinRay,
        (t0, t1): (f32, f32),
        (s0, s1): (f32, f32),
    ) {
        let a = t0.max(self.t_done);
        let b = t1.min(ray.t_far);
        let live = b > a;
        if live && self.depth == f32::INFINITY {
            self.depth = a;
        }
        match inputs.integrator {
            Integrator::Exact => {
                let cursor = self
                    .cursor
                    .get_or_insert_with(|| TfCursor::at(inputs.tf, s0));
                exact_segment(inputs.tf, cursor, (t0, t1), (s0, s1), (a, b), &mut self.acc);
            }
            // The sampling and table integrators see only the segment's part in
            // [t_done, t_far]; its ends' s by interpolation, unclipped ends exactly.
            _ if live => {
                let lerp = |t: f32, end: f32, s_end: f32| {
                    if t == end {
                        s_end
                    } else {
                        s0 + (s1 - s0) * ((t - t0) / (t1 - t0))
                    }
                };
                let (sa, sb) = (lerp(a, t0, s0), lerp(b, t1, s1));
                let acc = &mut self.acc;
                match inputs.integrator {
                    Integrator::Fixed { .. } => {
                        fixed_segment(inputs.lut, inputs.dt, (a, b), (sa, sb), acc)
                    }
                    Integrator::Adaptive { .. } => {
                        adaptive_segment(inputs.lut, inputs.dt, (a, b), (sa, sb), acc)
                    }
                    _ => {
                        let table = inputs
                            .preintegrated
                            .expect("a preintegrated march has its table");
                        preintegrated_segment(table, (a, b), (sa, sb), acc)
                    }
                }
            }
            _ => {}
        }
        if live {
            self.t_done = b;
        }
        if self.acc.depth >= self.stop_depth {
            self.done = true;
        }
    }
}

/// Marches one stretch from `tet` (entered through local face `entry`, or none) at
/// `(t, s)` until the ray leaves the mesh, reaches `t_far` or terminates.
#[allow(clippy::too_many_arguments)]
fn march_stretch(
    inputs: &MarchInputs,
    ray: &TwinRay,
    line: &DecisionLine,
    mut tet: u32,
    mut entry: usize,
    (mut t, mut s): (f32, f32),
    state: &mut PixelState,
    result: &mut PixelResult,
) {
    let mesh = inputs.mesh;
    // The TF is searched once per stretch, at its start.
    state.cursor = None;
    if let Some(path) = state.path.as_mut() {
        path.push(STRETCH_START);
    }
    loop {
        if result.steps >= inputs.step_cap {
            result.step_cap_hit = true;
            state.done = true;
            return;
        }
        result.steps += 1;
        if let Some(path) = state.path.as_mut() {
            path.push(tet);
        }
        let view = TetView::new(mesh, line, tet);
        let (exit, fallback) = view.exit_face(entry);
        result.fallback_steps += fallback as u32;
        let (t_exit, s_exit) = view.crossing(mesh, ray, exit, 1.0).unwrap_or((t, s));
        // t never goes back.
        let t_exit = t_exit.max(t);
        state.segment(inputs, ray, (t, t_exit), (s, s_exit));
        if state.done || t_exit >= ray.t_far {
            state.done = true;
            return;
        }
        let next = mesh.neighbors[tet as usize][exit];
        if next == NO_NEIGHBOR {
            return;
        }
        entry = face_towards(mesh, next, tet);
        (tet, t, s) = (next, t_exit, s_exit);
    }
}

/// Shades one pixel: the eye start (if any), then its sorted entries.
pub fn march_pixel(
    inputs: &MarchInputs,
    ray: &TwinRay,
    entries: &[Entry],
    eye: Option<EyeStart>,
) -> PixelResult {
    shade_pixel(inputs, ray, entries, eye, None)
}

/// [`march_pixel`], also appending to `path` each tet stepped, every stretch (start
/// marched) led by [`STRETCH_START`]: the work trace of src/simulate.
pub fn march_pixel_path(
    inputs: &MarchInputs,
    ray: &TwinRay,
    entries: &[Entry],
    eye: Option<EyeStart>,
    path: &mut Vec<u32>,
) -> PixelResult {
    shade_pixel(inputs, ray, entries, eye, Some(path))
}

fn shade_pixel(
    inputs: &MarchInputs,
    ray: &TwinRay,
    entries: &[Entry],
    eye: Option<EyeStart>,
    path: Option<&mut Vec<u32>>,
) -> PixelResult {
    let mut result = PixelResult {
        depth: f32::INFINITY,
        ..Default::default()
    };
    let mut state = PixelState {
        acc: Composite::default(),
        t_done: ray.t_near,
        depth: f32::INFINITY,
        // Also refuses NaN ranges.
        done: ray.t_near.is_nan() || ray.t_far.is_nan() || ray.t_near > ray.t_far,
        stop_depth: termination_depth(inputs.termination),
        cursor: None,
        path,
    };
    let line = ray.decision_line();
    if let Some(eye) = eye {
        if !state.done {
            result.starts += 1;
            march_stretch(
                inputs,
                ray,
                &line,
                eye.tet,
                NO_LOCAL_FACE,
                (0.0, eye.s),
                &mut state,
                &mut result,
            );
        }
    }
    let mesh = inputs.mesh;
    for entry in entries {
        if state.done || entry.t >= ray.t_far {
            break;
        }
        let face = mesh.exterior_faces[entry.face as usize];
        let (tet, local) = (face.tet(), face.local_face() as usize);
        let view = TetView::new(mesh, &line, tet);
        // The raster proposes, the edge signs decide (see `entries.rs`, watertightness).
        if !view.enters_through(local) {
            continue;
        }
        result.starts += 1;
        // The field where the line crosses the entry face; its t is the entry's.
        let s = match view.crossing(mesh, ray, local, -1.0) {
            Some((_, s)) => s,
            None => {
                let v = FACE_VERTICES[local].map(|k| mesh.scalars[view.ids[k] as usize]);
                (v[0] + v[1] + v[2]) / 3.0
            }
        };
        march_stretch(
            inputs,
            ray,
            &line,
            tet,
            local,
            (entry.t, s),
            &mut state,
            &mut result,
        );
    }
    let a = state.acc.alpha();
    let rgb = state.acc.rgb;
    result.rgba = [rgb.x, rgb.y, rgb.z, a];
    // Depth from the eye (or view plane), not from the rebased origin.
    result.depth = state.depth + ray.t_offset;
    result
}
