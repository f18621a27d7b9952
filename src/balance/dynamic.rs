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
//! set-up once more per extra rank that casts some of it (counted in `faces_tested`).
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
use std::collections::BTreeSet;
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

/// Asserts that `tasks` cast every band of `parts` parts exactly once (for the deal's
/// and the pool's tests).
#[cfg(test)]
pub(crate) fn covers_each_band_once(tasks: &[Task], parts: usize) {
    let mut seen = vec![[0u32; STEP_BANDS]; parts];
    for t in tasks {
        for b in t.bands.clone() {
            seen[t.part][b] += 1;
        }
    }
    assert!(seen.iter().flatten().all(|&n| n == 1), "{seen:?}");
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
