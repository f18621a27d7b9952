//! The ray as an oriented line, and the combinatorial tests the reference makes with it:
//! which side of the line each mesh edge passes (a Plücker product), which faces of a tet
//! the line enters and leaves through, and where it crosses a face.
//!
//! Two lines are kept per ray: the exact ray, for geometry (every t and field value), and
//! a deterministically perturbed copy (see `mod.rs`), for decisions only. The decisions
//! are signs of per-edge products with the perturbed line; the crossing of a face is the
//! exact ray's, from barycentric weights that are its own edge products. An exact weight
//! that contradicts the decision (the exact ray passes just outside the face, by rounding
//! or by less than the perturbation) is clamped to zero, which puts the crossing on the
//! face's boundary next to the exact one; only if all three vanish (the exact ray lies in
//! the face's plane) is the perturbed ray's crossing used. So rays in general position
//! get exactly their own crossings, and an exact ray through a vertex, along an edge or
//! through an edge point gets (near-)zero weights there: (near-)zero-length segments,
//! whichever tets the perturbed decisions pick.
//!
//! Why these tests cannot leak or double count: an edge's products are computed from the
//! edge alone (its two vertices in ascending id order, the same floating-point operations
//! whichever tet or face asks), so two tets sharing a face agree bit for bit on every edge
//! of it. A face is crossed outward when all three of its edges, in its outward order,
//! lie on the positive side, inward when all lie on the negative side; a zero counts as
//! positive in the ascending-id direction (a consistent tie-break). Hence the face one
//! tet leaves through is exactly the face its neighbour enters through, and the two
//! exterior faces at a silhouette edge cannot both claim (or both miss) a ray. The
//! crossing is a function of the face's three edges alone, in ascending-id order: the
//! same bits in both tets, so consecutive segments share their end points exactly.

use crate::topology::FACE_VERTICES;
use glam::DVec3;

/// Local vertex pairs of the six edges of a tet, `i < j`.
pub(crate) const EDGES: [(usize, usize); 6] = [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)];

/// `EDGE_OF[i][j]`: index into [`EDGES`] of the edge between local vertices i and j.
const EDGE_OF: [[usize; 4]; 4] = [
    [usize::MAX, 0, 1, 2],
    [0, usize::MAX, 3, 4],
    [1, 3, usize::MAX, 5],
    [2, 4, 5, usize::MAX],
];

/// One oriented line `origin + t · dir` and an anchor point on it near the scene centre,
/// which products are taken about (short vectors, small rounding).
#[derive(Debug, Clone, Copy)]
struct Frame {
    dir: DVec3,
    anchor: DVec3,
    t_anchor: f64,
}

impl Frame {
    fn new(origin: DVec3, dir: DVec3, centre: DVec3) -> Self {
        let t_anchor = (centre - origin).dot(dir);
        Self {
            dir,
            anchor: origin + dir * t_anchor,
            t_anchor,
        }
    }
}

/// A ray as the line tests see it: the exact line for geometry, the perturbed one for
/// decisions. Both are parametrised by distance from (nearly) the same origin.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Line {
    pub origin: DVec3,
    pub dir: DVec3,
    exact: Frame,
    decide: Frame,
}

impl Line {
    /// The exact ray and its perturbed copy (unit directions); `centre` is any point near
    /// the mesh.
    pub fn new(
        origin: DVec3,
        dir: DVec3,
        perturbed_origin: DVec3,
        perturbed_dir: DVec3,
        centre: DVec3,
    ) -> Self {
        Self {
            origin,
            dir,
            exact: Frame::new(origin, dir, centre),
            decide: Frame::new(perturbed_origin, perturbed_dir, centre),
        }
    }

    /// The exact ray's point at parameter `t`.
    pub fn at(&self, t: f64) -> DVec3 {
        self.origin + self.dir * t
    }

    /// A mesh vertex as the tests see it: computed once per vertex, so every edge that
    /// uses it sees the same bits.
    #[inline]
    pub fn corner(&self, id: u32, position: DVec3, s: f64) -> Corner {
        Corner {
            id,
            position,
            exact: position - self.exact.anchor,
            decide: position - self.decide.anchor,
            s,
        }
    }
}

/// A corner of a tet or face: its id, position (absolute and relative to each line's
/// anchor) and field value.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Corner {
    pub id: u32,
    position: DVec3,
    exact: DVec3,
    decide: DVec3,
    pub s: f64,
}

/// The Plücker product of a line with the directed edge p → q: `dir · (p' × (q − p))`
/// with p' relative to the line's anchor, positive when the edge passes
/// counter-clockwise around the line seen from its front. q − p from the absolute
/// positions keeps the rounding proportional to the edge's length.
#[inline]
fn side(dir: DVec3, p_rel: DVec3, edge: DVec3) -> f64 {
    dir.dot(p_rel.cross(edge))
}

/// The decision product of the edge between two corners, directed by ascending id.
#[inline]
fn decision_side(line: &Line, p: &Corner, q: &Corner) -> f64 {
    let (lo, hi) = if p.id < q.id { (p, q) } else { (q, p) };
    side(line.decide.dir, lo.decide, hi.position - lo.position)
}

/// The exact product of the edge between two corners, directed by ascending id.
#[inline]
fn exact_side(line: &Line, p: &Corner, q: &Corner) -> f64 {
    let (lo, hi) = if p.id < q.id { (p, q) } else { (q, p) };
    side(line.exact.dir, lo.exact, hi.position - lo.position)
}

/// The six decision products of a tet, each in ascending-id direction.
#[derive(Debug, Clone, Copy)]
pub(crate) struct TetCut {
    pub corners: [Corner; 4],
    values: [f64; 6],
}

/// Where the line crosses a face: its parameter and the field there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Crossing {
    pub t: f64,
    pub s: f64,
}

impl TetCut {
    pub fn new(line: &Line, corners: [Corner; 4]) -> Self {
        let values = EDGES.map(|(i, j)| decision_side(line, &corners[i], &corners[j]));
        Self { corners, values }
    }

    /// Whether the directed local edge i → j lies on the positive side (zero: positive in
    /// the ascending-id direction).
    #[inline]
    fn positive(&self, i: usize, j: usize) -> bool {
        let ascending = self.corners[i].id < self.corners[j].id;
        (self.values[EDGE_OF[i][j]] >= 0.0) == ascending
    }

    /// +1 when the line leaves through local face `face`, −1 when it enters, 0 when it
    /// misses it.
    pub fn face_sense(&self, face: usize) -> i8 {
        let [a, b, c] = FACE_VERTICES[face];
        let signs = [
            self.positive(a, b),
            self.positive(b, c),
            self.positive(c, a),
        ];
        match signs {
            [true, true, true] => 1,
            [false, false, false] => -1,
            _ => 0,
        }
    }

    /// The local face the line leaves through, other than `skip`.
    pub fn exit_face(&self, skip: usize) -> Option<usize> {
        (0..4).find(|&f| f != skip && self.face_sense(f) == 1)
    }

    /// Where the line crosses local face `face` (which it must cross, in or out).
    pub fn crossing(&self, face: usize, line: &Line) -> Crossing {
        let mut v = FACE_VERTICES[face];
        v.sort_unstable_by_key(|&i| self.corners[i].id);
        let [l0, l1, l2] = v;
        // Each corner weighs the product of the edge opposite it.
        let decided = [
            self.values[EDGE_OF[l1][l2]],
            self.values[EDGE_OF[l0][l2]],
            self.values[EDGE_OF[l0][l1]],
        ];
        crossing(line, [l0, l1, l2].map(|l| self.corners[l]), decided)
    }
}

/// The crossing of a face whose corners are given in ascending-id order, with the
/// decision products of the edges opposite each corner (all of one sense, by the
/// decision that the face is crossed).
fn crossing(line: &Line, c: [Corner; 3], decided: [f64; 3]) -> Crossing {
    let exact = [
        exact_side(line, &c[1], &c[2]),
        exact_side(line, &c[0], &c[2]),
        exact_side(line, &c[0], &c[1]),
    ];
    // The exact weights; one that contradicts the decision (the exact ray passes just
    // outside this face, by rounding or by less than the perturbation) is clamped to
    // zero, which puts the crossing on the face's boundary next to the exact one.
    let mut exact_weights = [0.0; 3];
    for k in 0..3 {
        if (exact[k] > 0.0) == (decided[k] >= 0.0) {
            exact_weights[k] = exact[k].abs();
        }
    }
    let exact_total = exact_weights.iter().sum::<f64>();
    if exact_total > 0.0 && exact_total.is_finite() {
        let rel = weighted(exact_weights, c.map(|k| k.exact)) / exact_total;
        let s = weighted_s(exact_weights, &c) / exact_total;
        return Crossing {
            t: line.exact.t_anchor + rel.dot(line.exact.dir),
            s,
        };
    }
    let mut weights = decided.map(f64::abs);
    let mut total = weights.iter().sum::<f64>();
    if !(total > 0.0 && total.is_finite()) {
        // The perturbed line in the face's plane too: its centroid.
        weights = [1.0; 3];
        total = 3.0;
    }
    let rel = weighted(weights, c.map(|k| k.decide)) / total;
    let s = weighted_s(weights, &c) / total;
    Crossing {
        t: line.decide.t_anchor + rel.dot(line.decide.dir),
        s,
    }
}

#[inline]
fn weighted(w: [f64; 3], v: [DVec3; 3]) -> DVec3 {
    v[0] * w[0] + v[1] * w[1] + v[2] * w[2]
}

#[inline]
fn weighted_s(w: [f64; 3], c: &[Corner; 3]) -> f64 {
    c[0].s * w[0] + c[1].s * w[1] + c[2].s * w[2]
}

/// Whether the line enters through a face given in outward order, and where: the same
/// products and crossing a [`TetCut`] of its tet would compute for that face.
pub(crate) fn face_entry(line: &Line, outward: [Corner; 3]) -> Option<Crossing> {
    let [a, b, c] = outward;
    let positive = |p: &Corner, q: &Corner| {
        let value = decision_side(line, p, q);
        ((value >= 0.0) == (p.id < q.id), value)
    };
    let (ab, v_ab) = positive(&a, &b);
    let (bc, v_bc) = positive(&b, &c);
    let (ca, v_ca) = positive(&c, &a);
    if ab || bc || ca {
        return None;
    }
    // Ascending-id order, each corner with the product of the edge opposite it.
    let mut order = [(a, v_bc), (b, v_ca), (c, v_ab)];
    order.sort_unstable_by_key(|(corner, _)| corner.id);
    Some(crossing(
        line,
        order.map(|(corner, _)| corner),
        order.map(|(_, v)| v),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn corners(points: [DVec3; 4], ids: [u32; 4], line: &Line) -> [Corner; 4] {
        std::array::from_fn(|i| {
            let p = points[i];
            line.corner(ids[i], p, p.x + 2.0 * p.y + 3.0 * p.z)
        })
    }

    #[test]
    fn a_line_through_a_tet_enters_one_face_and_leaves_another() {
        let points = [DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::Z];
        let (origin, dir) = (
            DVec3::new(0.2, 0.3, -1.0),
            DVec3::new(0.01, -0.02, 1.0).normalize(),
        );
        let line = Line::new(origin, dir, origin, dir, DVec3::splat(0.25));
        for ids in [[0, 1, 2, 3], [3, 1, 0, 2], [7, 2, 9, 4]] {
            let cut = TetCut::new(&line, corners(points, ids, &line));
            let senses: Vec<i8> = (0..4).map(|f| cut.face_sense(f)).collect();
            // Enters through z = 0 (face 3), leaves through x + y + z = 1 (face 0).
            assert_eq!(senses, vec![1, 0, 0, -1], "ids {ids:?}");
            let out = cut.crossing(0, &line);
            let p = line.at(out.t);
            assert!((p.x + p.y + p.z - 1.0).abs() < 1e-15);
            assert!((out.s - (p.x + 2.0 * p.y + 3.0 * p.z)).abs() < 1e-15);
            let inward = cut.crossing(3, &line);
            assert!(line.at(inward.t).z.abs() < 1e-15);
            let outward = FACE_VERTICES[3].map(|i| cut.corners[i]);
            assert_eq!(face_entry(&line, outward), Some(inward));
        }
    }

    #[test]
    fn a_missing_line_crosses_no_face() {
        let points = [DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::Z];
        let origin = DVec3::new(2.0, 2.0, -1.0);
        let line = Line::new(origin, DVec3::Z, origin, DVec3::Z, DVec3::ZERO);
        let cut = TetCut::new(&line, corners(points, [0, 1, 2, 3], &line));
        assert!((0..4).all(|f| cut.face_sense(f) == 0));
    }
}
