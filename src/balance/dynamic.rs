//! Dynamic balancing (`--balance dynamic`): each part keeps its home rank (one part per
//! rank, as `none`), and each frame the parts' bands of rows (src/gpu/march.rs
//! `STEP_BANDS`, counted per band by the march) are dealt so that every rank's
//! *predicted* tet steps are even.
//!
//! Why bands of rows of a part, and not whole parts: with one part per rank the
//! granularity floor is a whole part (about 20 % at 25 visible parts for 32 ranks), and
//! more parts per rank (`static:N`) raise the total work (more cut faces to enter and
//! leave by). Splitting a part's rays among ranks adds no tet step — each ray still
//! crosses each tet once — and costs only the split part's visible-face pass and raster
//! set-up once more per extra rank (counted in `duplicated_tasks`).
//!
//! The deal (chains-on-chains): the (part, band) costs, parts in home-rank order and
//! bands top to bottom, are one chain; its prefix sums are cut at r · W / P for rank r,
//! so that each rank takes a contiguous run: the end of one part, whole parts, the start
//! of the next. A balanced frame then gives rank r its home part and at most a piece of
//! each neighbour's. Bands predicted empty stay with the neighbouring band of their own
//! part (or the part's home when the whole part is predicted empty), so that no rank
//! fetches a part to cast nothing and each rank's share of a part is one run of rows.
//!
//! A rank that casts bands of a part it does not hold fetches the part once and keeps it
//! (`parts_moved`, `bytes_moved`).

use crate::gpu::march::{BandSteps, STEP_BANDS};
use crate::gpu::partitioned::PartRows;
use std::collections::{BTreeSet, VecDeque};
use std::ops::Range;

/// A rank's task: bands `bands` of part `part`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Task {
    pub rank: usize,
    pub part: usize,
    pub bands: Range<usize>,
}

impl Task {
    /// The task's rows `begin..end` in an image `height` rows high; `None` for all.
    pub fn rows(&self, height: u32) -> Option<(u32, u32)> {
        if self.bands == (0..STEP_BANDS) {
            return None;
        }
        let begin = BandSteps::rows(self.bands.start, height).0;
        let end = BandSteps::rows(self.bands.end - 1, height).1;
        Some((begin, end))
    }
}

impl Task {
    /// The task as the partitioned renderer casts it.
    pub fn part_rows(&self, height: u32) -> PartRows {
        PartRows {
            part: self.part,
            rows: self.rows(height),
        }
    }
}

/// Splits the chain of `costs` (per part, per band; parts in chain order) into `ranks`
/// runs of near-equal sum. `home[k]` is part k's rank, where a part predicted empty goes.
pub fn deal_bands(costs: &[[f64; STEP_BANDS]], home: &[usize], ranks: usize) -> Vec<Task> {
    assert_eq!(costs.len(), home.len(), "one home per part");
    assert!(ranks > 0, "at least one rank");
    let total: f64 = costs.iter().flatten().sum();
    // Each positive item's rank: the chain cut at r · W / P, the cut at the item
    // boundary nearest the target (so a rank may get no item when one band outweighs).
    let mut owner = vec![[usize::MAX; STEP_BANDS]; costs.len()];
    if total > 0.0 {
        let mut before = 0.0;
        for (k, bands) in costs.iter().enumerate() {
            for (b, &c) in bands.iter().enumerate() {
                if c <= 0.0 {
                    continue;
                }
                // The item's midpoint decides which rank's share it falls in.
                let mid = (before + 0.5 * c) / total * ranks as f64;
                owner[k][b] = (mid.floor() as usize).min(ranks - 1);
                before += c;
            }
        }
    }
    let mut tasks = Vec::new();
    for (k, bands) in owner.iter_mut().enumerate() {
        // Empty bands join the band before them in this part (or after, at the top).
        let first = bands.iter().copied().find(|&r| r != usize::MAX);
        let mut current = first.unwrap_or(home[k]);
        for r in bands.iter_mut() {
            if *r == usize::MAX {
                *r = current;
            } else {
                current = *r;
            }
        }
        let mut start = 0;
        for b in 1..=STEP_BANDS {
            if b == STEP_BANDS || bands[b] != bands[start] {
                tasks.push(Task {
                    rank: bands[start],
                    part: k,
                    bands: start..b,
                });
                start = b;
            }
        }
    }
    tasks
}

/// Where a rank's share is cut into tasks, as fractions of its predicted cost: quarters,
/// then halving pieces (as guided self-scheduling), so that the last tasks, which a
/// thief steals, are small, while a prediction a few times off still leaves pieces to
/// steal.
const PIECE_CUTS: [f64; 5] = [0.25, 0.5, 0.75, 0.875, 0.9375];

/// The most bands one piece of a share holds (a quarter of the image's rows).
const MAX_PIECE_BANDS: usize = STEP_BANDS / 4;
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
    casting: Option<Task>,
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
            casting: None,
            cast: Vec::new(),
            stolen: 0,
        }
    }

    /// Records the steps the task handed out last measured (`None` before the first)
    /// and hands out the next task, with the rank that casts it; `None` when every queue
    /// is empty.
    pub fn next(&mut self, last_steps: Option<u64>) -> Option<Task> {
        if let (Some(t), Some(steps)) = (self.casting.take(), last_steps) {
            self.clocks[t.rank] += steps;
            let predicted: f64 = self.costs[t.part][t.bands.clone()].iter().sum();
            self.measured[t.part].0 += steps as f64;
            self.measured[t.part].1 += predicted;
            self.measured[t.part].2 += t.bands.len();
            self.cast.push(t);
        }
        if self.queues.iter().all(VecDeque::is_empty) {
            return None;
        }
        // The rank free first; ties to the lower rank.
        let rank = (0..self.clocks.len())
            .min_by_key(|&r| (self.clocks[r], r))
            .expect("at least one rank");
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
            // The victim: the rank expected to finish last.
            let victim = (0..self.queues.len())
                .filter(|&r| !self.queues[r].is_empty())
                .max_by(|&a, &b| {
                    let (fa, fb) = (self.expected_finish(a), self.expected_finish(b));
                    fa.total_cmp(&fb).then(b.cmp(&a))
                })
                .expect("a queue with tasks");
            self.stolen += 1;
            let (t, _) = self.queues[victim].pop_back().expect("not empty");
            // The thief takes the back of the task, at most half of it: the tail of a
            // frame runs in ever smaller pieces.
            let half = 0.5 * self.estimate(&t);
            let (taken, rest) = self.trim(t, budget.min(half), true);
            if let Some(rest) = rest {
                let cost = self.predicted(&rest);
                self.queues[victim].push_back((rest, cost));
            }
            Task { rank, ..taken }
        };
        self.casting = Some(task.clone());
        Some(task)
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

    /// Rank `r`'s steps cast plus its queue's estimate.
    fn expected_finish(&self, r: usize) -> f64 {
        let left: f64 = self.queues[r].iter().map(|(t, _)| self.estimate(t)).sum();
        self.clocks[r] as f64 + left
    }

    /// Every queue's estimate: the steps expected to remain.
    fn expected_left(&self) -> f64 {
        self.queues
            .iter()
            .flatten()
            .map(|(t, _)| self.estimate(t))
            .sum()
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

/// Which parts each rank holds: its home parts, and those it fetched for a task.
#[derive(Debug, Clone)]
pub struct Holdings {
    held: Vec<BTreeSet<usize>>,
}

/// What a frame's deal moved.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Moved {
    /// Part copies fetched by a rank that did not hold them.
    pub parts: usize,
    pub bytes: u64,
}

impl Holdings {
    /// Every rank holds its home parts.
    pub fn new(home: &[usize], ranks: usize) -> Self {
        let mut held = vec![BTreeSet::new(); ranks];
        for (k, &r) in home.iter().enumerate() {
            held[r].insert(k);
        }
        Self { held }
    }

    /// Records the parts `tasks` make ranks fetch (`part_bytes[k]`: part k's size on the
    /// wire) and returns what moved.
    pub fn fetch(&mut self, tasks: &[Task], part_bytes: &[u64]) -> Moved {
        let mut moved = Moved::default();
        for t in tasks {
            if self.held[t.rank].insert(t.part) {
                moved.parts += 1;
                moved.bytes += part_bytes[t.part];
            }
        }
        moved
    }

    pub fn holds(&self, rank: usize, part: usize) -> bool {
        self.held[rank].contains(&part)
    }
}

/// The predicted cost of each part's bands: its measured steps per band, as f64.
pub fn band_costs(steps: &[BandSteps]) -> Vec<[f64; STEP_BANDS]> {
    steps.iter().map(|s| s.0.map(|v| v as f64)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn loads(tasks: &[Task], costs: &[[f64; STEP_BANDS]], ranks: usize) -> Vec<f64> {
        let mut load = vec![0.0; ranks];
        for t in tasks {
            load[t.rank] += costs[t.part][t.bands.clone()].iter().sum::<f64>();
        }
        load
    }

    fn covers_each_band_once(tasks: &[Task], parts: usize) {
        let mut seen = vec![[0u32; STEP_BANDS]; parts];
        for t in tasks {
            for b in t.bands.clone() {
                seen[t.part][b] += 1;
            }
        }
        assert!(seen.iter().flatten().all(|&n| n == 1), "{seen:?}");
    }

    #[test]
    fn an_uneven_chain_is_dealt_evenly_within_one_band() {
        // Part 0 costs 7× part 1; parts 2 and 3 cost nothing.
        let mut costs = vec![[0.0; STEP_BANDS]; 4];
        costs[0] = [7.0; STEP_BANDS];
        costs[1] = [1.0; STEP_BANDS];
        let home = [0, 1, 2, 3];
        let tasks = deal_bands(&costs, &home, 4);
        covers_each_band_once(&tasks, 4);
        let load = loads(&tasks, &costs, 4);
        let max = load.iter().copied().fold(0.0, f64::max);
        let avg = load.iter().sum::<f64>() / 4.0;
        assert!(max - avg <= 7.0, "within one band: {load:?}");
        // The empty parts stay home, whole.
        for k in [2, 3] {
            let t: Vec<&Task> = tasks.iter().filter(|t| t.part == k).collect();
            assert_eq!(t.len(), 1);
            assert_eq!((t[0].rank, t[0].bands.clone()), (k, 0..STEP_BANDS));
            assert_eq!(t[0].rows(480), None);
        }
        // Each rank's share of a part is one run of rows.
        for r in 0..4 {
            for k in 0..4 {
                let n = tasks.iter().filter(|t| t.rank == r && t.part == k).count();
                assert!(n <= 1, "rank {r} part {k}: {n} runs");
            }
        }
        let mut holdings = Holdings::new(&home, 4);
        let moved = holdings.fetch(&tasks, &[100, 10, 1, 1]);
        assert!(moved.parts >= 2, "ranks 1–3 fetch part 0: {moved:?}");
        assert_eq!(holdings.fetch(&tasks, &[100, 10, 1, 1]), Moved::default());
    }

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
    fn empty_costs_leave_every_part_home_and_rows_invert_bands() {
        let costs = vec![[0.0; STEP_BANDS]; 3];
        let tasks = deal_bands(&costs, &[0, 1, 0], 2);
        assert_eq!(tasks.len(), 3);
        assert!(tasks.iter().all(|t| t.bands == (0..STEP_BANDS)));
        assert_eq!(tasks[2].rank, 0);
        let t = Task {
            rank: 0,
            part: 0,
            bands: 2..5,
        };
        // The rows of bands 2..5 of 100 rows are exactly those the shader puts there.
        let (begin, end) = t.rows(100).expect("some rows");
        for j in 0..100u32 {
            let band = j as usize * STEP_BANDS / 100;
            assert_eq!((begin..end).contains(&j), (2..5).contains(&band), "row {j}");
        }
    }
}
