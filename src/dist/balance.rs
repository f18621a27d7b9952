//! `--balance dynamic` across MPI ranks (src/balance/dynamic.rs): one part per rank,
//! part k at home on rank k. After each frame the ranks sum, by all-reduce, the steps
//! each part's bands measured ([`summed_band_steps`]); every rank then deals the next
//! frame's bands from the same sums, so all agree on the tasks without a broadcast. A
//! rank dealt bands of a part it does not hold gets the part from its home rank
//! ([`fetch_parts`]) and keeps it. The first frame's deal comes from a pilot frame of
//! each home part at 1/8 of the size.
//!
//! Not yet here: the in-frame steal of the in-process pool (a rank that runs out takes
//! from another's queue), so the realised imbalance under MPI is the deal's alone.

use super::render::LocalPart;
use crate::balance::dynamic::{Holdings, Moved, Task};
use crate::gpu::march::{BandSteps, STEP_BANDS};
use mpi::collective::SystemOperation;
use mpi::topology::SimpleCommunicator;
use mpi::traits::*;

/// Each part's band steps summed over every rank's tasks (`mine[k]`: this rank's steps
/// of part k, zero for a part it did not cast).
pub fn summed_band_steps(world: &SimpleCommunicator, mine: &[BandSteps]) -> Vec<BandSteps> {
    let flat: Vec<u64> = mine
        .iter()
        .flat_map(|b| b.0.iter().map(|&v| v as u64))
        .collect();
    let mut all = vec![0u64; flat.len()];
    world.all_reduce_into(&flat[..], &mut all[..], SystemOperation::sum());
    all.chunks_exact(STEP_BANDS)
        .map(|c| {
            let mut b = BandSteps::default();
            for (to, &v) in b.0.iter_mut().zip(c) {
                *to = v.min(u32::MAX as u64) as u32;
            }
            b
        })
        .collect()
}

/// A part as it travels: x, y, z per point, 4 ids per tet, the field per point.
pub struct PartData {
    pub coords: Vec<f64>,
    pub tets: Vec<u32>,
    pub field: Vec<f64>,
}

impl PartData {
    pub fn of(local: &LocalPart) -> Self {
        Self {
            coords: local
                .mesh
                .points
                .iter()
                .flat_map(|p| p.to_array())
                .collect(),
            tets: local.mesh.tets.iter().flatten().copied().collect(),
            field: local.field.clone(),
        }
    }

    /// Bytes on the wire.
    pub fn bytes(&self) -> u64 {
        (self.coords.len() * 8 + self.tets.len() * 4 + self.field.len() * 8) as u64
    }
}

/// Gives every rank the parts `tasks` deal it and `holdings` says it lacks: each home
/// rank sends its part (`own`) to each rank that needs it, in one order all ranks follow
/// (so blocking sends cannot deadlock). Updates `holdings` on every rank alike and
/// returns the parts this rank received, with what the whole exchange moved.
pub fn fetch_parts(
    world: &SimpleCommunicator,
    tasks: &[Task],
    holdings: &mut Holdings,
    own: &PartData,
    part_bytes: &[u64],
) -> (Vec<(usize, PartData)>, Moved) {
    let me = world.rank() as usize;
    let mut needs: Vec<(usize, usize)> = tasks
        .iter()
        .filter(|t| !holdings.holds(t.rank, t.part))
        .map(|t| (t.part, t.rank))
        .collect();
    needs.sort_unstable();
    needs.dedup();
    let moved = holdings.fetch(tasks, part_bytes);
    let mut received = Vec::new();
    for (part, to) in needs {
        // Part k's home is rank k (one part per rank).
        if part == me {
            let peer = world.process_at_rank(to as i32);
            peer.send(&own.coords[..]);
            peer.send(&own.tets[..]);
            peer.send(&own.field[..]);
        } else if to == me {
            let peer = world.process_at_rank(part as i32);
            let (coords, _) = peer.receive_vec::<f64>();
            let (tets, _) = peer.receive_vec::<u32>();
            let (field, _) = peer.receive_vec::<f64>();
            received.push((
                part,
                PartData {
                    coords,
                    tets,
                    field,
                },
            ));
        }
    }
    (received, moved)
}

/// Every part's bytes on the wire, from each rank's own.
pub fn all_part_bytes(world: &SimpleCommunicator, own: u64) -> Vec<u64> {
    let mut all = vec![0u64; world.size() as usize];
    world.all_gather_into(&own, &mut all[..]);
    all
}

/// A fetched part as a mesh with its field (what a part renderer is built from).
pub fn mesh_of(data: &PartData, field_name: &str) -> (crate::mesh::TetMesh, Vec<f64>) {
    let field = crate::mesh::Field {
        name: field_name.to_string(),
        values: data.field.clone(),
        source: crate::mesh::FieldSource::Point,
        kind: crate::mesh::FieldKind::Scalar,
        array: field_name.to_string(),
    };
    (
        super::mesh_from_flat(&data.coords, &data.tets, vec![field]),
        data.field.clone(),
    )
}
