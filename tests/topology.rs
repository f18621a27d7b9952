//! Topology of the generated meshes: face pairing, neighbour symmetry, exterior face
//! counts and orientation, closed-surface and volume identities, boundary Euler
//! characteristics, conformity of split hexahedra, and face planes.

use glam::DVec3;
use tetcast::mesh::generate::{generate, GridParams, MeshKind};
use tetcast::mesh::TetMesh;
use tetcast::topology::{outward_face_vertices, Topology, FACE_VERTICES, NO_FACE, NO_NEIGHBOR};

fn mesh_and_topology(kind: MeshKind, resolution: [usize; 3]) -> (GridParams, TetMesh, Topology) {
    let params = GridParams {
        kind,
        resolution,
        bounds: (DVec3::new(-1.0, 0.5, 2.0), DVec3::new(1.5, 2.0, 3.25)),
    };
    let mesh = generate(&params).expect("valid parameters");
    let topology = Topology::build(&mesh);
    (params, mesh, topology)
}

fn all_meshes() -> Vec<(GridParams, TetMesh, Topology)> {
    vec![
        mesh_and_topology(MeshKind::Kuhn, [4, 3, 5]),
        mesh_and_topology(MeshKind::Cavity, [5, 4, 6]),
        mesh_and_topology(MeshKind::Tunnel, [6, 5, 3]),
        mesh_and_topology(MeshKind::HexGrid, [3, 4, 2]),
    ]
}

fn sorted(mut ids: [u32; 3]) -> [u32; 3] {
    ids.sort_unstable();
    ids
}

#[test]
fn interior_faces_have_two_tets_and_neighbours_are_symmetric() {
    for (params, mesh, topo) in all_meshes() {
        let kind = params.kind.name();
        let mut sharers = vec![0usize; topo.face_count()];
        for faces in &topo.tet_faces {
            for &f in faces {
                sharers[f as usize] += 1;
            }
        }
        assert!(sharers.iter().all(|&s| s == 1 || s == 2), "{kind}");
        assert!(topo.non_manifold_faces.is_empty(), "{kind}");
        assert_eq!(topo.same_side_pairs, 0, "{kind}");
        let interior = sharers.iter().filter(|&&s| s == 2).count();
        assert_eq!(topo.interior_face_count(), interior, "{kind}");
        assert_eq!(
            topo.face_count(),
            interior + topo.exterior_faces.len(),
            "{kind}"
        );
        assert_eq!(
            4 * mesh.tets.len(),
            2 * interior + topo.exterior_faces.len()
        );

        for (t, tet) in mesh.tets.iter().enumerate() {
            for f in 0..4 {
                let face_vertices = sorted(outward_face_vertices(*tet, f));
                assert_eq!(
                    topo.faces[topo.tet_faces[t][f] as usize], face_vertices,
                    "{kind}"
                );
                let Some((u, g)) = topo.neighbor(t, f) else {
                    assert_eq!(topo.neighbor_faces[t][f], NO_FACE);
                    continue;
                };
                let (u, g) = (u as usize, g as usize);
                assert_ne!(u, t, "{kind}: tet {t} is its own neighbour");
                assert_eq!(topo.neighbors[u][g], t as u32, "{kind}: tet {t} face {f}");
                assert_eq!(topo.neighbor_faces[u][g] as usize, f, "{kind}");
                assert_eq!(
                    sorted(outward_face_vertices(mesh.tets[u], g)),
                    face_vertices,
                    "{kind}"
                );
                assert_eq!(topo.tet_faces[u][g], topo.tet_faces[t][f], "{kind}");
            }
        }
    }
}

#[test]
fn exterior_face_counts_match_the_grid() {
    for (params, _, topo) in all_meshes() {
        assert_eq!(
            topo.exterior_faces.len(),
            params.exterior_face_count(),
            "{}",
            params.kind.name()
        );
    }
    // The formula itself for the full box: 2 triangles per boundary square.
    let (nx, ny, nz) = (4, 3, 5);
    let (_, _, kuhn) = mesh_and_topology(MeshKind::Kuhn, [nx, ny, nz]);
    assert_eq!(
        kuhn.exterior_faces.len(),
        2 * (2 * (nx * ny + ny * nz + nx * nz))
    );
    // Cavity: the outer box plus the 2 × 2 × 2 hole's walls of a 6³ grid.
    let (_, _, cavity) = mesh_and_topology(MeshKind::Cavity, [6, 6, 6]);
    assert_eq!(cavity.exterior_faces.len(), 2 * (6 * 36 + 6 * 4));
    // Tunnel through a 3 × 3 × 2 grid: 1 × 1 hole, 2 cells long.
    let (_, _, tunnel) = mesh_and_topology(MeshKind::Tunnel, [3, 3, 2]);
    assert_eq!(tunnel.exterior_faces.len(), 2 * (4 * 6 + 2 * 8 + 4 * 2));
}

#[test]
fn boundary_euler_characteristics_and_components() {
    let expect = [
        (MeshKind::Kuhn, 2, 1, 0),
        (MeshKind::Cavity, 4, 2, 0),
        (MeshKind::Tunnel, 0, 1, 1),
        (MeshKind::HexGrid, 2, 1, 0),
    ];
    for ((params, _, topo), (kind, chi, components, genus)) in all_meshes().into_iter().zip(expect)
    {
        assert_eq!(params.kind, kind);
        let b = topo.boundary;
        assert_eq!(topo.boundary_euler_characteristic(), chi, "{}", kind.name());
        assert_eq!(b.components, components, "{}", kind.name());
        assert_eq!(b.genus(), Some(genus), "{}", kind.name());
        assert_eq!((b.open_edges, b.non_manifold_edges), (0, 0));
        assert_eq!(b.faces, topo.exterior_faces.len());
    }
}

#[test]
fn split_hex_grid_is_conforming() {
    let (params, mesh, topo) = mesh_and_topology(MeshKind::HexGrid, [4, 3, 3]);
    let (lo, hi) = params.bounds;
    for f in &topo.exterior_faces {
        let p = f.vertices.map(|v| mesh.points[v as usize]);
        let on_box_side = (0..3).any(|axis| {
            p.iter().all(|q| q[axis] == lo[axis]) || p.iter().all(|q| q[axis] == hi[axis])
        });
        assert!(
            on_box_side,
            "interior crack at tet {} face {}",
            f.tet, f.face
        );
    }
    assert_eq!(topo.exterior_faces.len(), params.exterior_face_count());
}

#[test]
fn exterior_faces_point_away_from_the_opposite_vertex() {
    for (_, mesh, topo) in all_meshes() {
        for f in &topo.exterior_faces {
            let tet = mesh.tets[f.tet as usize];
            assert_eq!(f.vertices, outward_face_vertices(tet, f.face as usize));
            assert_eq!(topo.neighbors[f.tet as usize][f.face as usize], NO_NEIGHBOR);
            let [a, b, c] = f.vertices.map(|v| mesh.points[v as usize]);
            let opposite = mesh.points[tet[f.face as usize] as usize];
            assert!((b - a).cross(c - a).dot(opposite - a) < 0.0);
            let plane = topo.planes[f.tet as usize][f.face as usize];
            assert!(plane.signed_distance(opposite) < 0.0);
        }
    }
}

#[test]
fn closed_boundary_and_divergence_theorem_volume() {
    for (params, mesh, topo) in all_meshes() {
        let mut area_normal = DVec3::ZERO;
        let mut flux_volume = 0.0;
        for f in &topo.exterior_faces {
            let [a, b, c] = f.vertices.map(|v| mesh.points[v as usize]);
            // Half the cross product: area × unit outward normal.
            let weighted = (b - a).cross(c - a) / 2.0;
            area_normal += weighted;
            flux_volume += weighted.dot((a + b + c) / 3.0) / 3.0;
        }
        let volume: f64 = (0..mesh.tets.len()).map(|t| mesh.tet_volume(t)).sum();
        let (lo, hi) = params.bounds;
        let extent = hi - lo;
        let cells = params.resolution.iter().product::<usize>() as f64;
        let expected = extent.x * extent.y * extent.z * params.cell_count() as f64 / cells;
        let kind = params.kind.name();
        assert!(area_normal.length() < 1e-12, "{kind}: {area_normal}");
        assert!(
            (volume - expected).abs() < 1e-12,
            "{kind}: {volume} vs {expected}"
        );
        assert!(
            (flux_volume - volume).abs() < 1e-12,
            "{kind}: {flux_volume} vs {volume}"
        );
    }
}

#[test]
fn every_vertex_lies_on_or_behind_its_tets_face_planes() {
    for (_, mesh, topo) in all_meshes() {
        for (t, planes) in topo.planes.iter().enumerate() {
            let p = mesh.tet_points(t);
            for (f, plane) in planes.iter().enumerate() {
                assert!((plane.normal.length() - 1.0).abs() < 1e-12);
                for (v, q) in p.iter().enumerate() {
                    let d = plane.signed_distance(*q);
                    if FACE_VERTICES[f].contains(&v) {
                        assert!(d.abs() < 1e-12, "tet {t} face {f} vertex {v}: {d}");
                    } else {
                        assert!(d < -1e-6, "tet {t} face {f}: opposite vertex at {d}");
                    }
                }
            }
        }
    }
}

/// A duplicated tet: each face it shares with a neighbour now has three tets on it.
#[test]
fn three_tets_sharing_one_face_are_reported_non_manifold() {
    let mut mesh = generate(&GridParams::new(MeshKind::Kuhn, [1, 1, 1])).expect("valid");
    let base = Topology::build(&mesh);
    let inner_faces: Vec<usize> = (0..4)
        .filter(|&f| base.neighbors[0][f] != NO_NEIGHBOR)
        .collect();
    assert_eq!(inner_faces.len(), 2);
    let copy = mesh.tets.len() as u32;
    mesh.tets.push(mesh.tets[0]);
    let topo = Topology::build(&mesh);

    assert_eq!(topo.non_manifold_faces.len(), inner_faces.len());
    for &f in &inner_faces {
        let vertices = sorted(outward_face_vertices(mesh.tets[0], f));
        let nm = topo
            .non_manifold_faces
            .iter()
            .find(|nm| topo.faces[nm.face as usize] == vertices)
            .expect("listed as non-manifold");
        assert_eq!(nm.tets.len(), 3);
        assert_eq!(nm.tets[0], (0, f as u8));
        assert_eq!(nm.tets[2], (copy, f as u8));
    }
    for f in 0..4 {
        if inner_faces.contains(&f) {
            // Tet 0 keeps its real neighbour (the other side); the copy is left exterior.
            assert_eq!(topo.neighbors[0][f], base.neighbors[0][f]);
            assert_eq!(topo.neighbor(copy as usize, f), None);
            assert!(topo
                .exterior_faces
                .iter()
                .any(|e| e.tet == copy && e.face as usize == f));
        } else {
            // On the hull, tet 0 and its copy pair up, on the same side of the face.
            assert_eq!(topo.neighbor(0, f), Some((copy, f as u8)));
        }
    }
    assert_eq!(topo.same_side_pairs, 4 - inner_faces.len());
    // Tet 0's two hull faces are paired now; the copy's two left-over faces replace them.
    assert_eq!(topo.exterior_faces.len(), base.exterior_faces.len());
    assert_eq!(topo.interior_face_count(), base.interior_face_count() + 2);
}
