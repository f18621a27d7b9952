//! METIS k-way partitioning of the tet dual graph (the `metis` crate, METIS 5 built from
//! its vendored sources).

use super::{DualGraph, PartitionError};
use crate::topology::Topology;
use ::metis::option::{Seed, UFactor};
use ::metis::{Graph, Idx};
use std::sync::Mutex;

/// The seed METIS's random number generator starts from: a fixed one makes results
/// reproducible run to run.
pub const METIS_SEED: Idx = 1;

/// METIS's imbalance tolerance in thousandths (its k-way default, stated so it cannot
/// drift): the heaviest part may weigh up to 1.03 × the mean.
pub const METIS_UFACTOR: Idx = 30;

/// GKlib keeps its random number state in a plain `static` (random.c), so two METIS
/// calls at once on different threads would race on it and lose reproducibility.
static METIS_LOCK: Mutex<()> = Mutex::new(());

/// Part of each tet, from METIS k-way with unit (or the given) vertex weights.
/// `parts` ≥ 2 and ≤ tets, and `weights` checked, by the caller.
pub fn partition(
    topology: &Topology,
    parts: usize,
    weights: Option<&[i32]>,
) -> Result<Vec<u32>, PartitionError> {
    let graph = DualGraph::build(topology);
    let too_large = || PartitionError::GraphTooLarge {
        edges: graph.adjncy.len(),
    };
    if Idx::try_from(graph.adjncy.len()).is_err() {
        return Err(too_large());
    }
    let xadj: Vec<Idx> = graph.xadj.iter().map(|&x| x as Idx).collect();
    let adjncy: Vec<Idx> = graph.adjncy.iter().map(|&u| u as Idx).collect();
    let nparts = Idx::try_from(parts).map_err(|_| too_large())?;
    let mut part: Vec<Idx> = vec![0; graph.vertices()];
    let mut metis_graph = Graph::new(1, nparts, &xadj, &adjncy)
        .map_err(|e| PartitionError::Metis(e.to_string()))?
        .set_option(Seed(METIS_SEED))
        .set_option(UFactor(METIS_UFACTOR));
    if let Some(w) = weights {
        metis_graph = metis_graph.set_vwgt(w);
    }
    {
        // A poisoned lock only means another call panicked; METIS's state is reseeded.
        let _guard = METIS_LOCK.lock().unwrap_or_else(|e| e.into_inner());
        metis_graph
            .part_kway(&mut part)
            .map_err(|e| PartitionError::Metis(e.to_string()))?;
    }
    part.iter()
        .map(|&p| {
            u32::try_from(p)
                .ok()
                .filter(|&p| (p as usize) < parts)
                .ok_or_else(|| PartitionError::Metis(format!("part id {p} out of range")))
        })
        .collect()
}
