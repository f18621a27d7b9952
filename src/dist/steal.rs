//! Dynamic balancing's in-frame steal across MPI ranks: rank 0 keeps the frame's pool
//! (src/balance/pool.rs) and every rank asks it for its next task when the last is cast,
//! with the steps that task measured. Rank 0 answers between its own tasks and, while
//! its device marches, every [`crate::gpu::renderer::IDLE_SLICE`] (its casts are
//! streamed for that, src/gpu/renderer/segments.rs). A thief steals only parts it holds,
//! so that nobody waits on a part's home rank in the middle of a frame.
//!
//! Why a pool on one rank and not requests between peers: a task is a few bytes and a
//! request one round trip (microseconds on a cluster's network, measured α here
//! 0.2–0.6 µs), against tasks of milliseconds; one keeper makes the schedule the one the
//! in-process pool plays, with no distributed termination to detect. It would become
//! the bottleneck only when requests arrive faster than it answers them, thousands of
//! ranks per task time (the simulation's `Pool` at P = 256: tens of µs a request).

use crate::balance::dynamic::Task;
use crate::balance::pool::Pool;
use mpi::point_to_point::{Destination, MatchedReceiveVec, Source};
use mpi::topology::{Communicator, SimpleCommunicator};
use mpi::Tag;

/// A rank's request: whether it cast a task, and that task's steps.
const ASK: Tag = 7301;
/// The keeper's answer: part, first band, end band, or [`NO_TASK`].
const GIVE: Tag = 7302;
const NO_TASK: u64 = u64::MAX;
/// The keeper's rank.
const KEEPER: i32 = 0;
/// How long a rank waiting for its answer sleeps between probes.
const WAIT_SLICE: std::time::Duration = std::time::Duration::from_micros(50);

/// One rank's end of the frame's pool.
pub struct PoolLink<'w> {
    world: &'w SimpleCommunicator,
    /// Rank 0's: the pool, and the ranks not yet told the frame is done.
    keeper: Option<(Pool, usize)>,
}

impl<'w> PoolLink<'w> {
    /// Collective in effect: rank 0 passes the frame's pool (the same deal every rank
    /// computed), the others `None`.
    pub fn new(world: &'w SimpleCommunicator, pool: Option<Pool>) -> Self {
        let me = world.rank();
        assert_eq!(pool.is_some(), me == KEEPER, "rank 0 keeps the pool");
        let others = world.size() as usize - 1;
        Self {
            world,
            keeper: pool.map(|p| (p, others)),
        }
    }

    /// This rank's next task, after its last one measured `last_steps` (`None` before
    /// the first); `None` when the frame has no more for it.
    pub fn next(&mut self, last_steps: Option<u64>) -> Option<Task> {
        let me = self.world.rank() as usize;
        if self.keeper.is_some() {
            self.serve();
            let (pool, _) = self.keeper.as_mut().expect("checked");
            return pool.next_for(me, last_steps);
        }
        let ask = [u64::from(last_steps.is_some()), last_steps.unwrap_or(0)];
        let keeper = self.world.process_at_rank(KEEPER);
        keeper.send_with_tag(&ask[..], ASK);
        let (give, _) = wait_for(&keeper, GIVE);
        (give[0] != NO_TASK).then(|| Task {
            rank: me,
            part: give[0] as usize,
            bands: give[1] as usize..give[2] as usize,
        })
    }

    /// Rank 0: answers every request that has arrived (call it often while casting);
    /// elsewhere nothing.
    pub fn serve(&mut self) {
        while self.keeper.is_some() {
            let Some(probed) = self
                .world
                .any_process()
                .immediate_matched_probe_with_tag(ASK)
            else {
                return;
            };
            let (ask, status) = probed.matched_receive_vec::<u64>();
            self.answer(status.source_rank(), &ask);
        }
    }

    /// Ends the frame: rank 0 answers until every rank has been told it is done and
    /// returns the pool (with the tasks as cast and the steals); elsewhere `None`.
    pub fn finish(mut self) -> Option<Pool> {
        while let Some((_, left)) = &self.keeper {
            if *left == 0 {
                break;
            }
            let (ask, status) = wait_for(&self.world.any_process(), ASK);
            self.answer(status.source_rank(), &ask);
        }
        self.keeper.take().map(|(pool, _)| pool)
    }

    fn answer(&mut self, rank: i32, ask: &[u64]) {
        let (pool, left) = self.keeper.as_mut().expect("rank 0 answers");
        let last = (ask.first() == Some(&1)).then(|| ask.get(1).copied().unwrap_or(0));
        let give = match pool.next_for(rank as usize, last) {
            Some(t) => [t.part as u64, t.bands.start as u64, t.bands.end as u64],
            None => {
                *left -= 1;
                [NO_TASK, 0, 0]
            }
        };
        self.world
            .process_at_rank(rank)
            .send_with_tag(&give[..], GIVE);
    }
}

/// The next message tagged `tag` from `source`, waited for by probing and sleeping
/// rather than in a blocking receive: MPICH's spins, and on a node whose ranks share
/// cores (this machine) the spin takes a core from a rank that is casting.
fn wait_for<S: Source>(source: &S, tag: Tag) -> (Vec<u64>, mpi::point_to_point::Status) {
    loop {
        if let Some(probed) = source.immediate_matched_probe_with_tag(tag) {
            return probed.matched_receive_vec::<u64>();
        }
        std::thread::sleep(WAIT_SLICE);
    }
}
