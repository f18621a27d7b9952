//! A camera sequence played: each frame traced once, every partition's counters taken
//! from the trace, and every deal (a balance and a casting at a rank count) played on
//! them frame after frame, each with its own dealer state (dynamic's history, the
//! parts its ranks hold).

use super::deal::{Casting, DealPlay, FrameWork};
use super::trace::{FrameTrace, TraceScene};
use super::work::{PartShape, PartWork};
use crate::balance::{pilot_size, Balance};
use crate::cache::{cached_partition, Cache};
use crate::camera::Camera;
use crate::composite::ownership::Ownership;
use crate::mesh::TetMesh;
use crate::partition::{partition, PartitionError, Partitioner};
use crate::topology::Topology;
use crate::transfer::TransferFunction;
use rayon::prelude::*;
use std::collections::BTreeMap;

/// A deal the simulation plays: how parts are dealt, and how dynamic's tasks are cast.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Deal {
    pub balance: Balance,
    pub casting: Casting,
}

impl Deal {
    /// `none`, `static:N`, `dynamic` (the pool) or `dynamic-dealt` (cast as dealt).
    pub fn name(&self) -> String {
        match (self.balance, self.casting) {
            (Balance::Dynamic, Casting::AsDealt) => "dynamic-dealt".into(),
            (b, _) => b.to_string(),
        }
    }
}

impl std::str::FromStr for Deal {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        if s == "dynamic-dealt" {
            return Ok(Deal {
                balance: Balance::Dynamic,
                casting: Casting::AsDealt,
            });
        }
        Ok(Deal {
            balance: s.parse()?,
            casting: Casting::Pool,
        })
    }
}

/// A deal at one rank count.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PlaySpec {
    pub deal: Deal,
    pub ranks: usize,
}

impl PlaySpec {
    /// The parts it deals (P · N for `static:N`).
    pub fn parts(&self) -> usize {
        self.ranks * self.deal.balance.parts_per_rank()
    }
}

/// A mesh's plays, each with its frames in sequence order.
pub struct MeshPlays {
    pub mesh: String,
    pub plays: Vec<(PlaySpec, Vec<FrameWork>)>,
}

impl MeshPlays {
    /// The frames `spec` played, if it was played.
    pub fn find(&self, spec: PlaySpec) -> Option<&[FrameWork]> {
        self.plays
            .iter()
            .find(|(s, _)| *s == spec)
            .map(|(_, frames)| frames.as_slice())
    }
}

/// The mesh a sequence is played on.
pub struct SimMesh {
    pub name: String,
    pub mesh: TetMesh,
    pub topology: Topology,
    pub field: Vec<f64>,
}

/// Traces `cameras` at `size`² on `sim` under `tf` (skipping on, as the renderer's
/// default) and plays every spec on each frame. METIS partitions come from `cache`
/// when it holds them. `progress` hears of each partition set and frame.
pub fn play_sequence(
    sim: &SimMesh,
    tf: &TransferFunction,
    cameras: &[Camera],
    size: u32,
    specs: &[PlaySpec],
    cache: Option<&Cache>,
    progress: &dyn Fn(String),
) -> Result<MeshPlays, PartitionError> {
    let scene = TraceScene::new(&sim.mesh, &sim.topology, &sim.field, tf, true);
    // Every partition the specs need, by part count, with its shape.
    let mut partitions: BTreeMap<usize, (Vec<u32>, PartShape)> = BTreeMap::new();
    for spec in specs {
        let k = spec.parts();
        if partitions.contains_key(&k) {
            continue;
        }
        let (p, _) = cached_partition(cache, &sim.mesh, k, Partitioner::Metis, || {
            partition(&sim.mesh, &sim.topology, k, Partitioner::Metis, None)
        })?;
        let shape = PartShape::of(&sim.mesh.tets, &sim.topology, &p.part_of, k);
        partitions.insert(k, (p.part_of, shape));
    }
    progress(format!("{}: {} partitions", sim.name, partitions.len()));
    let mut plays: Vec<(PlaySpec, DealPlay, Vec<FrameWork>)> = specs
        .iter()
        .map(|&s| {
            let (balance, casting) = (s.deal.balance, s.deal.casting);
            let play = DealPlay::new(balance, casting, s.parts(), s.ranks, Ownership::Interleaved);
            (s, play, Vec::new())
        })
        .collect();
    let (pw, ph) = pilot_size(size, size);
    for (f, camera) in cameras.iter().enumerate() {
        let trace = scene.trace(camera, size, size);
        let pilot_trace: Option<FrameTrace> = plays
            .iter()
            .any(|(_, play, _)| play.needs_pilot())
            .then(|| scene.trace(camera, pw, ph));
        let works: BTreeMap<usize, (PartWork, Option<PartWork>)> = partitions
            .par_iter()
            .map(|(&k, (part_of, _))| {
                let pilot = pilot_trace.as_ref().map(|t| PartWork::of(t, part_of, k));
                (k, (PartWork::of(&trace, part_of, k), pilot))
            })
            .collect();
        plays.par_iter_mut().for_each(|(_, play, frames)| {
            let k = play.parts();
            let (work, pilot) = &works[&k];
            let pilot = pilot.as_ref().filter(|_| play.needs_pilot());
            frames.push(play.frame(work, pilot, &partitions[&k].1));
        });
        progress(format!(
            "{} frame {f}: {:.1} M steps",
            sim.name,
            trace.steps() as f64 / 1e6
        ));
    }
    Ok(MeshPlays {
        mesh: sim.name.clone(),
        plays: plays
            .into_iter()
            .map(|(s, _, frames)| (s, frames))
            .collect(),
    })
}
