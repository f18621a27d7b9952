//! Per-part view-independent preprocessing (Ma 1996, §3.2 applied to each subvolume of
//! §3.1): [`split`] cuts a partitioned mesh into one self-contained [`Subdomain`] per
//! part, with its own points, tets, fields and [`Topology`], and marks each of its
//! exterior faces as on the whole mesh's boundary or as a cut towards another part.
//!
//! Conventions that let the parts be rendered separately and composited:
//! - Local tets are the part's tets in ascending global order, local points the points
//!   they use in ascending global order; `global_tet` and `global_point` map back.
//! - Points keep their exact f64 coordinates and tets their vertex order, so every part
//!   shares one world origin, orientation and local face numbering with the whole mesh.
//! - Across a cut face the sub-topology has [`NO_NEIGHBOR`](crate::topology::NO_NEIGHBOR):
//!   for a part's march the other part is outside, and the ray leaves through that face
//!   like through any exterior face.

use super::Partition;
use crate::mesh::{Field, MeshReport, TetMesh};
use crate::topology::{Topology, NO_NEIGHBOR};
use rayon::prelude::*;

/// What lies beyond an exterior face of a subdomain.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum BoundaryKind {
    /// Nothing: the face is on the whole mesh's boundary.
    Exterior,
    /// An interior face of the whole mesh whose other tet lies in part `neighbor_part`.
    Cut { neighbor_part: u32 },
}

/// One part of a partitioned mesh as a mesh of its own.
#[derive(Debug, Clone, PartialEq)]
pub struct Subdomain {
    pub part: u32,
    /// The part's tets over the points they use; fields restricted to those points.
    pub mesh: TetMesh,
    /// Local tet → global tet, ascending.
    pub global_tet: Vec<u32>,
    /// Local point → global point, ascending.
    pub global_point: Vec<u32>,
    /// Built on `mesh` alone: cut faces are exterior faces here.
    pub topology: Topology,
    /// One per `topology.exterior_faces` entry, in the same order.
    pub face_kind: Vec<BoundaryKind>,
}

impl Subdomain {
    /// Exterior faces of this part that are cuts, with the part across each.
    pub fn cut_faces(&self) -> impl Iterator<Item = (usize, u32)> + '_ {
        self.face_kind
            .iter()
            .enumerate()
            .filter_map(|(i, kind)| match *kind {
                BoundaryKind::Cut { neighbor_part } => Some((i, neighbor_part)),
                BoundaryKind::Exterior => None,
            })
    }
}

/// Splits `mesh` into one [`Subdomain`] per part of `partition`, in part order. The
/// result depends only on the inputs; parts are built in parallel.
///
/// A locally exterior face is either globally exterior ([`BoundaryKind::Exterior`]) or a
/// cut ([`BoundaryKind::Cut`]), found from the global neighbour across it. For a mesh
/// with non-manifold faces (see [`crate::topology::NonManifoldFace`]) a part holding
/// two extra sharers of such a face may pair them with each other where the whole mesh
/// paired one of them across parts; a sound mesh has no such faces.
///
/// # Panics
/// If `topology` or `partition` does not belong to `mesh` (tet counts differ, or a part
/// id is out of range), or a part is empty.
pub fn split(mesh: &TetMesh, topology: &Topology, partition: &Partition) -> Vec<Subdomain> {
    let tets = mesh.tets.len();
    assert_eq!(
        topology.neighbors.len(),
        tets,
        "split: topology of another mesh"
    );
    assert_eq!(
        partition.part_of.len(),
        tets,
        "split: partition of another mesh"
    );
    let mut tets_of_part: Vec<Vec<u32>> = vec![Vec::new(); partition.parts];
    for (t, &p) in partition.part_of.iter().enumerate() {
        assert!(
            (p as usize) < partition.parts,
            "split: tet {t} in part {p} of {}",
            partition.parts
        );
        tets_of_part[p as usize].push(t as u32);
    }
    tets_of_part
        .into_par_iter()
        .enumerate()
        .map(|(part, global_tet)| {
            assert!(!global_tet.is_empty(), "split: part {part} is empty");
            build_subdomain(mesh, topology, partition, part as u32, global_tet)
        })
        .collect()
}

fn build_subdomain(
    mesh: &TetMesh,
    topology: &Topology,
    partition: &Partition,
    part: u32,
    global_tet: Vec<u32>,
) -> Subdomain {
    let mut global_point: Vec<u32> = global_tet
        .iter()
        .flat_map(|&t| mesh.tets[t as usize])
        .collect();
    global_point.sort_unstable();
    global_point.dedup();
    let local_point = |v: u32| -> u32 {
        global_point
            .binary_search(&v)
            .expect("every vertex of the part's tets is in its point list") as u32
    };
    let tets: Vec<[u32; 4]> = global_tet
        .iter()
        .map(|&t| mesh.tets[t as usize].map(local_point))
        .collect();
    let points = global_point
        .iter()
        .map(|&v| mesh.points[v as usize])
        .collect();
    let fields = mesh
        .fields
        .iter()
        .map(|f| Field {
            name: f.name.clone(),
            values: global_point.iter().map(|&v| f.values[v as usize]).collect(),
            source: f.source,
            kind: f.kind.clone(),
            array: f.array.clone(),
        })
        .collect();
    let report = MeshReport {
        notes: vec![format!(
            "part {part} of {}: {} of {} tets, {} of {} points",
            partition.parts,
            global_tet.len(),
            mesh.tets.len(),
            global_point.len(),
            mesh.points.len()
        )],
        ..MeshReport::default()
    };
    let sub_mesh = TetMesh {
        points,
        tets,
        fields,
        report,
    };
    let sub_topology = Topology::build(&sub_mesh);
    let face_kind = sub_topology
        .exterior_faces
        .iter()
        .map(|face| {
            let across =
                topology.neighbors[global_tet[face.tet as usize] as usize][face.face as usize];
            if across == NO_NEIGHBOR {
                return BoundaryKind::Exterior;
            }
            let neighbor_part = partition.part_of[across as usize];
            // A face shared within the part is paired in the sub-topology as in the
            // whole one (same sharers, same order), so it is never exterior here.
            debug_assert_ne!(neighbor_part, part, "a same-part face left exterior");
            BoundaryKind::Cut { neighbor_part }
        })
        .collect();
    Subdomain {
        part,
        mesh: sub_mesh,
        global_tet,
        global_point,
        topology: sub_topology,
        face_kind,
    }
}
