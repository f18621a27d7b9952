//! The in-frame work-stealing pool of dynamic balancing (src/balance/dynamic.rs deals
//! the shares it starts from). In one process the pool plays every virtual rank in turn
//! ([`Pool::next`]); across MPI ranks rank 0 keeps it and answers each rank's request
//! for its next task ([`Pool::next_for`], src/dist/steal.rs), and a thief steals only
//! parts it already holds ([`Pool::steal_held_only`]), so that no part is fetched in the
//! middle of a frame.

use super::dynamic::{Holdings, Task};
use crate::gpu::march::STEP_BANDS;
use std::collections::{BTreeSet, VecDeque};
use std::ops::Range;

/// Where a rank's share is cut into tasks, as fractions of its predicted cost: quarters,
/// then halving pieces (as guided self-scheduling), so that the last tasks, which a
/// thief steals, are small, while a prediction a few times off still leaves pieces to
/// steal.
const PIECE_CUTS: [f64; 5] = [0.25, 0.5, 0.75, 0.875, 0.9375];

/// The most bands one piece of a share holds (a quarter of the image's rows).
const MAX_PIECE_BANDS: usize = STEP_BANDS / 4;
/// A thief prefers a part whose lists it built this frame from a victim expected to
/// finish at least this fraction as late as the latest one. Forebody 256², P = 32, orbit
/// and zoom: always the latest victim, 3.7 % imbalance and ×12.4 of P = 1's faces
/// tested; 0.95: 3.8 %, ×8.5; 0.85: 3.7 %, ×7.9; 0.7: 4.0 %, ×7.7.
const WARM_STEAL_FINISH: f64 = 0.85;
/// A task is expected at most 1/BUDGET_SHARE of a rank's share of what remains.
const BUDGET_SHARE: f64 = 4.0;
/// The most bands of predicted nothing a task takes in a row (a sixteenth of the rows):
/// what a prediction calls empty may have come into view.
const BLIND_PIECE_BANDS: usize = STEP_BANDS / 16;

/// A frame's work-stealing pool. Each rank's queue holds its dealt share cut into
/// pieces ([`PIECE_CUTS`]); the rank that is free first (the least steps cast so far)
/// casts the front of its queue, or, once its queue is empty, steals the back half of
/// the back task of the rank expected to finish last. Expectations scale each part's
/// predicted steps by what its tasks cast so far measured against their prediction, and
/// no task taken is expected above a quarter of a rank's share of what remains: the rest
/// goes back. Steps are the clock, so the schedule is
/// the same on any machine; a rank's realised load is the steps its casts measured.
#[derive(Debug, Clone)]
pub struct Pool {
    queues: Vec<VecDeque<(Task, f64)>>,
    costs: Vec<[f64; STEP_BANDS]>,
    /// Per part, the measured and the predicted steps of its tasks cast so far, and
    /// their bands.
    measured: Vec<(f64, f64, usize)>,
    clocks: Vec<u64>,
    /// Per rank, the task it is casting (handed out, its steps not yet recorded).
    casting: Vec<Option<Task>>,
    /// The rank [`Pool::next`] handed its last task to.
    last_rank: Option<usize>,
    /// Ranks that can take nothing more this frame.
    done: Vec<bool>,
    /// Per rank, the parts it may steal (`None`: any).
    held: Option<Holdings>,
    /// Per rank, the parts it has been handed a task of this frame (its lists built).
    lists: Vec<BTreeSet<usize>>,
    /// The tasks cast, in order, each with the rank that cast it.
    pub cast: Vec<Task>,
    /// Tasks cast by a rank other than the one dealt them.
    pub stolen: usize,
}

impl Pool {
    /// The pool of `tasks` (a deal of `costs`, [`deal_bands`]) among `ranks` ranks.
    pub fn new(tasks: &[Task], costs: &[[f64; STEP_BANDS]], ranks: usize) -> Self {
        let mut queues = vec![VecDeque::new(); ranks];
        for (rank, queue) in queues.iter_mut().enumerate() {
            let share: Vec<&Task> = tasks.iter().filter(|t| t.rank == rank).collect();
            let total: f64 = share
                .iter()
                .map(|t| costs[t.part][t.bands.clone()].iter().sum::<f64>())
                .sum();
            let mut done = 0.0;
            let mut cut = 0;
            for t in share {
                let mut push = |piece: Range<usize>| {
                    let cost = costs[t.part][piece.clone()].iter().sum();
                    queue.push_back((
                        Task {
                            bands: piece,
                            ..t.clone()
                        },
                        cost,
                    ));
                };
                let mut start = t.bands.start;
                for b in t.bands.clone() {
                    done += costs[t.part][b];
                    // Close the piece once the share passes the next cut, or once it
                    // is MAX_PIECE_BANDS long (a prediction of nothing may be wrong).
                    let passed = cut < PIECE_CUTS.len() && done >= PIECE_CUTS[cut] * total;
                    if (passed || b + 1 - start >= MAX_PIECE_BANDS) && b + 1 < t.bands.end {
                        while cut < PIECE_CUTS.len() && done >= PIECE_CUTS[cut] * total {
                            cut += 1;
                        }
                        push(start..b + 1);
                        start = b + 1;
                    }
                }
                push(start..t.bands.end);
            }
        }
        Self {
            queues,
            costs: costs.to_vec(),
            measured: vec![(0.0, 0.0, 0); costs.len()],
            clocks: vec![0; ranks],
            casting: vec![None; ranks],
            last_rank: None,
            done: vec![false; ranks],
            held: None,
            lists: vec![BTreeSet::new(); ranks],
            cast: Vec::new(),
            stolen: 0,
        }
    }

    /// A thief steals only tasks of the parts `holdings` says it holds (across MPI
    /// ranks: a part fetched mid-frame would stall the thief on its home rank).
    pub fn steal_held_only(mut self, holdings: &Holdings) -> Self {
        self.held = Some(holdings.clone());
        self
    }

    /// Records the steps the task handed out last measured (`None` before the first)
    /// and hands out the next task to the rank free first (the fewest steps cast so far;
    /// ties to the lower rank), with that rank in it; `None` when no rank can take one.
    pub fn next(&mut self, last_steps: Option<u64>) -> Option<Task> {
        if let (Some(r), Some(steps)) = (self.last_rank.take(), last_steps) {
            self.record(r, steps);
        }
        loop {
            let rank = (0..self.clocks.len())
                .filter(|&r| !self.done[r])
                .min_by_key(|&r| (self.clocks[r], r))?;
            if let Some(task) = self.take(rank) {
                self.last_rank = Some(rank);
                return Some(task);
            }
        }
    }

    /// Records the steps rank `rank`'s last task measured (`None`: it had none) and
    /// hands it its next task; `None` when it can take nothing more this frame. Ranks
    /// may cast at once (each asks when it is free).
    pub fn next_for(&mut self, rank: usize, last_steps: Option<u64>) -> Option<Task> {
        if let Some(steps) = last_steps {
            self.record(rank, steps);
        }
        if self.done[rank] {
            return None;
        }
        self.take(rank)
    }

    /// Adds rank `rank`'s task in flight, which measured `steps`, to the rank's clock and
    /// to its part's measured scale.
    fn record(&mut self, rank: usize, steps: u64) {
        let Some(t) = self.casting[rank].take() else {
            return;
        };
        self.clocks[t.rank] += steps;
        let predicted: f64 = self.costs[t.part][t.bands.clone()].iter().sum();
        self.measured[t.part].0 += steps as f64;
        self.measured[t.part].1 += predicted;
        self.measured[t.part].2 += t.bands.len();
        self.cast.push(t);
    }

    /// Rank `rank`'s next task: the front of its own queue, or once that is empty the
    /// back half of the back-most task it may steal from the rank expected to finish
    /// last. `None` (and the rank done) when there is neither.
    fn take(&mut self, rank: usize) -> Option<Task> {
        // No task is taken larger than a quarter of a rank's share of the work expected
        // to remain (guided self-scheduling, with room for estimates 4× low: a part that
        // came into view, or zoomed in, is off by that much), so that tasks shrink as
        // the frame ends.
        let budget = self.expected_left() / self.clocks.len() as f64 / BUDGET_SHARE;
        let task = if let Some((t, _)) = self.queues[rank].pop_front() {
            let (taken, rest) = self.trim(t, budget, false);
            if let Some(rest) = rest {
                let cost = self.predicted(&rest);
                self.queues[rank].push_front((rest, cost));
            }
            taken
        } else {
            let Some((victim, index)) = self.victim(rank) else {
                self.done[rank] = true;
                return None;
            };
            self.stolen += 1;
            let (t, _) = self.queues[victim].remove(index).expect("a queued task");
            // The thief takes the back of the task, at most half of it: the tail of a
            // frame runs in ever smaller pieces.
            let half = 0.5 * self.estimate(&t);
            let (taken, rest) = self.trim(t, budget.min(half), true);
            if let Some(rest) = rest {
                let cost = self.predicted(&rest);
                self.queues[victim].insert(index, (rest, cost));
            }
            Task { rank, ..taken }
        };
        self.casting[rank] = Some(task.clone());
        self.lists[rank].insert(task.part);
        Some(task)
    }

    /// Whom `thief` steals from, and which queued task: the back-most task of a part it
    /// has cast this frame (its lists are built: src/gpu/renderer/segments.rs) from the
    /// rank expected to finish last among those expected to finish within
    /// [`WARM_STEAL_FINISH`] of the latest; else the back-most task it may steal from the
    /// rank expected to finish last (a new part: one more list build). `None`: nothing
    /// to steal.
    fn victim(&self, thief: usize) -> Option<(usize, usize)> {
        let latest = |candidates: &mut dyn Iterator<Item = (usize, usize)>| {
            candidates.max_by(|&(a, _), &(b, _)| {
                let (fa, fb) = (self.expected_finish(a), self.expected_finish(b));
                fa.total_cmp(&fb).then(b.cmp(&a))
            })
        };
        let latest_finish = (0..self.queues.len())
            .filter(|&r| self.stealable(r, thief).is_some())
            .map(|r| self.expected_finish(r))
            .fold(0.0, f64::max);
        let warm = latest(&mut (0..self.queues.len()).filter_map(|r| {
            let i = self.queues[r].iter().rposition(|(t, _)| {
                self.lists[thief].contains(&t.part) && self.may_steal(thief, t)
            })?;
            (self.expected_finish(r) >= WARM_STEAL_FINISH * latest_finish).then_some((r, i))
        }));
        warm.or_else(|| {
            latest(
                &mut (0..self.queues.len())
                    .filter_map(|r| self.stealable(r, thief).map(|i| (r, i))),
            )
        })
    }

    /// The back-most task of `victim`'s queue that `thief` may steal.
    fn stealable(&self, victim: usize, thief: usize) -> Option<usize> {
        self.queues[victim]
            .iter()
            .rposition(|(t, _)| self.may_steal(thief, t))
    }

    /// Whether `thief` may cast `t` ([`Pool::steal_held_only`]).
    fn may_steal(&self, thief: usize, t: &Task) -> bool {
        self.held.as_ref().is_none_or(|h| h.holds(thief, t.part))
    }

    /// The task's predicted steps.
    fn predicted(&self, t: &Task) -> f64 {
        self.costs[t.part][t.bands.clone()].iter().sum()
    }

    /// Band `b` of part `part`: its predicted steps scaled by what the part's cast tasks
    /// measured against theirs, and at least the mean steps per band they measured (the
    /// rows a stale prediction calls light may have come into view).
    fn band_estimate(&self, part: usize, b: usize) -> f64 {
        let (measured, _, bands) = self.measured[part];
        let floor = if bands > 0 {
            measured / bands as f64
        } else {
            0.0
        };
        (self.costs[part][b] * self.scale(part)).max(floor)
    }

    /// The task's estimated steps ([`Pool::band_estimate`]).
    fn estimate(&self, t: &Task) -> f64 {
        t.bands.clone().map(|b| self.band_estimate(t.part, b)).sum()
    }

    /// Rank `r`'s steps cast plus the estimate of its task in flight and its queue.
    fn expected_finish(&self, r: usize) -> f64 {
        let left: f64 = self.queues[r].iter().map(|(t, _)| self.estimate(t)).sum();
        let flying = self.casting[r].as_ref().map_or(0.0, |t| self.estimate(t));
        self.clocks[r] as f64 + flying + left
    }

    /// Every queue's and every task in flight's estimate: the steps expected to remain.
    fn expected_left(&self) -> f64 {
        let queued: f64 = self
            .queues
            .iter()
            .flatten()
            .map(|(t, _)| self.estimate(t))
            .sum();
        let flying: f64 = self
            .casting
            .iter()
            .flatten()
            .map(|t| self.estimate(t))
            .sum();
        queued + flying
    }

    /// Splits off one end of `t` (the back with `from_back`) estimated at most `limit`
    /// (at least one band; at most [`BLIND_PIECE_BANDS`] of bands estimated at nothing):
    /// the piece taken and the rest, if any.
    fn trim(&self, t: Task, limit: f64, from_back: bool) -> (Task, Option<Task>) {
        let bands: Vec<usize> = if from_back {
            t.bands.clone().rev().collect()
        } else {
            t.bands.clone().collect()
        };
        let (mut sum, mut blind, mut n) = (0.0, 0, 0);
        for &b in &bands {
            let e = self.band_estimate(t.part, b);
            if n > 0 && (sum + e > limit || (e <= 0.0 && blind >= BLIND_PIECE_BANDS)) {
                break;
            }
            sum += e;
            blind = if e <= 0.0 { blind + 1 } else { 0 };
            n += 1;
        }
        if n == bands.len() {
            return (t, None);
        }
        let cut = if from_back {
            t.bands.end - n
        } else {
            t.bands.start + n
        };
        let (front, back) = (t.bands.start..cut, cut..t.bands.end);
        let (taken, rest) = if from_back {
            (back, front)
        } else {
            (front, back)
        };
        let with = |bands| Task { bands, ..t.clone() };
        (with(taken), Some(with(rest)))
    }

    /// Measured over predicted steps of part `part`'s cast tasks (1 before any).
    fn scale(&self, part: usize) -> f64 {
        let (measured, predicted, _) = self.measured[part];
        if predicted > 0.0 {
            measured / predicted
        } else {
            1.0
        }
    }

    /// Each rank's steps cast so far (after the last [`Pool::next`]).
    pub fn clocks(&self) -> &[u64] {
        &self.clocks
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::balance::dynamic::{covers_each_band_once, deal_bands};

    #[test]
    fn the_pool_steals_until_the_clocks_are_within_the_last_piece() {
        // The prediction says part 0 is cheap, but it costs 3× what it predicted.
        let mut predicted = vec![[1.0; STEP_BANDS]; 4];
        predicted[3] = [4.0; STEP_BANDS];
        let home = [0, 1, 2, 3];
        let tasks = deal_bands(&predicted, &home, 4);
        let mut pool = Pool::new(&tasks, &predicted, 4);
        let actual = |t: &Task| -> u64 {
            let per_band = if t.part == 0 { 3 } else { 1 };
            per_band * t.bands.len() as u64
        };
        let mut last = None;
        while let Some(t) = pool.next(last) {
            last = Some(actual(&t));
        }
        covers_each_band_once(&pool.cast, 4);
        assert!(pool.stolen > 0);
        let clocks = pool.clocks();
        let total: u64 = clocks.iter().sum();
        assert_eq!(total, 6 * STEP_BANDS as u64);
        let max = *clocks.iter().max().unwrap() as f64;
        let avg = total as f64 / 4.0;
        // Without stealing rank 0 would carry part 0 and most of part 1 (192 + 48 of 384).
        assert!(1.0 - avg / max < 0.1, "{clocks:?}");
    }

    #[test]
    fn ranks_asking_at_once_cover_every_band_and_steal_only_held_parts() {
        // Part 3 is predicted cheap but costs 4×; rank 0 holds parts 0 and 3.
        let mut predicted = vec![[1.0; STEP_BANDS]; 4];
        predicted[0] = [2.0; STEP_BANDS];
        let home = [0, 1, 2, 3];
        let tasks = deal_bands(&predicted, &home, 4);
        // The deal's fetches, as MPI ranks make them before casting, and part 3 kept
        // by rank 0 from an earlier frame.
        let mut holdings = Holdings::new(&home, 4);
        holdings.fetch(&tasks, &[1; 4]);
        holdings.fetch(
            &[Task {
                rank: 0,
                part: 3,
                bands: 0..1,
            }],
            &[1; 4],
        );
        let actual = |t: &Task| (if t.part == 3 { 4 } else { 1 }) * t.bands.len() as u64;
        for restricted in [false, true] {
            let mut pool = Pool::new(&tasks, &predicted, 4);
            if restricted {
                pool = pool.steal_held_only(&holdings);
            }
            // Every rank asks once, then the one with the fewest steps done asks again
            // (ranks in flight together, as MPI ranks are).
            let mut flying: Vec<Option<Task>> = (0..4).map(|r| pool.next_for(r, None)).collect();
            let mut clock = [0u64; 4];
            while let Some(r) = (0..4)
                .filter(|&r| flying[r].is_some())
                .min_by_key(|&r| clock[r] + actual(flying[r].as_ref().unwrap()))
            {
                let steps = actual(flying[r].as_ref().unwrap());
                clock[r] += steps;
                flying[r] = pool.next_for(r, Some(steps));
            }
            covers_each_band_once(&pool.cast, 4);
            assert!(pool.stolen > 0, "restricted {restricted}");
            let unheld = pool.cast.iter().filter(|t| !holdings.holds(t.rank, t.part));
            if restricted {
                assert_eq!(unheld.count(), 0, "a part stolen unheld");
            } else {
                assert!(unheld.count() > 0, "the unrestricted pool steals any part");
            }
            assert_eq!(
                pool.clocks(),
                &clock,
                "the pool's clocks are the ranks' steps"
            );
        }
    }
}
