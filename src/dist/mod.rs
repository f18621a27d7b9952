//! Distribution over MPI ranks, behind the `mpi` feature: the distributed frame
//! (`render`: scatter of the parts, segment delivery, compositing by owner, the image
//! gathered on rank 0), delivery that overlaps casting (`stream`), what ranks that read
//! their own pieces agree on (`pieces`), dynamic balancing's deal and part fetches
//! (`balance`) and its in-frame steal (`steal`), and, for the MPI self-check, a
//! broadcast of a whole mesh.

pub mod balance;
pub mod pieces;
pub mod pingpong;
pub mod render;
pub mod steal;
pub mod stream;

use crate::mesh::{Field, FieldKind, FieldSource, TetMesh};
use glam::DVec3;
use mpi::topology::{Process, SimpleCommunicator};
use mpi::traits::*;

/// Sends `mesh` (present on `root` only) to every rank of `world`; each rank gets an
/// identical copy of the points, tets and fields. The load report stays on the root.
pub fn broadcast_mesh(world: &SimpleCommunicator, root: i32, mesh: Option<TetMesh>) -> TetMesh {
    let root_process = world.process_at_rank(root);
    let is_root = world.rank() == root;
    let mesh = mesh.filter(|_| is_root);

    // Sizes first, so every rank can allocate its buffers.
    let mut sizes: [u64; 3] = match &mesh {
        Some(m) => [
            m.points.len() as u64,
            m.tets.len() as u64,
            m.fields.len() as u64,
        ],
        None => [0; 3],
    };
    root_process.broadcast_into(&mut sizes[..]);
    let [n_points, n_tets, n_fields] = sizes.map(|s| s as usize);

    let mut coords: Vec<f64> = match &mesh {
        Some(m) => m.points.iter().flat_map(|p| p.to_array()).collect(),
        None => vec![0.0; n_points * 3],
    };
    root_process.broadcast_into(&mut coords[..]);
    let mut tets: Vec<u32> = match &mesh {
        Some(m) => m.tets.iter().flatten().copied().collect(),
        None => vec![0; n_tets * 4],
    };
    root_process.broadcast_into(&mut tets[..]);

    let mut fields = Vec::with_capacity(n_fields);
    for i in 0..n_fields {
        let field = mesh.as_ref().map(|m| &m.fields[i]);
        let name = broadcast_string(&root_process, field.map(|f| f.name.as_str()));
        let array = broadcast_string(&root_process, field.map(|f| f.array.as_str()));
        // source, kind tag, kind value
        let mut tags: [u64; 3] = field.map_or([0; 3], encode_field_tags);
        root_process.broadcast_into(&mut tags[..]);
        let mut values = field.map_or_else(|| vec![0.0; n_points], |f| f.values.clone());
        root_process.broadcast_into(&mut values[..]);
        let (source, kind) = decode_field_tags(tags);
        fields.push(Field {
            name,
            values,
            source,
            kind,
            array,
        });
    }
    TetMesh {
        report: mesh.map(|m| m.report).unwrap_or_default(),
        ..mesh_from_flat(&coords, &tets, fields)
    }
}

/// A mesh from the flat arrays that travel over MPI: x, y, z per point and 4 ids per tet.
pub(crate) fn mesh_from_flat(coords: &[f64], tets: &[u32], fields: Vec<Field>) -> TetMesh {
    TetMesh {
        points: coords
            .chunks_exact(3)
            .map(|c| DVec3::new(c[0], c[1], c[2]))
            .collect(),
        tets: tets
            .chunks_exact(4)
            .map(|c| [c[0], c[1], c[2], c[3]])
            .collect(),
        fields,
        report: Default::default(),
    }
}

fn broadcast_string(root: &Process<'_>, s: Option<&str>) -> String {
    let mut len = s.map_or(0, |s| s.len() as u64);
    root.broadcast_into(&mut len);
    let mut bytes = s.map_or_else(|| vec![0u8; len as usize], |s| s.as_bytes().to_vec());
    root.broadcast_into(&mut bytes[..]);
    String::from_utf8_lossy(&bytes).into_owned()
}

fn encode_field_tags(f: &Field) -> [u64; 3] {
    let source = match f.source {
        FieldSource::Point => 0,
        FieldSource::CellAveraged => 1,
    };
    let (kind, value) = match f.kind {
        FieldKind::Scalar => (0, 0),
        FieldKind::Magnitude { components } => (1, components as u64),
        FieldKind::Component { index } => (2, index as u64),
    };
    [source, kind, value]
}

fn decode_field_tags([source, kind, value]: [u64; 3]) -> (FieldSource, FieldKind) {
    let source = if source == 1 {
        FieldSource::CellAveraged
    } else {
        FieldSource::Point
    };
    let kind = match kind {
        1 => FieldKind::Magnitude {
            components: value as usize,
        },
        2 => FieldKind::Component {
            index: value as usize,
        },
        _ => FieldKind::Scalar,
    };
    (source, kind)
}
