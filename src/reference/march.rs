//! Cell-to-cell marching: from an entry, tet to tet through the neighbour array, each
//! ray–tet segment split at the transfer function's breakpoints and integrated exactly.
//!
//! In a tet entered through face f at t_in, the exit face is the other face the line
//! leaves through (`TetCut::exit_face`), and its crossing gives t_out and the field there;
//! the field is linear in t in between. Both crossings are shared bit for bit with the
//! neighbours, so consecutive segments tile the ray. t never decreases: a segment is
//! integrated only beyond everything integrated before (`t_done`), so rounding that
//! orders two crossings the wrong way (a line grazing a vertex) costs a zero-length
//! segment, never a repeated one. If rounding ever gives a tet a sign pattern no real
//! line could (no exit face), the exit is taken from the face planes instead and counted
//! in `fallback_steps`; the step cap bounds the walk whatever happens.

use super::line::{Crossing, Line, TetCut};
use super::starts::{tet_corners, Entry};
use super::Scene;
use crate::optics::{integrate_piece, Composite};
use crate::topology::NO_NEIGHBOR;
use crate::transfer::TransferFunction;
use glam::DVec3;

/// The per-render shading: transfer function, its breakpoints, termination.
pub(crate) struct Shading<'s> {
    pub tf: &'s TransferFunction,
    /// Sorted, distinct.
    pub breakpoints: &'s [f64],
    pub termination: Option<f64>,
}

impl Shading<'_> {
    pub fn terminated(&self, composite: &Composite) -> bool {
        self.termination
            .is_some_and(|limit| composite.alpha() >= limit)
    }
}

/// What one ray has accumulated so far.
#[derive(Debug, Clone, Copy)]
pub(crate) struct RayState {
    pub composite: Composite,
    /// Everything up to here has been integrated (or lies before t_near).
    pub t_done: f64,
    pub steps: u32,
    pub fallback_steps: u32,
    pub step_cap_hit: bool,
    /// Set when the ray is finished: past t_far, terminated, or capped.
    pub finished: bool,
}

impl RayState {
    pub fn new(t_near: f64) -> Self {
        Self {
            composite: Composite::default(),
            t_done: t_near,
            steps: 0,
            fallback_steps: 0,
            step_cap_hit: false,
            finished: false,
        }
    }
}

/// Marches from `start` until the ray leaves the mesh, passes `t_far`, is terminated or
/// hits the step cap.
pub(crate) fn march(
    scene: &Scene,
    shading: &Shading,
    line: &Line,
    start: Entry,
    t_far: f64,
    state: &mut RayState,
) {
    let (mesh, topology, field) = (scene.mesh, scene.topology, scene.field);
    let mut tet = start.tet as usize;
    let mut face_in = start.face as usize;
    let mut at_in = start.at;
    loop {
        if state.steps >= scene.step_cap {
            state.step_cap_hit = true;
            state.finished = true;
            return;
        }
        state.steps += 1;
        let cut = TetCut::new(line, tet_corners(mesh, field, line, tet));
        let (face_out, at_out) = match cut.exit_face(face_in) {
            Some(face) => (face, cut.crossing(face, line)),
            None => {
                state.fallback_steps += 1;
                fallback_exit(scene, line, tet, face_in, at_in)
            }
        };
        let t_out = at_out.t.max(at_in.t);

        let lo = at_in.t.max(state.t_done);
        let hi = t_out.min(t_far);
        if hi > lo {
            let s_at = |t: f64| {
                let span = t_out - at_in.t;
                if span > 0.0 {
                    at_in.s + (at_out.s - at_in.s) * ((t - at_in.t) / span)
                } else {
                    at_in.s
                }
            };
            shade_segment(shading, hi - lo, s_at(lo), s_at(hi), &mut state.composite);
            state.t_done = hi;
            if shading.terminated(&state.composite) {
                state.finished = true;
                return;
            }
        }
        if t_out >= t_far {
            state.finished = true;
            return;
        }
        let next = topology.neighbors[tet][face_out];
        if next == NO_NEIGHBOR {
            state.t_done = state.t_done.max(t_out);
            return;
        }
        face_in = topology.neighbor_faces[tet][face_out] as usize;
        tet = next as usize;
        at_in = Crossing {
            t: t_out,
            s: at_out.s,
        };
    }
}

/// The exit by face planes, for a tet whose edge signs admit no exit face: the nearest
/// plane ahead among the faces other than `face_in` (or, if none faces forward, the most
/// forward one at the current t), and the field there from barycentric coordinates.
fn fallback_exit(
    scene: &Scene,
    line: &Line,
    tet: usize,
    face_in: usize,
    at_in: Crossing,
) -> (usize, Crossing) {
    let planes = &scene.topology.planes[tet];
    let here = line.at(at_in.t);
    let mut ahead: Option<(usize, f64)> = None;
    // Some face other than face_in, even if every normal is degenerate (NaN).
    let mut most_forward = ((face_in + 1) % 4, f64::NEG_INFINITY);
    for (face, plane) in planes.iter().enumerate() {
        if face == face_in {
            continue;
        }
        let facing = plane.normal.dot(line.dir);
        if facing > most_forward.1 {
            most_forward = (face, facing);
        }
        if facing > 0.0 {
            let t = at_in.t - plane.signed_distance(here) / facing;
            if ahead.is_none_or(|(_, best)| t < best) {
                ahead = Some((face, t));
            }
        }
    }
    let (face, t) = ahead.unwrap_or((most_forward.0, at_in.t));
    let t = t.max(at_in.t);
    let point = line.at(t);
    let points = scene.mesh.tet_points(tet);
    let ids = scene.mesh.tets[tet];
    let mut weight_sum = 0.0;
    let mut s_sum = 0.0;
    for (i, plane) in planes.iter().enumerate() {
        let height = plane.signed_distance(points[i]);
        if height < 0.0 {
            let lambda = (plane.signed_distance(point) / height).clamp(0.0, 1.0);
            weight_sum += lambda;
            s_sum += lambda * scene.field[ids[i] as usize];
        }
    }
    let s = if weight_sum > 0.0 {
        s_sum / weight_sum
    } else {
        at_in.s
    };
    (face, Crossing { t, s })
}

/// Integrates a segment of world length `length` over which the field runs linearly from
/// `s0` to `s1`, split at the breakpoints strictly between them, into `composite`.
/// A non-finite field value leaves the segment transparent.
pub(crate) fn shade_segment(
    shading: &Shading,
    length: f64,
    s0: f64,
    s1: f64,
    composite: &mut Composite,
) {
    if !(length > 0.0 && s0.is_finite() && s1.is_finite()) {
        return;
    }
    let breakpoints = shading.breakpoints;
    let (lo, hi) = (s0.min(s1), s0.max(s1));
    let first = breakpoints.partition_point(|&b| b <= lo);
    let last = breakpoints.partition_point(|&b| b < hi).max(first);
    let inner = &breakpoints[first..last];
    let ds = s1 - s0;
    let mut piece = |sa: f64, sb: f64, fraction: f64| {
        let tf = shading.tf;
        let (tau_a, tau_b) = (tf.tau_at(sa), tf.tau_at(sb));
        if tau_a <= 0.0 && tau_b <= 0.0 {
            return;
        }
        let (ca, cb) = (
            DVec3::from_array(tf.color_at(sa)),
            DVec3::from_array(tf.color_at(sb)),
        );
        composite.add(integrate_piece(length * fraction, ca, cb, tau_a, tau_b));
    };
    let (mut s_prev, mut f_prev) = (s0, 0.0);
    let mut cut_at = |b: f64| {
        let f = (b - s0) / ds;
        piece(s_prev, b, f - f_prev);
        (s_prev, f_prev) = (b, f);
    };
    if ds > 0.0 {
        inner.iter().for_each(|&b| cut_at(b));
    } else {
        inner.iter().rev().for_each(|&b| cut_at(b));
    }
    piece(s_prev, s1, 1.0 - f_prev);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::{MeshReport, TetMesh};
    use crate::topology::Topology;

    #[test]
    fn plane_fallback_finds_the_exit_the_edge_signs_find() {
        let points = vec![DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::Z];
        let mesh = TetMesh {
            points: points.clone(),
            tets: vec![[0, 1, 2, 3]],
            fields: vec![],
            report: MeshReport::default(),
        };
        let topology = Topology::build(&mesh);
        let field: Vec<f64> = points.iter().map(|p| p.x + 2.0 * p.y + 3.0 * p.z).collect();
        let tf = TransferFunction {
            color: vec![(0.0, [1.0; 3])],
            tau: vec![(0.0, 1.0)],
        };
        let scene = Scene::new(&mesh, &topology, &field, &tf);
        let (origin, dir) = (
            DVec3::new(0.2, 0.3, -1.0),
            DVec3::new(0.1, -0.05, 1.0).normalize(),
        );
        let line = Line::new(origin, dir, origin, dir, DVec3::splat(0.25));
        let cut = TetCut::new(&line, tet_corners(&mesh, &field, &line, 0));
        let at_in = cut.crossing(3, &line);
        let exit = cut.exit_face(3).unwrap();
        let exact = cut.crossing(exit, &line);
        let (face, at_out) = fallback_exit(&scene, &line, 0, 3, at_in);
        assert_eq!(face, exit);
        assert!((at_out.t - exact.t).abs() < 1e-14);
        assert!((at_out.s - exact.s).abs() < 1e-14);
    }
}
