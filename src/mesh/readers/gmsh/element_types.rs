//! The Gmsh element types tetcast knows, their VTK cell types and the translation of
//! Gmsh's node order to VTK's.

use crate::mesh::raw::vtk_cell::{self, Class};

/// How a Gmsh element type maps to VTK.
#[derive(Debug, Clone, Copy)]
pub(super) struct GmshType {
    /// Nodes per element in the file.
    pub(super) nodes: usize,
    pub(super) vtk: u8,
    /// VTK node `i` is Gmsh node `order[i]`; nodes past `order.len()` follow in Gmsh
    /// order, except where `truncate` drops them.
    pub(super) order: &'static [usize],
    pub(super) truncate: bool,
}

// Node orders, checked against the reference coordinates gmsh 4.15 reports
// (gmsh.model.mesh.getElementProperties) and VTK's cell documentation. Corners agree for
// the tet, hexahedron and pyramid. The prism's do not: Gmsh's (0,1,2) triangle faces its
// (3,4,5) one, VTK's wedge has the (0,1,2) normal pointing away from it, so corners 1/2 and
// 4/5 swap (as meshio does). Mid-edge and mid-face nodes are listed in different orders;
// the tables below give VTK's full order for the quadratic types, although tetcast only
// uses the corners (it linearises).
const WEDGE6: [usize; 6] = [0, 2, 1, 3, 5, 4];
const TET10: [usize; 10] = [0, 1, 2, 3, 4, 5, 6, 7, 9, 8];
const HEX20: [usize; 20] = [
    0, 1, 2, 3, 4, 5, 6, 7, 8, 11, 13, 9, 16, 18, 19, 17, 10, 12, 14, 15,
];
const HEX27: [usize; 27] = [
    0, 1, 2, 3, 4, 5, 6, 7, 8, 11, 13, 9, 16, 18, 19, 17, 10, 12, 14, 15, 22, 23, 21, 24, 20, 25,
    26,
];
// Edges of the swapped wedge: VTK (0,1) = Gmsh (0,2) = node 7, and so on.
const WEDGE15: [usize; 15] = [0, 2, 1, 3, 5, 4, 7, 9, 6, 13, 14, 12, 8, 11, 10];
const WEDGE18: [usize; 18] = [0, 2, 1, 3, 5, 4, 7, 9, 6, 13, 14, 12, 8, 11, 10, 16, 17, 15];
const PYRAMID13: [usize; 13] = [0, 1, 2, 3, 4, 5, 8, 10, 6, 7, 9, 11, 12];

// (Gmsh code, nodes) of the Lagrange families past quadratic, from gmsh's element table.
#[rustfmt::skip]
const LINES: &[(i64, usize)] = &[
    (26, 4), (27, 5), (28, 6), (62, 7), (63, 8), (64, 9), (65, 10), (66, 11),
];
#[rustfmt::skip]
const TRIANGLES: &[(i64, usize)] = &[
    (20, 9), (21, 10), (22, 12), (23, 15), (24, 15), (25, 21), (42, 28), (43, 36), (44, 45),
    (45, 55), (46, 66), (52, 18), (53, 21), (54, 24), (55, 27), (56, 30),
];
#[rustfmt::skip]
const QUADS: &[(i64, usize)] = &[
    (36, 16), (37, 25), (38, 36), (39, 12), (40, 16), (41, 20), (47, 49), (48, 64), (49, 81),
    (50, 100), (51, 121), (57, 24), (58, 28), (59, 32), (60, 36), (61, 40),
];
#[rustfmt::skip]
const TETS: &[(i64, usize)] = &[
    (29, 20), (30, 35), (31, 56), (32, 22), (33, 28), (71, 84), (72, 120), (73, 165),
    (74, 220), (75, 286), (79, 34), (80, 40), (81, 46), (82, 52), (83, 58), (137, 16),
];
#[rustfmt::skip]
const HEXES: &[(i64, usize)] = &[
    (92, 64), (93, 125), (94, 216), (95, 343), (96, 512), (97, 729), (98, 1000), (99, 32),
    (100, 44), (101, 56), (102, 68), (103, 80), (104, 92), (105, 104),
];
#[rustfmt::skip]
const PYRAMIDS: &[(i64, usize)] = &[
    (118, 30), (119, 55), (120, 91), (121, 140), (122, 204), (123, 285), (124, 385), (125, 21),
    (126, 29), (127, 37), (128, 45), (129, 53), (130, 61), (131, 69),
];

/// The VTK mapping of Gmsh element type `code`, or `None` for types tetcast does not know.
/// Higher-order types past the quadratic ones become VTK Lagrange cells of the same shape;
/// their corners come first in both formats (and the same, for tets, hexahedra and
/// pyramids), the other nodes keep Gmsh's order, which is not VTK's: only corners are used.
pub(super) fn gmsh_type(code: i64) -> Option<GmshType> {
    use vtk_cell as v;
    let same = |nodes, vtk| GmshType {
        nodes,
        vtk,
        order: &[],
        truncate: false,
    };
    let ordered = |nodes, vtk, order: &'static [usize]| GmshType {
        nodes,
        vtk,
        order,
        truncate: false,
    };
    Some(match code {
        1 => same(2, 3),
        2 => same(3, 5),
        3 => same(4, 9),
        4 => same(4, v::TETRA),
        5 => same(8, v::HEXAHEDRON),
        6 => ordered(6, v::WEDGE, &WEDGE6),
        7 => same(5, v::PYRAMID),
        8 => same(3, 21),
        9 => same(6, 22),
        10 => same(9, 28),
        11 => ordered(10, v::QUADRATIC_TETRA, &TET10),
        12 => ordered(27, v::TRIQUADRATIC_HEXAHEDRON, &HEX27),
        13 => ordered(18, v::BIQUADRATIC_QUADRATIC_WEDGE, &WEDGE18),
        // VTK's 13-node pyramid: the base-centre node 13 is dropped.
        14 => GmshType {
            nodes: 14,
            vtk: v::QUADRATIC_PYRAMID,
            order: &PYRAMID13,
            truncate: true,
        },
        15 => same(1, 1),
        16 => same(8, 23),
        17 => ordered(20, v::QUADRATIC_HEXAHEDRON, &HEX20),
        18 => ordered(15, v::QUADRATIC_WEDGE, &WEDGE15),
        19 => ordered(13, v::QUADRATIC_PYRAMID, &PYRAMID13),
        _ => {
            let find = |table: &[(i64, usize)]| table.iter().find(|e| e.0 == code).map(|e| e.1);
            if let Some(n) = find(LINES) {
                same(n, 68) // Lagrange curve
            } else if let Some(n) = find(TRIANGLES) {
                same(n, 69) // Lagrange triangle
            } else if let Some(n) = find(QUADS) {
                same(n, 70) // Lagrange quadrilateral
            } else if let Some(n) = find(TETS) {
                same(n, v::LAGRANGE_TETRAHEDRON)
            } else if let Some(n) = find(HEXES) {
                same(n, v::LAGRANGE_HEXAHEDRON)
            } else if let Some(n) = find(PYRAMIDS) {
                same(n, v::LAGRANGE_PYRAMID)
            } else {
                return None;
            }
        }
    })
}

/// Whether Gmsh element type `gmsh_code` is a volume cell.
pub(super) fn is_volume(gmsh_code: u8) -> bool {
    gmsh_type(i64::from(gmsh_code))
        .is_some_and(|t| matches!(vtk_cell::classify(t.vtk), Class::Volume { .. }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wedge_corners_turn_to_vtk_handedness() {
        let t = gmsh_type(6).unwrap();
        assert_eq!(t.order, WEDGE6);
        // Every order table is a permutation of its first nodes.
        for order in [&TET10[..], &HEX20, &HEX27, &WEDGE15, &WEDGE18, &PYRAMID13] {
            let mut s = order.to_vec();
            s.sort_unstable();
            assert!(s.iter().enumerate().all(|(i, &k)| i == k));
        }
    }
}
