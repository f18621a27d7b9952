//! The time model: what a frame's work ([`super::deal::FrameWork`]) costs.
//!
//! - **Casting**, per rank: `per_step · steps + per_lane_step · lane steps + per_start ·
//!   starts + per_face · faces + per_task · tasks + per_list · lists`, seconds. Lane
//!   steps are what SIMD lanes pay (src/simulate/work.rs `LANES`): a part of long and
//!   short rays side by side costs more per step than one of even rays. A rank builds
//!   the entry lists of each part it casts once a frame (`lists`, testing the part's
//!   exterior faces), and every task then marches its rows of them. The six constants
//!   are fitted (least squares of the relative error, none negative) to the cast times
//!   that in-process frames measured on this machine's device against the same frames'
//!   counters ([`FrameWork::one_device_counts`]: in one process a part's lists serve
//!   every virtual rank), so a predicted rank is a rank of this device.
//! - **Segment exchange**, per rank: the postal model of the radix-k and binary-swap
//!   papers, α per message plus bytes / β, for what it sends and for what it receives;
//!   the phase takes the slowest rank's larger of the two. A segment is
//!   [`SEGMENT_BYTES`] on the wire.
//! - **Compositing**: `per_segment` seconds per segment a rank sorts and merges
//!   (measured on the host's sort and composite).
//! - **Fetching parts** (dynamic): α per part plus its bytes / β, the slowest rank.
//! - **Pilot** (dynamic's first frame): the slowest rank's pilot cast, plus an
//!   all-reduce of the band counts (⌈log₂ P⌉ rounds of α plus the counts' bytes / β).
//!
//! Phases follow one another (no overlap of casting and exchange): the frame is their
//! sum. On a cluster each rank has its own device and casting takes the slowest rank's
//! time. On one node whose cores the ranks share (the mpirun validation here) the
//! slowest rank's time is stretched by its share of the cores ([`SharedCores`]): the
//! ranks' waits poll, so the cores do not pass to the ranks still casting.

use super::deal::{FrameWork, RankWork};
use serde::Serialize;

/// Bytes of one ray segment on the wire (src/gpu/renderer/segments.rs `RaySegment`:
/// pixel, part, t_in, t_out, premultiplied RGBA).
pub const SEGMENT_BYTES: u64 = 32;

/// Seconds per unit of cast work.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
pub struct CastCost {
    pub per_step: f64,
    pub per_lane_step: f64,
    pub per_start: f64,
    pub per_face: f64,
    pub per_task: f64,
    /// Per entry-list build (a model file from before this term reads it as 0).
    #[serde(default)]
    pub per_list: f64,
}

/// The terms of the cast model, in [`CastCost`]'s order.
pub const TERMS: usize = 6;

/// One measured sample: the terms' counts ([`CastCost::counts`]) and the seconds they
/// took.
pub type CastSample = ([f64; TERMS], f64);

impl CastCost {
    /// `r`'s counts of each term.
    pub fn counts(r: &RankWork) -> [f64; TERMS] {
        [r.steps, r.lane_steps, r.starts, r.faces, r.tasks, r.lists].map(|v| v as f64)
    }

    pub fn seconds(&self, r: &RankWork) -> f64 {
        self.seconds_of(&Self::counts(r))
    }

    /// The seconds of the terms' `counts`.
    pub fn seconds_of(&self, counts: &[f64; TERMS]) -> f64 {
        counts
            .iter()
            .zip(self.constants())
            .map(|(n, k)| n * k)
            .sum()
    }

    fn constants(&self) -> [f64; TERMS] {
        [
            self.per_step,
            self.per_lane_step,
            self.per_start,
            self.per_face,
            self.per_task,
            self.per_list,
        ]
    }

    fn of(c: [f64; TERMS]) -> Self {
        Self {
            per_step: c[0],
            per_lane_step: c[1],
            per_start: c[2],
            per_face: c[3],
            per_task: c[4],
            per_list: c[5],
        }
    }

    /// The least-squares fit of the *relative* error to `samples` (each sample divided
    /// by its seconds, so that a 20 ms frame counts as much as a 2 s one: the model is
    /// judged by its relative error), with no constant negative: a term whose constant
    /// comes out negative is dropped (set to 0) and the rest refitted. `None` with no
    /// sample of positive time.
    pub fn fit(samples: &[CastSample]) -> Option<Self> {
        let samples: Vec<CastSample> = samples
            .iter()
            .filter(|(_, y)| *y > 0.0)
            .map(|(x, y)| (x.map(|v| v / y), 1.0))
            .collect();
        if samples.is_empty() {
            return None;
        }
        let samples = &samples[..];
        let mut used = [true; TERMS];
        loop {
            let c = least_squares(samples, &used)?;
            let negative = (0..TERMS).filter(|&i| used[i] && c[i] < 0.0);
            match negative.min_by(|&a, &b| c[a].total_cmp(&c[b])) {
                Some(worst) => used[worst] = false,
                None => return Some(Self::of(c)),
            }
            if !used.iter().any(|&u| u) {
                return Some(Self::of([0.0; TERMS]));
            }
        }
    }
}

/// The ridge added to the scaled normal equations' diagonal ([`least_squares`]).
const RIDGE: f64 = 1e-9;

/// Least squares over the columns `used` (columns scaled to unit norm so that steps,
/// in millions, and tasks, in tens, condition alike); unused constants are 0.
fn least_squares(samples: &[CastSample], used: &[bool; TERMS]) -> Option<[f64; TERMS]> {
    let cols: Vec<usize> = (0..TERMS).filter(|&i| used[i]).collect();
    let n = cols.len();
    let norm: Vec<f64> = cols
        .iter()
        .map(|&c| samples.iter().map(|(x, _)| x[c] * x[c]).sum::<f64>().sqrt())
        .collect();
    // Normal equations A^T A c = A^T y on the scaled columns; a zero column is dropped.
    let mut a = vec![vec![0.0; n + 1]; n];
    for (x, y) in samples {
        for i in 0..n {
            let xi = if norm[i] > 0.0 {
                x[cols[i]] / norm[i]
            } else {
                0.0
            };
            for j in 0..n {
                let xj = if norm[j] > 0.0 {
                    x[cols[j]] / norm[j]
                } else {
                    0.0
                };
                a[i][j] += xi * xj;
            }
            a[i][n] += xi * y;
        }
    }
    for (i, &nrm) in norm.iter().enumerate() {
        if nrm == 0.0 {
            a[i][i] = 1.0;
            a[i][n] = 0.0;
        } else {
            // A touch of ridge (the columns have unit norm): with fewer frames than
            // terms, or two terms that move together, the system stays solvable and
            // shares the weight between them instead of failing.
            a[i][i] += RIDGE;
        }
    }
    // Gaussian elimination with partial pivoting.
    for col in 0..n {
        let pivot = (col..n).max_by(|&p, &q| a[p][col].abs().total_cmp(&a[q][col].abs()))?;
        if a[pivot][col].abs() < 1e-14 {
            return None;
        }
        a.swap(col, pivot);
        let pivot_row = a[col].clone();
        for (r, row) in a.iter_mut().enumerate() {
            if r != col {
                let f = row[col] / pivot_row[col];
                for (x, p) in row.iter_mut().zip(&pivot_row).skip(col) {
                    *x -= f * p;
                }
            }
        }
    }
    let mut c = [0.0; TERMS];
    for (i, &col) in cols.iter().enumerate() {
        c[col] = if norm[i] > 0.0 {
            a[i][n] / a[i][i] / norm[i]
        } else {
            0.0
        };
    }
    Some(c)
}

/// A network: latency per message and bandwidth.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Network {
    pub name: String,
    /// Seconds per message.
    pub alpha: f64,
    /// Bytes per second.
    pub beta: f64,
    /// Where the figures come from.
    pub source: String,
}

impl Network {
    fn message(&self, messages: u64, bytes: u64) -> f64 {
        self.alpha * messages as f64 + bytes as f64 / self.beta
    }
}

/// Where a frame's time goes, seconds.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct FrameTime {
    pub pilot: f64,
    pub fetch: f64,
    pub cast: f64,
    pub exchange: f64,
    pub composite: f64,
    pub total: f64,
}

impl FrameTime {
    /// The phases' means over `times` (zero for none).
    pub fn mean(times: impl Iterator<Item = FrameTime>) -> FrameTime {
        let (mut sum, mut n) = (FrameTime::default(), 0.0);
        for t in times {
            sum.pilot += t.pilot;
            sum.fetch += t.fetch;
            sum.cast += t.cast;
            sum.exchange += t.exchange;
            sum.composite += t.composite;
            sum.total += t.total;
            n += 1.0;
        }
        if n > 0.0 {
            for v in [
                &mut sum.pilot,
                &mut sum.fetch,
                &mut sum.cast,
                &mut sum.exchange,
                &mut sum.composite,
                &mut sum.total,
            ] {
                *v /= n;
            }
        }
        sum
    }
}

/// How ranks share devices.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Placement {
    /// Each rank its own device: a phase lasts as long as its slowest rank.
    Cluster,
    /// Every rank on one node's `cores`, as `mpiexec` runs them on this machine; the cast
    /// constants are this node's device on all its cores, one process.
    SharedNode(SharedCores),
}

/// A node whose cores the ranks share (lavapipe's compute is the CPU's).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SharedCores {
    pub cores: usize,
    /// lavapipe's speed on all `cores` threads over one thread (measured by `bench scale`).
    pub thread_speedup: f64,
}

impl SharedCores {
    /// How many times longer a rank's casting takes among `ranks` ranks than the same work
    /// alone on the node's device.
    /// - Each rank's lavapipe runs ⌊cores / ranks⌋ threads, at least one (render_mpi sets
    ///   `LP_NUM_THREADS` so); a thread count between 1 and `cores` is given the speed-up
    ///   interpolated linearly.
    /// - MPICH's blocking calls poll, so a rank that has finished keeps its threads'
    ///   share of the cores until the frame ends: each thread gets cores / (all threads)
    ///   of a core when there are more threads than cores, whoever is still casting.
    pub fn slowdown(&self, ranks: usize) -> f64 {
        let cores = self.cores.max(1);
        let threads = (cores / ranks.max(1)).max(1);
        let speedup_of = |t: usize| {
            if cores == 1 {
                1.0
            } else {
                1.0 + (self.thread_speedup - 1.0) * (t - 1) as f64 / (cores - 1) as f64
            }
        };
        let share = (cores as f64 / (threads * ranks.max(1)) as f64).min(1.0);
        speedup_of(cores) / speedup_of(threads) / share
    }
}

/// The model's constants.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CostModel {
    pub cast: CastCost,
    /// Seconds per segment sorted and composited.
    pub per_segment: f64,
    pub network: Network,
}

impl CostModel {
    /// The frame's time with ranks placed as `placement`.
    pub fn frame_time(&self, frame: &FrameWork, placement: Placement) -> FrameTime {
        let net = &self.network;
        let ranks = frame.ranks.len().max(1);
        // The slowest rank's casting: on a shared node every rank casts slower by the
        // same factor, as the cores are shared to the frame's end.
        let slowdown = match placement {
            Placement::Cluster => 1.0,
            Placement::SharedNode(node) => node.slowdown(ranks),
        };
        let cast_phase = |work: &[RankWork]| -> f64 {
            slowdown
                * work
                    .iter()
                    .map(|r| self.cast.seconds(r))
                    .fold(0.0, f64::max)
        };
        let pilot = frame.pilot.as_ref().map_or(0.0, |p| {
            // Every part's band counts (u32), all-reduced in ⌈log₂ P⌉ rounds.
            let rounds = (ranks as f64).log2().ceil();
            let bytes = (frame.parts * crate::gpu::march::STEP_BANDS * 4) as u64;
            cast_phase(p) + rounds * net.message(1, bytes)
        });
        let slowest = |f: &dyn Fn(&RankWork) -> f64| frame.ranks.iter().map(f).fold(0.0, f64::max);
        let fetch = slowest(&|r| net.message(r.parts_fetched, r.bytes_fetched));
        let cast = cast_phase(&frame.ranks);
        let exchange = slowest(&|r| {
            let send = net.message(r.messages_sent, r.segments_sent * SEGMENT_BYTES);
            let receive = net.message(r.messages_received, r.segments_from_others * SEGMENT_BYTES);
            send.max(receive)
        });
        let composite = slowest(&|r| self.per_segment * r.segments_received as f64);
        FrameTime {
            pilot,
            fetch,
            cast,
            exchange,
            composite,
            total: pilot + fetch + cast + exchange + composite,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fit_recovers_constants_and_drops_negative_ones() {
        let truth = [2e-8, 5e-9, 1e-7, 3e-7, 4e-3, 9e-3];
        let samples: Vec<CastSample> = (0..40)
            .map(|i| {
                let x = [
                    1e6 * (1.0 + (i % 7) as f64),
                    3e6 * (1.0 + (i % 11) as f64),
                    1e4 * (1.0 + (i % 3) as f64),
                    5e3 * (1.0 + (i % 5) as f64),
                    (1 + i % 4) as f64,
                    (1 + i % 13) as f64,
                ];
                let y = (0..TERMS).map(|k| truth[k] * x[k]).sum();
                (x, y)
            })
            .collect();
        let fit = CastCost::fit(&samples).unwrap();
        for (got, want) in fit.constants().iter().zip(truth) {
            assert!((got - want).abs() < 1e-6 * want, "{got} vs {want}");
        }
        // A cost that falls with faces cannot be: the faces term goes, the rest stays ≥ 0.
        let falling: Vec<CastSample> = samples.iter().map(|(x, y)| (*x, y - 6e-7 * x[3])).collect();
        let fit = CastCost::fit(&falling).unwrap();
        assert_eq!(fit.per_face, 0.0);
        assert!(fit.constants().iter().all(|&c| c >= 0.0));
        assert!(CastCost::fit(&[]).is_none());
    }

    #[test]
    fn phases_add_and_placement_decides_casting() {
        let model = CostModel {
            cast: CastCost {
                per_step: 1e-6,
                per_lane_step: 0.0,
                per_start: 0.0,
                per_face: 0.0,
                per_task: 0.0,
                per_list: 0.0,
            },
            per_segment: 1e-7,
            network: Network {
                name: "test".into(),
                alpha: 1e-6,
                beta: 1e9,
                source: "test".into(),
            },
        };
        let rank = |steps, sent| RankWork {
            steps,
            segments_sent: sent,
            messages_sent: u64::from(sent > 0),
            segments_received: 10,
            ..Default::default()
        };
        let frame = FrameWork {
            ranks: vec![rank(1000, 100), rank(3000, 0)],
            parts: 2,
            pilot: None,
            tasks_stolen: 0,
            shared_lists: 0,
            shared_faces: 0,
        };
        let cluster = model.frame_time(&frame, Placement::Cluster);
        assert!((cluster.cast - 3e-3).abs() < 1e-12);
        assert!((cluster.exchange - (1e-6 + 3200.0 / 1e9)).abs() < 1e-15);
        assert!((cluster.composite - 1e-6).abs() < 1e-15);
        // Two ranks on two cores, lavapipe ×1.8 on two threads: each rank's one thread
        // has a core, the slowest rank casts 1.8× its time alone on the device.
        let node = |cores, thread_speedup| {
            Placement::SharedNode(SharedCores {
                cores,
                thread_speedup,
            })
        };
        let shared = model.frame_time(&frame, node(2, 1.8));
        assert!((shared.cast - 1.8 * 3e-3).abs() < 1e-12);
        // Four ranks on two cores: one thread each at half a core.
        let four = SharedCores {
            cores: 2,
            thread_speedup: 1.8,
        };
        assert!((four.slowdown(4) - 3.6).abs() < 1e-12);
        // One rank on the whole node is the device alone; 2 of 4 cores' threads get
        // the interpolated speed-up (1 + 2 · 1/3 of four threads' ×3).
        let wide = SharedCores {
            cores: 4,
            thread_speedup: 3.0,
        };
        assert!((wide.slowdown(1) - 1.0).abs() < 1e-12);
        assert!((wide.slowdown(2) - 3.0 / (1.0 + 2.0 / 3.0)).abs() < 1e-12);
        let sum =
            cluster.pilot + cluster.fetch + cluster.cast + cluster.exchange + cluster.composite;
        assert!((cluster.total - sum).abs() < 1e-15);
    }
}
