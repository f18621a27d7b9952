//! Uniform refinement (`tetcast bench scale --refine`): every tet split into 8 by its
//! edge midpoints (Bey's red refinement: four corner tets and the inner octahedron cut
//! along one diagonal), so a mesh of n tets becomes 8n, the same shape at twice the
//! resolution. Point fields get the mean of the edge's two ends at each midpoint, which
//! is exact for the piecewise-linear field the renderer interpolates: the refined mesh
//! shows the same image, and a ray crosses about twice as many tets.

use super::{signed_volume, TetMesh};
use std::collections::HashMap;

/// The mesh with every tet split into 8, each child with positive volume where its
/// parent had it (children of a zero-volume tet keep the parent's orientation's sign).
pub fn refine(mesh: &TetMesh) -> TetMesh {
    let mut points = mesh.points.clone();
    let mut fields: Vec<Vec<f64>> = mesh.fields.iter().map(|f| f.values.clone()).collect();
    // One midpoint per edge, shared by every tet around it.
    let mut midpoints: HashMap<(u32, u32), u32> = HashMap::new();
    let mut midpoint = |a: u32, b: u32| -> u32 {
        let key = (a.min(b), a.max(b));
        *midpoints.entry(key).or_insert_with(|| {
            let id = points.len() as u32;
            points.push((points[a as usize] + points[b as usize]) * 0.5);
            for values in &mut fields {
                let mean = 0.5 * (values[a as usize] + values[b as usize]);
                values.push(mean);
            }
            id
        })
    };
    let mut children = Vec::with_capacity(mesh.tets.len() * 8);
    for &[v0, v1, v2, v3] in &mesh.tets {
        let (m01, m02, m03) = (midpoint(v0, v1), midpoint(v0, v2), midpoint(v0, v3));
        let (m12, m13, m23) = (midpoint(v1, v2), midpoint(v1, v3), midpoint(v2, v3));
        children.extend([
            // Corners: scaled copies of the parent about each vertex.
            [v0, m01, m02, m03],
            [m01, v1, m12, m13],
            [m02, m12, v2, m23],
            [m03, m13, m23, v3],
            // The octahedron, cut along m02–m13.
            [m01, m02, m03, m13],
            [m01, m02, m13, m12],
            [m02, m03, m13, m23],
            [m02, m12, m23, m13],
        ]);
    }
    let parent_signs: Vec<f64> = (0..mesh.tets.len())
        .map(|t| signed_volume(mesh.tet_points(t)).signum())
        .collect();
    // The octahedron's tets are listed without regard to orientation: swap two
    // vertices of each child whose sign differs from its parent's.
    for (k, child) in children.iter_mut().enumerate() {
        let corners = child.map(|v| points[v as usize]);
        let sign = signed_volume(corners).signum();
        if sign != 0.0 && sign != parent_signs[k / 8] && parent_signs[k / 8] != 0.0 {
            child.swap(2, 3);
        }
    }
    let mut refined = TetMesh {
        points,
        tets: children,
        fields: mesh.fields.clone(),
        report: mesh.report.clone(),
    };
    for (field, values) in refined.fields.iter_mut().zip(fields) {
        field.values = values;
    }
    refined.report.notes.push(format!(
        "refined uniformly: {} tets split into 8 each",
        mesh.tets.len()
    ));
    refined
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::generate::{generate, GridParams, MeshKind};

    #[test]
    fn refinement_keeps_volume_orientation_and_linear_fields() {
        let mut mesh = generate(&GridParams::new(MeshKind::Cavity, [3, 3, 3])).unwrap();
        let linear = |p: glam::DVec3| p.x + 2.0 * p.y - 0.5 * p.z;
        mesh.fields[0].values = mesh.points.iter().map(|&p| linear(p)).collect();
        let refined = refine(&mesh);
        assert_eq!(refined.tets.len(), 8 * mesh.tets.len());
        let volume = |m: &TetMesh| -> f64 {
            (0..m.tets.len())
                .map(|t| signed_volume(m.tet_points(t)))
                .sum()
        };
        assert!((volume(&refined) - volume(&mesh)).abs() < 1e-12 * volume(&mesh).abs());
        for t in 0..refined.tets.len() {
            assert!(
                signed_volume(refined.tet_points(t)) > 0.0,
                "child {t} inverted"
            );
        }
        // The corner children are exactly an eighth of their parent.
        for t in 0..mesh.tets.len() {
            let parent = signed_volume(mesh.tet_points(t));
            for c in 0..4 {
                let child = signed_volume(refined.tet_points(8 * t + c));
                assert!((child - parent / 8.0).abs() < 1e-12 * parent.abs());
            }
        }
        // A linear field stays linear: every point carries its position's value.
        let field = &refined.fields[0];
        for (p, v) in refined.points.iter().zip(&field.values) {
            assert!((v - linear(*p)).abs() < 1e-12, "at {p:?}: {v}");
        }
        // Every edge's midpoint is shared: a closed mesh stays closed (Euler: the
        // refined point count is V + E).
        let topology = crate::topology::Topology::build(&refined);
        let boundary = |t: &crate::topology::Topology| {
            t.neighbors
                .iter()
                .flatten()
                .filter(|&&n| n == crate::topology::NO_NEIGHBOR)
                .count()
        };
        let before = boundary(&crate::topology::Topology::build(&mesh));
        assert_eq!(boundary(&topology), 4 * before);
    }
}
