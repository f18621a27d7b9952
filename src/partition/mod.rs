//! Partitioning a tet mesh into P parts for distributed rendering (Ma 1996, §3.1): each
//! tet gets a part id, by METIS k-way on the tet dual graph (tets joined across shared
//! faces) or by recursive coordinate bisection of the tet centroids, and
//! [`PartitionStats`] measures the result the way the paper's Figure 5 does (elements,
//! volume and boundary faces per part).
//!
//! Both methods balance element counts (or the optional per-tet weights), are
//! deterministic (METIS runs with a fixed seed, RCB breaks ties by tet index) and never
//! leave a part empty.

pub mod graph;
mod metis;
pub mod pieces;
pub mod plot;
mod rcb;
pub mod stats;
pub mod subdomain;

pub use graph::DualGraph;
pub use stats::PartitionStats;

use crate::mesh::TetMesh;
use crate::topology::Topology;
use std::fmt;
use std::str::FromStr;

/// How to partition.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Partitioner {
    /// METIS k-way on the tet dual graph: few cut faces, counts within METIS's default
    /// 3 % imbalance tolerance.
    Metis,
    /// Recursive coordinate bisection of the tet centroids: box-like parts, counts
    /// within one of equal.
    Rcb,
}

impl Partitioner {
    pub const ALL: [Partitioner; 2] = [Partitioner::Metis, Partitioner::Rcb];

    pub fn name(self) -> &'static str {
        match self {
            Partitioner::Metis => "metis",
            Partitioner::Rcb => "rcb",
        }
    }
}

impl fmt::Display for Partitioner {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Partitioner {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Partitioner::ALL
            .into_iter()
            .find(|p| p.name().eq_ignore_ascii_case(s.trim()))
            .ok_or_else(|| format!("unknown partitioner \"{s}\" (expected metis or rcb)"))
    }
}

/// A part id for every tet of a mesh.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Partition {
    pub parts: usize,
    /// Part of each tet, in `0..parts`; every part holds at least one tet.
    pub part_of: Vec<u32>,
}

impl Partition {
    /// Tets in each part.
    pub fn counts(&self) -> Vec<usize> {
        let mut counts = vec![0; self.parts];
        for &p in &self.part_of {
            counts[p as usize] += 1;
        }
        counts
    }
}

/// Why a mesh could not be partitioned.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum PartitionError {
    #[error("the number of parts must be at least 1")]
    ZeroParts,
    #[error(
        "{parts} parts asked for, but the mesh has only {tets} tets (at most one part per tet)"
    )]
    TooManyParts { parts: usize, tets: usize },
    #[error("the topology has {topology} tets, the mesh {mesh}: they do not belong together")]
    TopologyMismatch { mesh: usize, topology: usize },
    #[error("{found} weights given for {tets} tets")]
    WeightCount { found: usize, tets: usize },
    #[error("tet {tet} has weight {weight}; weights must be at least 1")]
    BadWeight { tet: usize, weight: i32 },
    #[error(
        "the weights add up to more than {}, which METIS cannot index",
        i32::MAX
    )]
    WeightsTooLarge,
    #[error("the dual graph has {edges} edge ends, more than METIS's 32-bit indices hold")]
    GraphTooLarge { edges: usize },
    #[error("METIS failed: {0}")]
    Metis(String),
}

/// Splits the tets of `mesh` into `parts` parts with `method`, balancing element counts
/// (or `weights`, one per tet, each at least 1). `parts` = 1 puts every tet in part 0.
pub fn partition(
    mesh: &TetMesh,
    topology: &Topology,
    parts: usize,
    method: Partitioner,
    weights: Option<&[i32]>,
) -> Result<Partition, PartitionError> {
    let tets = mesh.tets.len();
    if parts == 0 {
        return Err(PartitionError::ZeroParts);
    }
    if parts > tets {
        return Err(PartitionError::TooManyParts { parts, tets });
    }
    if topology.neighbors.len() != tets {
        return Err(PartitionError::TopologyMismatch {
            mesh: tets,
            topology: topology.neighbors.len(),
        });
    }
    if let Some(w) = weights {
        check_weights(w, tets)?;
    }
    if parts == 1 {
        return Ok(Partition {
            parts,
            part_of: vec![0; tets],
        });
    }
    let mut part_of = match method {
        Partitioner::Metis => metis::partition(topology, parts, weights)?,
        Partitioner::Rcb => rcb::partition(mesh, parts, weights),
    };
    fill_empty_parts(&mut part_of, parts, topology);
    Ok(Partition { parts, part_of })
}

fn check_weights(weights: &[i32], tets: usize) -> Result<(), PartitionError> {
    if weights.len() != tets {
        return Err(PartitionError::WeightCount {
            found: weights.len(),
            tets,
        });
    }
    if let Some((tet, &weight)) = weights.iter().enumerate().find(|(_, &w)| w < 1) {
        return Err(PartitionError::BadWeight { tet, weight });
    }
    let total: i64 = weights.iter().map(|&w| i64::from(w)).sum();
    if total > i64::from(i32::MAX) {
        return Err(PartitionError::WeightsTooLarge);
    }
    Ok(())
}

/// Gives every empty part one tet, taken from the largest part: the tet of that part
/// with the fewest neighbours in it (lowest index on ties), so the donor stays as whole
/// as it can. METIS may leave parts empty when P comes near the number of tets; RCB
/// never does, so for it this is a no-op.
fn fill_empty_parts(part_of: &mut [u32], parts: usize, topology: &Topology) {
    let mut counts = vec![0usize; parts];
    for &p in part_of.iter() {
        counts[p as usize] += 1;
    }
    for empty in 0..parts {
        if counts[empty] > 0 {
            continue;
        }
        // Lowest part id among the largest, so the choice is deterministic.
        let donor = (0..parts)
            .max_by_key(|&p| (counts[p], std::cmp::Reverse(p)))
            .expect("parts > 0");
        let same_part_neighbours = |t: usize| {
            (0..4)
                .filter_map(|f| topology.neighbor(t, f))
                .filter(|&(u, _)| part_of[u as usize] == donor as u32)
                .count()
        };
        let tet = (0..part_of.len())
            .filter(|&t| part_of[t] == donor as u32)
            .min_by_key(|&t| (same_part_neighbours(t), t))
            .expect("the largest part is not empty when parts <= tets");
        part_of[tet] = empty as u32;
        counts[donor] -= 1;
        counts[empty] += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::generate::{generate, GridParams, MeshKind};

    #[test]
    fn names_parse_both_ways() {
        for p in Partitioner::ALL {
            assert_eq!(p.name().parse::<Partitioner>(), Ok(p));
        }
        assert_eq!("METIS".parse::<Partitioner>(), Ok(Partitioner::Metis));
        let e = "scotch".parse::<Partitioner>().unwrap_err();
        assert!(e.contains("scotch") && e.contains("rcb"), "{e}");
    }

    #[test]
    fn empty_parts_are_filled_from_the_largest() {
        let mesh = generate(&GridParams::new(MeshKind::Kuhn, [1, 1, 1])).unwrap();
        let topology = Topology::build(&mesh);
        let mut part_of = vec![0u32; 6];
        fill_empty_parts(&mut part_of, 3, &topology);
        let mut counts = [0; 3];
        for &p in &part_of {
            counts[p as usize] += 1;
        }
        assert_eq!(counts, [4, 1, 1]);
        let mut again = vec![0u32; 6];
        fill_empty_parts(&mut again, 3, &topology);
        assert_eq!(part_of, again);
    }

    #[test]
    fn weights_are_checked() {
        assert!(matches!(
            check_weights(&[1, 2], 3),
            Err(PartitionError::WeightCount { found: 2, tets: 3 })
        ));
        assert!(matches!(
            check_weights(&[1, 0, 2], 3),
            Err(PartitionError::BadWeight { tet: 1, weight: 0 })
        ));
        assert_eq!(
            check_weights(&[i32::MAX, 1], 2),
            Err(PartitionError::WeightsTooLarge)
        );
        assert_eq!(check_weights(&[1, 5, 2], 3), Ok(()));
    }
}
