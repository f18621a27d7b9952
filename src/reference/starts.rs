//! Where rays start: every inward crossing of an exterior face within the ray's range
//! (the entries), and the tet the ray is in at t_near when that point lies in the mesh
//! (the inside start). Both find candidates with a BVH and decide with the line tests of
//! `line.rs`, so they agree bit for bit with the marching.
//!
//! BVHs: obvhs builds them over f32 boxes padded outward so that they contain the f64
//! geometry, and the queries here walk the nodes in f64 (obvhs's own f32 traversal clamps
//! direction components below f32::EPSILON, which loses rays that run exactly along a box
//! face: the axis rays of a Kuhn grid).
//!
//! Inside start: candidates are the tets whose boxes contain the point; the choice is not
//! a point-in-tet test but the line's interval in the tet, from its entry crossing t_in
//! to its exit crossing t_out: a tet is taken when t_in < t_near ≤ t_out. Consecutive
//! tets along the line share their crossings bit for bit, so along a run through the
//! mesh that starts (at its exterior entry) before t_near and ends at or after it, the
//! first tet whose exit reaches t_near qualifies: some tet is always found, even when
//! t_near lies exactly on faces, edges or vertices. A run whose exterior entry is at or
//! after t_near is the entry list's (entries are kept for t ≥ t_near), and no tet of it
//! qualifies (its crossings are all ≥ t_near, barring a rounding dip, which would only
//! re-march ground that `t_done` then skips). Each stretch of ray is started once.

use super::line::{face_entry, Corner, Crossing, Line, TetCut};
use crate::mesh::TetMesh;
use crate::topology::Topology;
use glam::{DVec3, Vec3A};
use obvhs::aabb::Aabb;
use obvhs::bvh2::builder::build_bvh2;
use obvhs::bvh2::Bvh2;
use obvhs::BvhBuildParams;
use std::time::Duration;

// ---- BVHs walked in f64 ----

/// Outward padding of every box, relative to the scene size and to the coordinate: well
/// above f32 rounding (6e-8 relative) and the f64 error of any crossing computed later.
const PAD_RELATIVE: f64 = 1e-6;

/// A BVH over primitives numbered 0..n.
struct Bvh {
    tree: Option<Bvh2>,
}

/// `(min, max)` of a set of points, in f64.
fn bounds_of(points: impl IntoIterator<Item = DVec3>) -> (DVec3, DVec3) {
    points.into_iter().fold(
        (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
        |(lo, hi), p| (lo.min(p), hi.max(p)),
    )
}

impl Bvh {
    /// Builds over the f64 boxes `boxes`, each padded by `PAD_RELATIVE · scale` plus its
    /// own relative pad before rounding to f32.
    pub fn build(boxes: &[(DVec3, DVec3)], scale: f64) -> Self {
        if boxes.is_empty() {
            return Self { tree: None };
        }
        let pad_abs = PAD_RELATIVE * scale;
        let aabbs: Vec<Aabb> = boxes
            .iter()
            .map(|&(lo, hi)| {
                let lo = lo - (lo.abs() * PAD_RELATIVE + pad_abs);
                let hi = hi + (hi.abs() * PAD_RELATIVE + pad_abs);
                Aabb::new(Vec3A::from(lo.as_vec3()), Vec3A::from(hi.as_vec3()))
            })
            .collect();
        let tree = build_bvh2(
            &aabbs,
            BvhBuildParams::fast_build(),
            &mut Duration::default(),
        );
        Self { tree: Some(tree) }
    }

    /// Calls `visit` with every primitive in a leaf whose box the segment
    /// `origin + t · dir`, `t ∈ [t_lo, t_hi]`, touches: all that the segment touches, and
    /// their leaf mates. `stack` is scratch.
    pub fn segment_query(
        &self,
        origin: DVec3,
        dir: DVec3,
        (t_lo, t_hi): (f64, f64),
        stack: &mut Vec<u32>,
        mut visit: impl FnMut(u32),
    ) {
        let Some(tree) = &self.tree else { return };
        let inv = DVec3::ONE / dir;
        let hits = |aabb: &Aabb| -> bool {
            let (lo, hi) = (aabb.min.as_dvec3(), aabb.max.as_dvec3());
            let (mut t0, mut t1) = (t_lo, t_hi);
            for axis in 0..3 {
                if dir[axis] == 0.0 {
                    if origin[axis] < lo[axis] || origin[axis] > hi[axis] {
                        return false;
                    }
                    continue;
                }
                let a = (lo[axis] - origin[axis]) * inv[axis];
                let b = (hi[axis] - origin[axis]) * inv[axis];
                t0 = t0.max(a.min(b));
                t1 = t1.min(a.max(b));
            }
            t0 <= t1
        };
        walk(tree, stack, hits, &mut visit);
    }

    /// Calls `visit` with every primitive in a leaf whose box contains `point` (a superset
    /// of the primitives whose boxes do).
    pub fn point_query(&self, point: DVec3, stack: &mut Vec<u32>, mut visit: impl FnMut(u32)) {
        let Some(tree) = &self.tree else { return };
        let hits = |aabb: &Aabb| {
            let (lo, hi) = (aabb.min.as_dvec3(), aabb.max.as_dvec3());
            point.cmpge(lo).all() && point.cmple(hi).all()
        };
        walk(tree, stack, hits, &mut visit);
    }
}

/// Depth-first walk over the nodes whose boxes `hits` accepts.
fn walk(
    tree: &Bvh2,
    stack: &mut Vec<u32>,
    hits: impl Fn(&Aabb) -> bool,
    visit: &mut impl FnMut(u32),
) {
    if tree.nodes.is_empty() {
        return;
    }
    stack.clear();
    stack.push(0);
    while let Some(index) = stack.pop() {
        let node = &tree.nodes[index as usize];
        if !hits(node.aabb()) {
            continue;
        }
        if node.is_leaf() {
            let first = node.first_index as usize;
            for &prim in &tree.primitive_indices[first..first + node.prim_count as usize] {
                visit(prim);
            }
        } else {
            stack.push(node.first_index);
            stack.push(node.first_index + 1);
        }
    }
}

// ---- Entries through exterior faces ----

/// One entry: the tet and local face the ray comes in through, and the crossing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Entry {
    pub tet: u32,
    pub face: u8,
    pub at: Crossing,
}

/// The exterior faces and a BVH over them.
pub(crate) struct EntryFinder {
    bvh: Bvh,
}

impl EntryFinder {
    pub fn new(mesh: &TetMesh, topology: &Topology, scale: f64) -> Self {
        let boxes: Vec<(DVec3, DVec3)> = topology
            .exterior_faces
            .iter()
            .map(|f| bounds_of(f.vertices.map(|v| mesh.points[v as usize])))
            .collect();
        Self {
            bvh: Bvh::build(&boxes, scale),
        }
    }

    /// Appends to `out` every inward crossing of an exterior face with t in
    /// `[t_lo, t_hi]`, sorted by t (ties by tet and face, for determinism).
    #[allow(clippy::too_many_arguments)]
    pub fn find(
        &self,
        mesh: &TetMesh,
        topology: &Topology,
        field: &[f64],
        line: &Line,
        (t_lo, t_hi): (f64, f64),
        margin: f64,
        stack: &mut Vec<u32>,
        out: &mut Vec<Entry>,
    ) {
        out.clear();
        let window = (t_lo - margin, t_hi + margin);
        self.bvh
            .segment_query(line.origin, line.dir, window, stack, |index| {
                let face = &topology.exterior_faces[index as usize];
                let corners = face
                    .vertices
                    .map(|v| line.corner(v, mesh.points[v as usize], field[v as usize]));
                if let Some(at) = face_entry(line, corners) {
                    if at.t >= t_lo && at.t <= t_hi {
                        out.push(Entry {
                            tet: face.tet,
                            face: face.face,
                            at,
                        });
                    }
                }
            });
        out.sort_unstable_by(|a, b| {
            a.at.t
                .total_cmp(&b.at.t)
                .then(a.tet.cmp(&b.tet))
                .then(a.face.cmp(&b.face))
        });
    }
}

// ---- Inside starts ----

/// Tet boxes and a BVH over them.
pub(crate) struct Locator {
    bvh: Bvh,
    /// Bounds of the whole mesh, for a quick rejection.
    bounds: (DVec3, DVec3),
}

/// The corners of tet `t` as the line tests see them.
#[inline]
pub(crate) fn tet_corners(mesh: &TetMesh, field: &[f64], line: &Line, t: usize) -> [Corner; 4] {
    mesh.tets[t].map(|v| line.corner(v, mesh.points[v as usize], field[v as usize]))
}

impl Locator {
    pub fn new(mesh: &TetMesh, scale: f64) -> Self {
        let boxes: Vec<(DVec3, DVec3)> = (0..mesh.tets.len())
            .map(|t| bounds_of(mesh.tet_points(t)))
            .collect();
        let (lo, hi) = mesh.bounds();
        let pad = DVec3::splat(1e-6 * scale);
        Self {
            bvh: Bvh::build(&boxes, scale),
            bounds: (lo - pad, hi + pad),
        }
    }

    /// The tet the line is in at `t_near`, as an entry (its entry face and crossing,
    /// which lie at or before `t_near`), or `None` when the point is outside the mesh or
    /// the entry list covers it.
    pub fn locate(
        &self,
        mesh: &TetMesh,
        field: &[f64],
        line: &Line,
        t_near: f64,
        stack: &mut Vec<u32>,
    ) -> Option<Entry> {
        let point = line.at(t_near);
        let (lo, hi) = self.bounds;
        if !(point.cmpge(lo).all() && point.cmple(hi).all()) {
            return None;
        }
        let mut best: Option<(Entry, f64)> = None;
        self.bvh.point_query(point, stack, |tet| {
            let cut = TetCut::new(line, tet_corners(mesh, field, line, tet as usize));
            let (Some(face_in), Some(face_out)) = (
                (0..4).find(|&f| cut.face_sense(f) == -1),
                (0..4).find(|&f| cut.face_sense(f) == 1),
            ) else {
                return;
            };
            let (at_in, at_out) = (cut.crossing(face_in, line), cut.crossing(face_out, line));
            if !(at_in.t < t_near && at_out.t >= t_near) {
                return;
            }
            // Several tets qualify only where t_near is on a shared crossing: take the
            // one that goes on furthest (lowest tet on a tie, for determinism).
            let better = match &best {
                None => true,
                Some((e, t_out)) => at_out.t > *t_out || (at_out.t == *t_out && tet < e.tet),
            };
            if better {
                let entry = Entry {
                    tet,
                    face: face_in as u8,
                    at: at_in,
                };
                best = Some((entry, at_out.t));
            }
        });
        best.map(|(entry, _)| entry)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn queries_find_every_box_they_touch_and_few_others() {
        let boxes: Vec<(DVec3, DVec3)> = (0..50)
            .map(|i| {
                let lo = DVec3::new(i as f64, 0.0, 0.0);
                (lo, lo + DVec3::ONE)
            })
            .collect();
        let bvh = Bvh::build(&boxes, 50.0);
        let mut stack = Vec::new();
        let mut found = Vec::new();
        bvh.point_query(DVec3::new(10.5, 0.5, 0.5), &mut stack, |p| found.push(p));
        // Leaves hold up to 8 boxes: a superset, but a small one.
        assert!(found.contains(&10) && found.len() <= 8, "{found:?}");
        // A ray exactly along the boxes' common face y = 0, which obvhs's f32 walk loses.
        found.clear();
        bvh.segment_query(
            DVec3::new(-5.0, 0.0, 0.5),
            DVec3::X,
            (0.0, f64::INFINITY),
            &mut stack,
            |p| found.push(p),
        );
        found.sort_unstable();
        assert_eq!(found, (0..50).collect::<Vec<u32>>());
        found.clear();
        bvh.segment_query(
            DVec3::new(-5.0, 0.0, 0.5),
            DVec3::X,
            (0.0, 10.0),
            &mut stack,
            |p| found.push(p),
        );
        assert!((0..6).all(|p| found.contains(&p)), "{found:?}");
        assert!(found.iter().all(|&p| p < 14), "{found:?}");
        let empty = Bvh::build(&[], 1.0);
        empty.point_query(DVec3::ZERO, &mut stack, |_| panic!("empty"));
    }
}
