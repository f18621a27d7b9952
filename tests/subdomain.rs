//! Splitting a partitioned mesh into per-part subdomains (`partition::subdomain::split`)
//! on generated meshes and on `data/forebody.vtu`, with METIS and RCB partitions: every
//! tet in exactly one part with its exact coordinates and field values, exterior and
//! cut faces accounted for against the whole mesh's topology, cut faces paired across
//! parts with opposite orientation, volumes conserved, and P = 1 giving the whole mesh.

use std::collections::HashMap;
use std::path::Path;
use std::time::Instant;
use tetcast::mesh::generate::{generate, GridParams, MeshKind};
use tetcast::mesh::TetMesh;
use tetcast::partition::subdomain::{split, BoundaryKind, Subdomain};
use tetcast::partition::{partition, Partition, Partitioner};
use tetcast::topology::{outward_face_vertices, Topology, NO_FACE, NO_NEIGHBOR};

const VOLUME_REL_TOLERANCE: f64 = 1e-12;

fn grid(kind: MeshKind, n: usize) -> (TetMesh, Topology) {
    let mesh = generate(&GridParams::new(kind, [n, n, n])).expect("grid");
    let topology = Topology::build(&mesh);
    (mesh, topology)
}

fn forebody() -> (TetMesh, Topology) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/forebody.vtu");
    let mesh = tetcast::mesh::load_mesh(&path).expect("forebody.vtu loads");
    let topology = Topology::build(&mesh);
    (mesh, topology)
}

/// Interior faces whose two tets lie in different parts, from the unique faces.
fn cut_interior_faces(topology: &Topology, part_of: &[u32]) -> usize {
    let mut sharers: Vec<Vec<u32>> = vec![Vec::new(); topology.face_count()];
    for (t, faces) in topology.tet_faces.iter().enumerate() {
        for &f in faces {
            sharers[f as usize].push(t as u32);
        }
    }
    sharers
        .iter()
        .filter(|s| s.len() == 2 && part_of[s[0] as usize] != part_of[s[1] as usize])
        .count()
}

/// The parity of the permutation that sorts three distinct ids.
fn parity(v: [u32; 3]) -> bool {
    (v[0] > v[1]) ^ (v[0] > v[2]) ^ (v[1] > v[2])
}

fn sorted(mut v: [u32; 3]) -> [u32; 3] {
    v.sort_unstable();
    v
}

/// A cut face seen from one part: (part, part across, outward global vertex ids).
type CutSide = (u32, u32, [u32; 3]);

/// Global vertex ids of exterior face `i` of `sub`.
fn global_face(sub: &Subdomain, i: usize) -> [u32; 3] {
    sub.topology.exterior_faces[i]
        .vertices
        .map(|v| sub.global_point[v as usize])
}

/// Checks (a)–(e) of a split of `mesh` by `p`.
fn check_split(label: &str, mesh: &TetMesh, topology: &Topology, p: &Partition) -> Vec<Subdomain> {
    let subs = split(mesh, topology, p);
    assert_eq!(subs.len(), p.parts, "{label}");
    assert_eq!(split(mesh, topology, p), subs, "{label}: deterministic");

    // (a) every tet once, exact coordinates, vertex order and field values.
    let mut seen = vec![0u32; mesh.tets.len()];
    for (k, sub) in subs.iter().enumerate() {
        assert_eq!(sub.part as usize, k, "{label}");
        assert_eq!(sub.mesh.tets.len(), sub.global_tet.len(), "{label}");
        assert_eq!(sub.mesh.points.len(), sub.global_point.len(), "{label}");
        assert!(sub.global_tet.windows(2).all(|w| w[0] < w[1]), "{label}");
        assert!(sub.global_point.windows(2).all(|w| w[0] < w[1]), "{label}");
        assert_eq!(sub.mesh.fields.len(), mesh.fields.len(), "{label}");
        let mut used = vec![false; sub.mesh.points.len()];
        for (local, &g) in sub.global_tet.iter().enumerate() {
            seen[g as usize] += 1;
            assert_eq!(p.part_of[g as usize], sub.part, "{label}: tet {g}");
            let tet = sub.mesh.tets[local];
            assert_eq!(
                tet.map(|v| sub.global_point[v as usize]),
                mesh.tets[g as usize],
                "{label}: tet {g} vertex order"
            );
            for v in tet {
                used[v as usize] = true;
                let gv = sub.global_point[v as usize] as usize;
                let (a, b) = (sub.mesh.points[v as usize], mesh.points[gv]);
                assert!(
                    a.to_array().map(f64::to_bits) == b.to_array().map(f64::to_bits),
                    "{label}: point {gv} moved"
                );
                for (fs, fw) in sub.mesh.fields.iter().zip(&mesh.fields) {
                    assert_eq!(fs.name, fw.name, "{label}");
                    assert_eq!(
                        fs.values[v as usize].to_bits(),
                        fw.values[gv].to_bits(),
                        "{label}: field {} at point {gv}",
                        fs.name
                    );
                }
            }
        }
        assert!(used.iter().all(|&u| u), "{label}: an unused local point");
        assert_eq!(
            sub.face_kind.len(),
            sub.topology.exterior_faces.len(),
            "{label}"
        );
    }
    assert!(
        seen.iter().all(|&c| c == 1),
        "{label}: a tet not in exactly one part"
    );

    // The sub-topology's neighbours are the global ones within the part, and
    // NO_NEIGHBOR across cuts and the boundary.
    for sub in &subs {
        for (local, &g) in sub.global_tet.iter().enumerate() {
            for f in 0..4 {
                let across = topology.neighbors[g as usize][f];
                let local_across = sub.topology.neighbors[local][f];
                if across != NO_NEIGHBOR && p.part_of[across as usize] == sub.part {
                    assert_ne!(local_across, NO_NEIGHBOR, "{label}: tet {g} face {f}");
                    assert_eq!(sub.global_tet[local_across as usize], across, "{label}");
                    assert_eq!(
                        sub.topology.neighbor_faces[local][f],
                        topology.neighbor_faces[g as usize][f],
                        "{label}"
                    );
                } else {
                    assert_eq!(local_across, NO_NEIGHBOR, "{label}: tet {g} face {f}");
                    assert_eq!(sub.topology.neighbor_faces[local][f], NO_FACE, "{label}");
                }
            }
        }
    }

    // (b) exterior faces add up to the whole mesh's.
    let exterior: usize = subs
        .iter()
        .map(|s| {
            s.face_kind
                .iter()
                .filter(|&&k| k == BoundaryKind::Exterior)
                .count()
        })
        .sum();
    assert_eq!(exterior, topology.exterior_faces.len(), "{label}");

    // (c) cut faces pair up across parts with opposite orientation.
    let mut cuts: HashMap<[u32; 3], Vec<CutSide>> = HashMap::new();
    for sub in &subs {
        for (i, neighbor_part) in sub.cut_faces() {
            assert_ne!(neighbor_part, sub.part, "{label}");
            let v = global_face(sub, i);
            cuts.entry(sorted(v))
                .or_default()
                .push((sub.part, neighbor_part, v));
        }
    }
    let total_cuts: usize = cuts.values().map(Vec::len).sum();
    assert_eq!(
        total_cuts,
        2 * cut_interior_faces(topology, &p.part_of),
        "{label}: cut face count"
    );
    assert!(
        (p.parts == 1) == (total_cuts == 0),
        "{label}: {total_cuts} cut faces"
    );
    for (key, sides) in &cuts {
        assert_eq!(sides.len(), 2, "{label}: cut face {key:?} has {sides:?}");
        let [(a, a_to, va), (b, b_to, vb)] = [sides[0], sides[1]];
        assert!(a == b_to && b == a_to, "{label}: {key:?} {sides:?}");
        assert_ne!(parity(va), parity(vb), "{label}: {key:?} same orientation");
    }

    // (d) the sub-topology's exterior faces are exactly the part's global exterior faces
    // and its cut faces, with the same outward vertices.
    for sub in &subs {
        let mut expected: Vec<(u32, u8)> = topology
            .exterior_faces
            .iter()
            .filter(|e| p.part_of[e.tet as usize] == sub.part)
            .map(|e| (e.tet, e.face))
            .collect();
        for &g in &sub.global_tet {
            for f in 0..4 {
                let across = topology.neighbors[g as usize][f];
                if across != NO_NEIGHBOR && p.part_of[across as usize] != sub.part {
                    expected.push((g, f as u8));
                }
            }
        }
        expected.sort_unstable();
        let mut actual: Vec<(u32, u8)> = Vec::new();
        for (i, e) in sub.topology.exterior_faces.iter().enumerate() {
            let g = sub.global_tet[e.tet as usize];
            actual.push((g, e.face));
            assert_eq!(
                global_face(sub, i),
                outward_face_vertices(mesh.tets[g as usize], e.face as usize),
                "{label}"
            );
        }
        assert!(actual.windows(2).all(|w| w[0] < w[1]), "{label}: ordered");
        assert_eq!(actual, expected, "{label}: part {}", sub.part);
    }

    // (e) volumes add up.
    let whole: f64 = (0..mesh.tets.len()).map(|t| mesh.tet_volume(t)).sum();
    let parts: f64 = subs
        .iter()
        .map(|s| {
            (0..s.mesh.tets.len())
                .map(|t| s.mesh.tet_volume(t))
                .sum::<f64>()
        })
        .sum();
    assert!(
        (parts - whole).abs() <= VOLUME_REL_TOLERANCE * whole.abs(),
        "{label}: volume {parts} against {whole}"
    );
    subs
}

#[test]
fn generated_meshes_split_consistently() {
    for (kind, n) in [
        (MeshKind::Kuhn, 6),
        (MeshKind::Cavity, 9),
        (MeshKind::Tunnel, 6),
    ] {
        let (mesh, topology) = grid(kind, n);
        for method in Partitioner::ALL {
            for parts in [2, 4, 7] {
                let p = partition(&mesh, &topology, parts, method, None).expect("partition");
                check_split(
                    &format!("{} {n} {method} P={parts}", kind.name()),
                    &mesh,
                    &topology,
                    &p,
                );
            }
        }
    }
}

#[test]
fn forebody_splits_consistently() {
    let (mesh, topology) = forebody();
    for method in Partitioner::ALL {
        for parts in [2, 4, 7] {
            let p = partition(&mesh, &topology, parts, method, None).expect("partition");
            check_split(
                &format!("forebody {method} P={parts}"),
                &mesh,
                &topology,
                &p,
            );
        }
    }
    let p = partition(&mesh, &topology, 8, Partitioner::Metis, None).expect("partition");
    let start = Instant::now();
    let subs = split(&mesh, &topology, &p);
    let secs = start.elapsed().as_secs_f64();
    let cuts: usize = subs.iter().map(|s| s.cut_faces().count()).sum();
    println!(
        "split forebody ({} tets) into 8 metis parts in {:.1} ms ({} cut faces)",
        mesh.tets.len(),
        secs * 1e3,
        cuts
    );
}

#[test]
fn one_part_is_the_whole_mesh() {
    for kind in MeshKind::ALL {
        let (mesh, topology) = grid(kind, 5);
        for method in Partitioner::ALL {
            let p = partition(&mesh, &topology, 1, method, None).expect("partition");
            let subs = check_split(&format!("{} P=1", kind.name()), &mesh, &topology, &p);
            assert_eq!(subs.len(), 1);
            let sub = &subs[0];
            assert_eq!(sub.mesh.points, mesh.points, "{}", kind.name());
            assert_eq!(sub.mesh.tets, mesh.tets);
            assert_eq!(sub.mesh.fields, mesh.fields);
            assert_eq!(sub.topology, topology);
            assert!(sub.face_kind.iter().all(|&k| k == BoundaryKind::Exterior));
            assert!(sub
                .global_tet
                .iter()
                .enumerate()
                .all(|(i, &g)| g as usize == i));
            assert!(sub
                .global_point
                .iter()
                .enumerate()
                .all(|(i, &g)| g as usize == i));
        }
    }
}

/// A part's exterior faces (its own topology's, whole-mesh exterior and cut alike) are
/// the whole mesh's locally exterior faces of the part's tets
/// (`topology::locally_exterior_faces`, the rule empty-space skipping uses for the faces
/// between visible and transparent tets): the same set of (global tet, face, vertices).
#[test]
fn part_boundaries_are_the_locally_exterior_faces_of_their_tets() {
    let (mesh, topology) = forebody();
    let parts = partition(&mesh, &topology, 4, Partitioner::Metis, None).expect("parts");
    for sub in split(&mesh, &topology, &parts) {
        let key = |tet: u32, face: u8, v: [u32; 3]| (tet, face, v);
        let mut own: Vec<_> = sub
            .topology
            .exterior_faces
            .iter()
            .map(|f| {
                let tet = sub.global_tet[f.tet as usize];
                key(
                    tet,
                    f.face,
                    f.vertices.map(|v| sub.global_point[v as usize]),
                )
            })
            .collect();
        let part = sub.part;
        let mut rule: Vec<_> =
            tetcast::topology::locally_exterior_faces(&mesh.tets, &topology.neighbors, |t| {
                parts.part_of[t as usize] == part
            })
            .into_iter()
            .map(|f| key(f.tet, f.face, f.vertices))
            .collect();
        own.sort();
        rule.sort();
        assert_eq!(own, rule, "part {part}");
    }
}
