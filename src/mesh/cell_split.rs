//! Conforming split of linear volume cells (hexahedra, wedges, pyramids, prisms) into
//! tetrahedra.
//!
//! Rule: every polygonal face is triangulated as a fan from its smallest *global* point id
//! (for a quad: the diagonal through that point). Two cells that share a face therefore
//! split it the same way, whatever their local node orders, and no crack appears.
//! Each cell is then split by *pulling* its smallest-id corner `v`: one tet per triangle of
//! every face that does not contain `v`. The faces that contain `v` are split by fans from
//! `v`, which is their smallest id too, so the rule above holds for them as well. For a
//! convex cell this is a valid tetrahedralisation: a hexahedron gives 6 tets, a wedge 3,
//! a pyramid 2, a pentagonal prism 9 and a hexagonal prism 12.

use super::raw::vtk_cell;

/// Faces of each linear cell type, as local corner indices in VTK's node order.
fn faces(linear_type: u8) -> &'static [&'static [usize]] {
    match linear_type {
        vtk_cell::HEXAHEDRON => &[
            &[0, 1, 2, 3],
            &[4, 5, 6, 7],
            &[0, 1, 5, 4],
            &[1, 2, 6, 5],
            &[2, 3, 7, 6],
            &[3, 0, 4, 7],
        ],
        vtk_cell::WEDGE => &[
            &[0, 1, 2],
            &[3, 4, 5],
            &[0, 1, 4, 3],
            &[1, 2, 5, 4],
            &[2, 0, 3, 5],
        ],
        vtk_cell::PYRAMID => &[
            &[0, 1, 2, 3],
            &[0, 1, 4],
            &[1, 2, 4],
            &[2, 3, 4],
            &[3, 0, 4],
        ],
        vtk_cell::PENTAGONAL_PRISM => &[
            &[0, 1, 2, 3, 4],
            &[5, 6, 7, 8, 9],
            &[0, 1, 6, 5],
            &[1, 2, 7, 6],
            &[2, 3, 8, 7],
            &[3, 4, 9, 8],
            &[4, 0, 5, 9],
        ],
        vtk_cell::HEXAGONAL_PRISM => &[
            &[0, 1, 2, 3, 4, 5],
            &[6, 7, 8, 9, 10, 11],
            &[0, 1, 7, 6],
            &[1, 2, 8, 7],
            &[2, 3, 9, 8],
            &[3, 4, 10, 9],
            &[4, 5, 11, 10],
            &[5, 0, 6, 11],
        ],
        _ => &[],
    }
}

/// Splits one linear cell, given by the global ids of its corners in VTK order, into tets
/// appended to `out` (not yet positively oriented: `build` orients every tet).
/// A voxel is reordered to a hexahedron first. Tets whose corners repeat a point id (from
/// collapsed cells) are dropped; the return value counts them.
pub fn split_cell(linear_type: u8, corners: &[u32], out: &mut Vec<[u32; 4]>) -> usize {
    if linear_type == vtk_cell::TETRA {
        out.push([corners[0], corners[1], corners[2], corners[3]]);
        return 0;
    }
    if linear_type == vtk_cell::VOXEL {
        // Voxel corners run x-fastest; a hexahedron's go round each face.
        let hex = [0, 1, 3, 2, 4, 5, 7, 6].map(|i| corners[i]);
        return split_cell(vtk_cell::HEXAHEDRON, &hex, out);
    }
    let apex = (0..corners.len())
        .min_by_key(|&i| corners[i])
        .expect("a volume cell has corners");
    let apex_id = corners[apex];
    let mut collapsed = 0;
    for face in faces(linear_type) {
        if face.iter().any(|&i| corners[i] == apex_id) {
            continue;
        }
        // Fan from the face's smallest global id.
        let start = (0..face.len())
            .min_by_key(|&k| corners[face[k]])
            .expect("a face has corners");
        let id = |k: usize| corners[face[(start + k) % face.len()]];
        for k in 1..face.len() - 1 {
            let tet = [apex_id, id(0), id(k), id(k + 1)];
            if has_repeat(&tet) {
                collapsed += 1;
            } else {
                out.push(tet);
            }
        }
    }
    collapsed
}

fn has_repeat(t: &[u32; 4]) -> bool {
    t[0] == t[1] || t[0] == t[2] || t[0] == t[3] || t[1] == t[2] || t[1] == t[3] || t[2] == t[3]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn signed_volume(p: &[[f64; 3]], t: [u32; 4]) -> f64 {
        let a = p[t[0] as usize];
        let d = |q: [f64; 3]| [q[0] - a[0], q[1] - a[1], q[2] - a[2]];
        let (b, c, e) = (
            d(p[t[1] as usize]),
            d(p[t[2] as usize]),
            d(p[t[3] as usize]),
        );
        (b[0] * (c[1] * e[2] - c[2] * e[1]) - b[1] * (c[0] * e[2] - c[2] * e[0])
            + b[2] * (c[0] * e[1] - c[1] * e[0]))
            / 6.0
    }

    /// Every permutation-free relabelling of a unit cube splits into 6 tets of total
    /// volume 1, none of them flat.
    #[test]
    fn hexahedron_volume_is_preserved_for_every_min_corner() {
        let p = [
            [0., 0., 0.],
            [1., 0., 0.],
            [1., 1., 0.],
            [0., 1., 0.],
            [0., 0., 1.],
            [1., 0., 1.],
            [1., 1., 1.],
            [0., 1., 1.],
        ];
        for shift in 0..8u32 {
            // Global ids rotated so each corner in turn is the smallest.
            let ids: Vec<u32> = (0..8u32).map(|i| (i + 8 - shift) % 8).collect();
            let mut pts = [[0.0; 3]; 8];
            for (local, &g) in ids.iter().enumerate() {
                pts[g as usize] = p[local];
            }
            let mut tets = Vec::new();
            assert_eq!(split_cell(vtk_cell::HEXAHEDRON, &ids, &mut tets), 0);
            assert_eq!(tets.len(), 6);
            let vol: f64 = tets.iter().map(|&t| signed_volume(&pts, t).abs()).sum();
            assert!((vol - 1.0).abs() < 1e-12, "shift {shift}: volume {vol}");
            assert!(tets.iter().all(|&t| signed_volume(&pts, t).abs() > 1e-3));
        }
    }

    #[test]
    fn wedge_pyramid_and_prisms_keep_their_volume() {
        // Unit right-triangle wedge: volume 1/2.
        let w = [
            [0., 0., 0.],
            [1., 0., 0.],
            [0., 1., 0.],
            [0., 0., 1.],
            [1., 0., 1.],
            [0., 1., 1.],
        ];
        for shift in 0..6u32 {
            let ids: Vec<u32> = (0..6u32).map(|i| (i + 6 - shift) % 6).collect();
            let mut pts = [[0.0; 3]; 6];
            for (l, &g) in ids.iter().enumerate() {
                pts[g as usize] = w[l];
            }
            let mut tets = Vec::new();
            split_cell(vtk_cell::WEDGE, &ids, &mut tets);
            assert_eq!(tets.len(), 3);
            let vol: f64 = tets.iter().map(|&t| signed_volume(&pts, t).abs()).sum();
            assert!((vol - 0.5).abs() < 1e-12);
        }
        // Square pyramid, base 1x1, height 1: volume 1/3.
        let py = [
            [0., 0., 0.],
            [1., 0., 0.],
            [1., 1., 0.],
            [0., 1., 0.],
            [0.5, 0.5, 1.],
        ];
        for shift in 0..5u32 {
            let ids: Vec<u32> = (0..5u32).map(|i| (i + 5 - shift) % 5).collect();
            let mut pts = [[0.0; 3]; 5];
            for (l, &g) in ids.iter().enumerate() {
                pts[g as usize] = py[l];
            }
            let mut tets = Vec::new();
            split_cell(vtk_cell::PYRAMID, &ids, &mut tets);
            assert_eq!(tets.len(), 2);
            let vol: f64 = tets.iter().map(|&t| signed_volume(&pts, t).abs()).sum();
            assert!((vol - 1.0 / 3.0).abs() < 1e-12);
        }
        // Regular hexagonal prism of unit height.
        let mut hp = Vec::new();
        for z in [0.0, 1.0] {
            for k in 0..6 {
                let a = k as f64 * std::f64::consts::PI / 3.0;
                hp.push([a.cos(), a.sin(), z]);
            }
        }
        let ids: Vec<u32> = (0..12).collect();
        let mut tets = Vec::new();
        split_cell(vtk_cell::HEXAGONAL_PRISM, &ids, &mut tets);
        let vol: f64 = tets.iter().map(|&t| signed_volume(&hp, t).abs()).sum();
        assert!((vol - 1.5 * 3f64.sqrt()).abs() < 1e-12, "{vol}");
    }

    #[test]
    fn collapsed_hexahedron_drops_flat_tets() {
        // Top face collapsed to one point: a pyramid written as a hexahedron.
        let ids = [0, 1, 2, 3, 4, 4, 4, 4];
        let mut tets = Vec::new();
        let dropped = split_cell(vtk_cell::HEXAHEDRON, &ids, &mut tets);
        assert!(dropped > 0);
        assert!(tets.iter().all(|t| !has_repeat(t)));
    }
}
