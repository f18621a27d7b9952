//! Load balancing (Ma 1996 §5; the balancing issue): which rank casts which part, and
//! the load each rank carries in a frame.
//!
//! Terms: P ranks (virtual ranks in one process); `static:N` over-decomposes the mesh
//! into N·P parts and deals them round-robin, part k to rank k mod P — the paper's static
//! scheme, which it found to even the load slightly and cost about 15 % more in total.
//! The work of a rank is measured per frame from the GPU counters (tet steps: independent
//! of machine noise) and as time (its parts' cast times added up). `dynamic` keeps one
//! part per rank and deals the parts' bands of rows anew each frame ([`dynamic`]).

pub mod dynamic;
pub mod pool;

use crate::gpu::march::{BandSteps, STEP_BANDS};
use crate::gpu::partitioned::imbalance;
use std::fmt;
use std::str::FromStr;

/// How parts are dealt to ranks (`--balance`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Balance {
    /// One part per rank.
    None,
    /// N parts per rank, dealt round-robin.
    Static(usize),
    /// One part per rank, its bands of rows dealt each frame from the last frame's
    /// measured costs ([`dynamic`]).
    Dynamic,
}

impl Balance {
    /// Parts per rank.
    pub fn parts_per_rank(self) -> usize {
        match self {
            Balance::None | Balance::Dynamic => 1,
            Balance::Static(n) => n,
        }
    }
}

impl fmt::Display for Balance {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Balance::None => write!(f, "none"),
            Balance::Static(n) => write!(f, "static:{n}"),
            Balance::Dynamic => write!(f, "dynamic"),
        }
    }
}

impl FromStr for Balance {
    type Err = String;

    fn from_str(text: &str) -> Result<Self, String> {
        match text.trim() {
            "none" => Ok(Balance::None),
            "dynamic" => Ok(Balance::Dynamic),
            other => {
                let n = other.strip_prefix("static:").ok_or_else(|| {
                    format!("--balance wants none, static:N or dynamic, got \"{other}\"")
                })?;
                match n.parse::<usize>() {
                    Ok(n) if n >= 1 => Ok(Balance::Static(n)),
                    _ => Err(format!(
                        "--balance static:N wants N ≥ 1 parts per rank, got \"{n}\""
                    )),
                }
            }
        }
    }
}

/// Part k's rank is k mod `ranks` (the paper's round-robin deal).
pub fn round_robin(parts: usize, ranks: usize) -> Vec<usize> {
    assert!(ranks > 0, "at least one rank");
    (0..parts).map(|k| k % ranks).collect()
}

/// How much smaller, each way, the pilot frame is that predicts a dynamic deal without
/// history (1/64 of the rays; its bands are the same fractions of the image).
pub const PILOT_SHRINK: u32 = 8;

/// The size of the pilot frame of a `width` × `height` frame.
pub fn pilot_size(width: u32, height: u32) -> (u32, u32) {
    (
        (width / PILOT_SHRINK).max(1),
        (height / PILOT_SHRINK).max(1),
    )
}

/// Deals each frame's tasks to the ranks by a [`Balance`]: whole parts to their
/// round-robin ranks (`none`, `static:N`), or bands dealt from the last frame's measured
/// costs (`dynamic`; a frame without history is predicted by a pilot frame).
#[derive(Debug, Clone)]
pub struct Dealer {
    balance: Balance,
    ranks: usize,
    home: Vec<usize>,
    holdings: dynamic::Holdings,
    last: Option<Vec<[f64; STEP_BANDS]>>,
}

impl Dealer {
    pub fn new(balance: Balance, parts: usize, ranks: usize) -> Self {
        let home = round_robin(parts, ranks);
        Self {
            balance,
            ranks,
            holdings: dynamic::Holdings::new(&home, ranks),
            home,
            last: None,
        }
    }

    /// Each part's rank (the round-robin deal).
    pub fn home(&self) -> &[usize] {
        &self.home
    }

    /// Whether the next deal needs a pilot frame's band steps (no history yet).
    pub fn needs_pilot(&self) -> bool {
        self.balance == Balance::Dynamic && self.last.is_none()
    }

    /// The next frame's plan: each part whole to its rank, or (`dynamic`) the bands
    /// dealt by their predicted costs. `pilot`: each part's band steps in a pilot frame,
    /// when [`Dealer::needs_pilot`].
    pub fn plan(&self, pilot: Option<(&[BandSteps], u32)>) -> Plan {
        if self.balance != Balance::Dynamic {
            let whole = |(part, &rank): (usize, &usize)| dynamic::Task {
                rank,
                part,
                bands: 0..STEP_BANDS,
            };
            let tasks = self.home.iter().enumerate().map(whole).collect();
            return Plan {
                tasks,
                costs: Vec::new(),
            };
        }
        let costs = match (&self.last, pilot) {
            (Some(last), _) => last.clone(),
            (None, Some((pilot, height))) => pilot.iter().map(|b| b.resampled(height)).collect(),
            (None, None) => vec![[0.0; STEP_BANDS]; self.home.len()],
        };
        let tasks = dynamic::deal_bands(&costs, &self.home, self.ranks);
        Plan { tasks, costs }
    }

    /// Records the frame cast: the tasks as cast (with the rank that cast each), each
    /// part's measured steps per band (the next plan's prediction) and each part's
    /// bytes; returns the part copies the casts made ranks fetch.
    pub fn finish(
        &mut self,
        cast: &[dynamic::Task],
        part_band_steps: &[BandSteps],
        part_bytes: &[u64],
    ) -> dynamic::Moved {
        if self.balance != Balance::Dynamic {
            return dynamic::Moved::default();
        }
        self.last = Some(dynamic::band_costs(part_band_steps));
        self.holdings.fetch(cast, part_bytes)
    }
}

/// A frame's plan ([`Dealer::plan`]).
#[derive(Debug, Clone)]
pub struct Plan {
    /// Each task with its rank.
    pub tasks: Vec<dynamic::Task>,
    /// The predicted steps per part and band it was dealt by (`dynamic`; else empty).
    pub costs: Vec<[f64; STEP_BANDS]>,
}

/// The ranks' loads in one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameLoad {
    /// Tet steps per rank.
    pub rank_steps: Vec<u64>,
    /// Cast seconds per rank (its parts one after another).
    pub rank_seconds: Vec<f64>,
}

impl FrameLoad {
    /// The loads of `ranks` ranks from each part's steps and seconds and its owner.
    pub fn of(owners: &[usize], ranks: usize, part_steps: &[u64], part_seconds: &[f64]) -> Self {
        assert!(
            owners.len() == part_steps.len() && owners.len() == part_seconds.len(),
            "one owner, step count and time per part"
        );
        let mut load = Self {
            rank_steps: vec![0; ranks],
            rank_seconds: vec![0.0; ranks],
        };
        for ((&rank, &steps), &seconds) in owners.iter().zip(part_steps).zip(part_seconds) {
            load.rank_steps[rank] += steps;
            load.rank_seconds[rank] += seconds;
        }
        load
    }

    /// 1 − avg / max of the ranks' tet steps.
    pub fn imbalance_steps(&self) -> f64 {
        imbalance(self.rank_steps.iter().map(|&s| s as f64))
    }

    /// 1 − avg / max of the ranks' cast times.
    pub fn imbalance_time(&self) -> f64 {
        imbalance(self.rank_seconds.iter().copied())
    }

    pub fn total_steps(&self) -> u64 {
        self.rank_steps.iter().sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn balance_parses_and_deals_round_robin() {
        assert_eq!("none".parse(), Ok(Balance::None));
        assert_eq!("static:4".parse(), Ok(Balance::Static(4)));
        for bad in ["static:0", "static:x", "static", "round"] {
            let err = bad.parse::<Balance>().unwrap_err();
            assert!(err.contains("--balance"), "{bad}: {err}");
        }
        assert_eq!("dynamic".parse(), Ok(Balance::Dynamic));
        assert_eq!(Balance::Dynamic.to_string(), "dynamic");
        assert_eq!(Balance::Static(2).parts_per_rank(), 2);
        assert_eq!(Balance::None.parts_per_rank(), 1);
        assert_eq!(round_robin(6, 3), [0, 1, 2, 0, 1, 2]);
        assert_eq!(Balance::Static(3).to_string(), "static:3");
    }

    #[test]
    fn loads_add_up_per_rank() {
        let owners = round_robin(4, 2);
        let load = FrameLoad::of(&owners, 2, &[10, 30, 20, 0], &[1.0, 3.0, 2.0, 0.0]);
        assert_eq!(load.rank_steps, [30, 30]);
        assert_eq!(load.imbalance_steps(), 0.0);
        assert_eq!(load.total_steps(), 60);
        assert!((load.imbalance_time() - 0.0).abs() < 1e-12);
        let skewed = FrameLoad::of(&[0, 1], 2, &[30, 10], &[3.0, 1.0]);
        // 1 − 20 / 30.
        assert!((skewed.imbalance_steps() - 1.0 / 3.0).abs() < 1e-12);
    }
}
