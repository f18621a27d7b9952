//! Which side of a mesh edge a pixel's ray passes (the sign of a Plücker product), with
//! exact zeros broken by one symbolic perturbation of the ray, so that every decision of
//! the raster and the march is a function of one edge alone and is the same bit for bit
//! in every tet and face that has the edge.
//!
//! The side of the line `o + t d` against the edge `a → b` is
//! `π = d · (a × b) + (o × d) · (b − a)` (= `d · ((a − o) × (b − o))`), evaluated as
//! `π = d · ((a − o) × (b − a))`: the same product, but its rounding is relative to
//! `|a − o| · |b − a|` (the ray's distance times the edge's length) instead of
//! `|a| · |b| + |o| · (|a| + |b|)` — 60 times less on the forebody's small cells, and
//! what decides how well grazing crossings are placed (a crossing's t moves by the side's
//! error over the sine of the grazing angle). It is computed once per edge with the edge
//! in *canonical* order (`a` the vertex with the smaller id); the reverse edge is its
//! exact negation. Where `π` is exactly zero (rays along Kuhn-grid
//! edges, through vertices, inside faces) the sign is that of the first non-zero term of
//! the expansion of `π` for the perturbed line, in powers of ε:
//!
//! - orthographic: origin `o + ε r − ε² u`, direction `d + ε³ u`;
//! - perspective: direction `d + ε r − ε² u`, eye `o + ε³ u`;
//!
//! (`r`, `u` the camera's right and up). The first two orders are the raster's top-left
//! rule (the pixel centre moved right by ε and down by ε², see `entries.rs`), so in exact
//! arithmetic the raster and the march decide for the same line. A real line is behind
//! the choice, so the decisions of all edges are consistent with each other: a tet entered
//! by the perturbed line has exactly one exit face, and the neighbour across it is entered
//! through that face — nothing leaks and nothing loops. Each term is `w · (a × b) +
//! v · (b − a)` for a fixed pair `(w, v)` per ray ([`DecisionLine::ties`]); an edge on
//! which all of them vanish has zero length and counts as positive.

use glam::Vec3;

/// A pixel's ray as the decisions see it: its Plücker coordinates and the tie-break terms.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DecisionLine {
    pub origin: Vec3,
    pub dir: Vec3,
    /// `(w, v)` of each tie-break order, `π_k = w · (a × b) + v · (b − a)`.
    pub ties: [(Vec3, Vec3); 4],
}

impl DecisionLine {
    /// The line of a ray from `origin` along unit `dir`, perturbed as the module doc says
    /// for a camera with `right` and `up`.
    pub fn new(origin: Vec3, dir: Vec3, right: Vec3, up: Vec3, orthographic: bool) -> Self {
        let ties = if orthographic {
            [
                (Vec3::ZERO, right.cross(dir)),
                (Vec3::ZERO, -up.cross(dir)),
                (up, origin.cross(up)),
                (Vec3::ZERO, right.cross(up)),
            ]
        } else {
            [
                (right, origin.cross(right)),
                (-up, -origin.cross(up)),
                (Vec3::ZERO, up.cross(dir)),
                (Vec3::ZERO, up.cross(right)),
            ]
        };
        Self { origin, dir, ties }
    }
}

/// The factor of the unit roundoff u = 2⁻²⁴ in [`side_error_bound`] (shaders/common.wgsl
/// `PLUCKER_ERROR_ULPS`).
pub const PLUCKER_ERROR_ULPS: f32 = 24.0;

/// A bound on the f32 rounding error of [`edge_side`]'s value for an edge from `a`
/// (`|a| = na`) of length `len` and a ray origin of norm at most `origin_bound`
/// (|d| = 1): a forward analysis of `d · ((a − o) × (b − a))` gives about
/// 9u·|a − o|·|b − a| ≤ 9u·(|a| + |o|)·len; the factor [`PLUCKER_ERROR_ULPS`] more than
/// doubles it. The raster draws each face with this much
/// margin, so that every entry the march's signs take is among its candidates
/// (`entries.rs`). The same expression as shaders/common.wgsl `plucker_error_bound`.
pub fn side_error_bound(origin_bound: f32, na: f32, len: f32) -> f32 {
    PLUCKER_ERROR_ULPS * 5.960_464_5e-8 * ((na + origin_bound) * len)
}

/// The side of the line against one edge: the unperturbed product (the barycentric weight
/// of crossings) and the decided sign.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Side {
    pub value: f32,
    pub positive: bool,
}

impl Side {
    /// The side against the reversed edge.
    pub fn reversed(self) -> Self {
        Self {
            value: -self.value,
            positive: !self.positive,
        }
    }
}

/// The side of `line` against the edge `a → b`, `a` having the smaller vertex id.
pub fn edge_side(line: &DecisionLine, a: Vec3, b: Vec3) -> Side {
    let e = b - a;
    let value = line.dir.dot((a - line.origin).cross(e));
    if value != 0.0 {
        return Side {
            value,
            positive: value > 0.0,
        };
    }
    let ab = a.cross(b);
    for (w, v) in line.ties {
        let term = w.dot(ab) + v.dot(e);
        if term != 0.0 {
            return Side {
                value,
                positive: term > 0.0,
            };
        }
    }
    Side {
        value,
        positive: true,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ortho_z(origin: Vec3) -> DecisionLine {
        // Looking down −z with up +y: right is +x.
        DecisionLine::new(origin, Vec3::NEG_Z, Vec3::X, Vec3::Y, true)
    }

    #[test]
    fn the_reverse_edge_gets_the_opposite_side_bit_for_bit() {
        let line = DecisionLine::new(
            Vec3::new(0.3, -0.2, 2.0),
            Vec3::new(0.1, 0.2, -1.0).normalize(),
            Vec3::X,
            Vec3::Y,
            false,
        );
        let (a, b) = (Vec3::new(0.1, 0.4, 0.0), Vec3::new(-0.3, 0.2, 0.5));
        let s = edge_side(&line, a, b);
        let r = edge_side(&line, b, a);
        // Evaluated from its own first vertex the reverse edge's value need not be the
        // exact negation: which is why every edge is evaluated in canonical order.
        assert!((r.value + s.value).abs() <= 1e-6);
        assert_eq!(s.reversed().value, -s.value);
        assert_eq!(s.reversed().positive, !s.positive);
        let exact = {
            let (o, d) = (line.origin.as_dvec3(), line.dir.as_dvec3());
            d.dot((a.as_dvec3() - o).cross(b.as_dvec3() - o))
        };
        assert_eq!(s.positive, exact > 0.0);
    }

    #[test]
    fn a_ray_through_a_vertex_is_decided_by_the_pixel_shift() {
        // The ray passes exactly through a (the origin of the plane x, y); edges from a
        // to the right (+x) and up (+y).
        let line = ortho_z(Vec3::new(0.0, 0.0, 3.0));
        let a = Vec3::ZERO;
        let to_right = edge_side(&line, a, Vec3::new(1.0, 0.0, 0.0));
        let to_left = edge_side(&line, a, Vec3::new(-1.0, 0.0, 0.0));
        let to_up = edge_side(&line, a, Vec3::new(0.0, 1.0, 0.0));
        assert_eq!(
            (to_right.value, to_left.value, to_up.value),
            (0.0, 0.0, 0.0)
        );
        // Shifted right by ε and down by ε², the line lies right of the upward edge
        // (first order) and below the horizontal ones (second order): d · ((a − o) ×
        // (b − o)) is ε, ε² and −ε² for the up, right and left edges.
        assert!(to_up.positive && to_right.positive && !to_left.positive);
    }

    #[test]
    fn a_ray_along_an_edge_is_decided_by_the_tilt() {
        let line = ortho_z(Vec3::new(0.0, 0.0, 3.0));
        let down = edge_side(&line, Vec3::new(0.0, 0.0, 1.0), Vec3::ZERO);
        let up = edge_side(&line, Vec3::ZERO, Vec3::new(0.0, 0.0, 1.0));
        assert_eq!((down.value, up.value), (0.0, 0.0));
        assert_ne!(down.positive, up.positive);
        // A parallel edge beside the ray is decided by the tilt too, by its side.
        let left = edge_side(&line, Vec3::new(-1.0, 0.0, 0.0), Vec3::new(-1.0, 0.0, 1.0));
        let right = edge_side(&line, Vec3::new(1.0, 0.0, 0.0), Vec3::new(1.0, 0.0, 1.0));
        assert_eq!((left.value, right.value), (0.0, 0.0));
        assert_ne!(left.positive, right.positive);
    }
}
