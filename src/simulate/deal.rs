//! A deal played on a trace: which rank casts which rows of which part, and so each
//! rank's work, its segments to the ranks that own their pixels, and the parts it
//! fetches. The deals are the renderer's own (src/balance): whole parts by round robin
//! (`none`, `static:N`), or dynamic's bands dealt from the last frame's counts (a pilot
//! frame on the first), then either cast as dealt (as under mpirun today) or cast from
//! the in-frame work-stealing pool (as in one process). Steps are the pool's clock, so
//! the schedule played here is the one the renderer plays on the same counters.

use super::work::{PartShape, PartWork};
use crate::balance::dynamic::{Holdings, Task};
use crate::balance::pool::Pool;
use crate::balance::{Balance, Dealer};
use crate::composite::ownership::Ownership;

/// How the dynamic deal's tasks are cast.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Casting {
    /// Each rank casts what it was dealt (`mpirun … --balance dynamic`).
    AsDealt,
    /// The in-frame pool: ranks free first take the next piece, then steal.
    Pool,
}

/// One rank's share of a frame.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct RankWork {
    pub steps: u64,
    /// Steps as the device's lanes pay for them (src/simulate/work.rs).
    pub lane_steps: u64,
    pub starts: u64,
    /// Exterior faces of the parts it cast, once per part: a rank builds each part's
    /// entry lists once a frame (src/gpu/renderer/segments.rs), whatever its tasks.
    pub faces: u64,
    pub tasks: u64,
    /// The parts it cast: its entry-list builds.
    pub lists: u64,
    /// Segments to other ranks, and to how many of them.
    pub segments_sent: u64,
    pub messages_sent: u64,
    /// Segments of the pixels it owns (its own included), and from how many other ranks.
    pub segments_received: u64,
    pub segments_from_others: u64,
    pub messages_received: u64,
    /// Parts fetched before casting, and their bytes.
    pub parts_fetched: u64,
    pub bytes_fetched: u64,
}

/// A frame as played.
#[derive(Debug, Clone, Default)]
pub struct FrameWork {
    pub ranks: Vec<RankWork>,
    /// Parts of the partition dealt.
    pub parts: usize,
    /// The pilot frame's work per rank (its home parts), on the first dynamic frame.
    pub pilot: Option<Vec<RankWork>>,
    pub tasks_stolen: usize,
    /// The parts cast by any rank, and their exterior faces: the list builds of one
    /// device that casts every rank's tasks in turn (one process).
    pub shared_lists: u64,
    pub shared_faces: u64,
}

impl FrameWork {
    /// The cast model's counts ([`super::cost::CastCost::counts`]) of the whole frame
    /// cast on one device, as one process casts its virtual ranks' tasks: the ranks'
    /// work added up, but each part's lists built once.
    pub fn one_device_counts(&self) -> [f64; super::cost::TERMS] {
        let mut x = [0.0; super::cost::TERMS];
        for r in &self.ranks {
            for (sum, n) in x.iter_mut().zip(super::cost::CastCost::counts(r)) {
                *sum += n;
            }
        }
        x[3] = self.shared_faces as f64;
        x[5] = self.shared_lists as f64;
        x
    }

    pub fn total_steps(&self) -> u64 {
        self.ranks.iter().map(|r| r.steps).sum()
    }

    /// 1 − avg / max of the ranks' tet steps (the counters' imbalance).
    pub fn imbalance_steps(&self) -> f64 {
        crate::gpu::partitioned::imbalance(self.ranks.iter().map(|r| r.steps as f64))
    }
}

/// A deal's state across frames: the dealer (with dynamic's history) and who holds what.
pub struct DealPlay {
    dealer: Dealer,
    holdings: Holdings,
    casting: Casting,
    ranks: usize,
    ownership: Ownership,
}

impl DealPlay {
    /// `parts` parts (P · N for `static:N`) among `ranks` ranks.
    ///
    /// # Panics
    /// With tile ownership: segments are counted per row, and a tile's owner depends on
    /// the column too.
    pub fn new(
        balance: Balance,
        casting: Casting,
        parts: usize,
        ranks: usize,
        ownership: Ownership,
    ) -> Self {
        assert!(ownership != Ownership::Tiles, "rows, not tiles");
        let dealer = Dealer::new(balance, parts, ranks);
        Self {
            holdings: Holdings::new(dealer.home(), ranks),
            dealer,
            casting,
            ranks,
            ownership,
        }
    }

    pub fn needs_pilot(&self) -> bool {
        self.dealer.needs_pilot()
    }

    /// The parts dealt.
    pub fn parts(&self) -> usize {
        self.dealer.home().len()
    }

    /// Plays one frame of counters `work` (and `pilot`'s, when [`Self::needs_pilot`]).
    pub fn frame(
        &mut self,
        work: &PartWork,
        pilot: Option<&PartWork>,
        shape: &PartShape,
    ) -> FrameWork {
        let pilot_bands: Option<Vec<_>> =
            pilot.map(|p| (0..p.parts).map(|k| p.band_steps(k)).collect());
        let plan = self
            .dealer
            .plan(pilot_bands.as_deref().zip(pilot.map(|p| p.height)));
        let h = work.height;
        let task_steps = |t: &Task| -> u64 {
            let (b, e) = t.rows(h).unwrap_or((0, h));
            work.row_steps(t.part)[b as usize..e as usize]
                .iter()
                .map(|&s| s as u64)
                .sum()
        };
        let (cast, stolen) = match (self.casting, plan.costs.is_empty()) {
            (Casting::Pool, false) => {
                let mut pool = Pool::new(&plan.tasks, &plan.costs, self.ranks);
                let mut last = None;
                while let Some(t) = pool.next(last) {
                    last = Some(task_steps(&t));
                }
                (pool.cast, pool.stolen)
            }
            _ => (plan.tasks, 0),
        };
        let mut ranks = self.rank_work(&cast, work, shape);
        let mut parts_cast: Vec<usize> = cast.iter().map(|t| t.part).collect();
        parts_cast.sort_unstable();
        parts_cast.dedup();
        // Fetches: parts a rank casts but did not hold.
        let mut fetched: Vec<(usize, usize)> = cast
            .iter()
            .filter(|t| !self.holdings.holds(t.rank, t.part))
            .map(|t| (t.rank, t.part))
            .collect();
        fetched.sort_unstable();
        fetched.dedup();
        for &(r, k) in &fetched {
            ranks[r].parts_fetched += 1;
            ranks[r].bytes_fetched += shape.bytes[k];
        }
        self.holdings.fetch(&cast, &shape.bytes);
        let bands: Vec<_> = (0..work.parts).map(|k| work.band_steps(k)).collect();
        self.dealer.finish(&cast, &bands, &shape.bytes);
        let pilot = pilot.map(|p| {
            let home: Vec<Task> = (0..p.parts)
                .map(|k| Task {
                    rank: self.dealer.home()[k],
                    part: k,
                    bands: 0..crate::gpu::march::STEP_BANDS,
                })
                .collect();
            self.rank_work(&home, p, shape)
        });
        FrameWork {
            ranks,
            parts: work.parts,
            pilot,
            tasks_stolen: stolen,
            shared_lists: parts_cast.len() as u64,
            shared_faces: parts_cast.iter().map(|&k| shape.faces[k]).sum(),
        }
    }

    /// Each rank's work for the tasks `cast`, its segments sent to each row's owner.
    fn rank_work(&self, cast: &[Task], work: &PartWork, shape: &PartShape) -> Vec<RankWork> {
        let h = work.height;
        let mut ranks = vec![RankWork::default(); self.ranks];
        // (sender, owner) pairs with segments, for the message counts.
        let mut pairs = Vec::new();
        let mut built = std::collections::BTreeSet::new();
        for t in cast {
            let (b, e) = t.rows(h).unwrap_or((0, h));
            let (steps, starts) = (work.row_steps(t.part), work.row_starts(t.part));
            let lanes = work.row_lane_steps(t.part);
            let r = &mut ranks[t.rank];
            r.tasks += 1;
            if built.insert((t.rank, t.part)) {
                r.lists += 1;
                r.faces += shape.faces[t.part];
            }
            for j in b as usize..e as usize {
                r.steps += steps[j] as u64;
                r.lane_steps += lanes[j] as u64;
                r.starts += starts[j] as u64;
            }
            for (j, &segments) in starts.iter().enumerate().take(e as usize).skip(b as usize) {
                let segments = segments as u64;
                if segments == 0 {
                    continue;
                }
                // Rows alone decide strips and interleaving: ask as for an image one
                // pixel wide, where pixel j is row j.
                let owner = self.ownership.owner(j as u32, 1, h, self.ranks);
                ranks[owner].segments_received += segments;
                if owner != t.rank {
                    ranks[t.rank].segments_sent += segments;
                    ranks[owner].segments_from_others += segments;
                    pairs.push((t.rank, owner));
                }
            }
        }
        pairs.sort_unstable();
        pairs.dedup();
        for &(from, to) in &pairs {
            ranks[from].messages_sent += 1;
            ranks[to].messages_received += 1;
        }
        ranks
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 4 parts over 8 rows; part k has (k + 1)² · 10 steps and k + 1 starts per row,
    /// part 0 on the top half only.
    fn work() -> PartWork {
        let (parts, height) = (4, 8);
        let mut steps = vec![0; parts * height];
        let mut starts = vec![0; parts * height];
        for k in 0..parts {
            for j in 0..height {
                if k == 0 && j >= height / 2 {
                    continue;
                }
                steps[k * height + j] = ((k + 1) * (k + 1) * 10) as u32;
                starts[k * height + j] = (k + 1) as u32;
            }
        }
        PartWork {
            parts,
            height: height as u32,
            lane_steps: steps.iter().map(|s| s * 8).collect(),
            steps,
            starts,
        }
    }

    fn shape() -> PartShape {
        PartShape {
            faces: vec![100, 200, 300, 400],
            bytes: vec![1000, 2000, 3000, 4000],
        }
    }

    #[test]
    fn whole_parts_go_round_robin_and_segments_reach_their_owners() {
        let w = work();
        let mut play = DealPlay::new(
            Balance::None,
            Casting::AsDealt,
            4,
            2,
            Ownership::Interleaved,
        );
        assert!(!play.needs_pilot());
        let frame = play.frame(&w, None, &shape());
        // Ranks 0 and 2 on rank 0, 1 and 3 on rank 1.
        let part = |k: usize| w.part_steps(k);
        assert_eq!(frame.ranks[0].steps, part(0) + part(2));
        assert_eq!(frame.ranks[1].steps, part(1) + part(3));
        assert_eq!(frame.ranks[0].faces, 100 + 300);
        assert_eq!(frame.ranks[1].tasks, 2);
        assert_eq!(frame.ranks[1].lists, 2);
        assert_eq!((frame.shared_lists, frame.shared_faces), (4, 1000));
        let starts: u64 = frame.ranks.iter().map(|r| r.starts).sum();
        let received: u64 = frame.ranks.iter().map(|r| r.segments_received).sum();
        assert_eq!(received, starts, "every segment reaches one owner");
        let sent: u64 = frame.ranks.iter().map(|r| r.segments_sent).sum();
        let from_others: u64 = frame.ranks.iter().map(|r| r.segments_from_others).sum();
        assert_eq!(sent, from_others);
        // Interleaved rows: each rank sends its odd (even) rows' segments to the other.
        assert_eq!(frame.ranks[0].messages_sent, 1);
        assert_eq!(frame.ranks[1].messages_received, 1);
        assert_eq!(frame.ranks.iter().map(|r| r.bytes_fetched).sum::<u64>(), 0);
    }

    #[test]
    fn dynamic_evens_the_steps_from_its_pilot_then_its_history() {
        let w = work();
        let none = DealPlay::new(
            Balance::None,
            Casting::AsDealt,
            4,
            4,
            Ownership::Interleaved,
        )
        .frame(&w, None, &shape())
        .imbalance_steps();
        for casting in [Casting::AsDealt, Casting::Pool] {
            let mut play = DealPlay::new(Balance::Dynamic, casting, 4, 4, Ownership::Interleaved);
            assert!(play.needs_pilot());
            // A pilot with the frame's own counts predicts it exactly.
            let first = play.frame(&w, Some(&w), &shape());
            assert!(first.pilot.is_some());
            assert!(!play.needs_pilot());
            let second = play.frame(&w, None, &shape());
            assert!(second.pilot.is_none());
            for f in [&first, &second] {
                assert_eq!(
                    f.total_steps(),
                    (0..4).map(|k| w.part_steps(k)).sum::<u64>()
                );
                assert!(
                    f.imbalance_steps() < none,
                    "{casting:?}: {} vs {none}",
                    f.imbalance_steps()
                );
                // A rank builds each part's lists once, whatever its tasks; one device
                // builds each part's once for every rank.
                for r in &f.ranks {
                    assert!(r.lists <= r.tasks, "{casting:?}: {r:?}");
                }
                let lists: u64 = f.ranks.iter().map(|r| r.lists).sum();
                let faces: u64 = f.ranks.iter().map(|r| r.faces).sum();
                assert!(f.shared_lists <= lists.min(4), "{casting:?}");
                assert!(
                    lists > f.shared_lists,
                    "{casting:?}: a part split among ranks"
                );
                let x = f.one_device_counts();
                assert_eq!(x[5], f.shared_lists as f64);
                assert_eq!(x[3], f.shared_faces as f64);
                assert!(f.shared_faces < faces, "{casting:?}");
            }
            // Rank 3's home part holds over half the steps: others must fetch it.
            let fetched: u64 = first.ranks.iter().map(|r| r.parts_fetched).sum();
            let bytes: u64 = first.ranks.iter().map(|r| r.bytes_fetched).sum();
            assert!(fetched > 0 && bytes >= 1000 * fetched, "{casting:?}");
        }
    }
}
