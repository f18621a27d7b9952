//! MPI ping-pong between ranks 0 and 1 (`tetcast bench pingpong` under `mpiexec -n 2`):
//! the half round trip of each message size, and the postal model's latency α and
//! bandwidth β fitted to them (src/simulate/cost.rs uses them).
//!
//! α is the median half round trip of the smallest message; 1/β is the least-squares
//! slope of the half round trip against size over the sizes from 64 KiB up, where the
//! latency no longer dominates.

use mpi::topology::SimpleCommunicator;
use mpi::traits::*;
use serde::Serialize;
use std::time::Instant;

/// The sizes timed, bytes: 8 B to 2 MiB by powers of 4.
pub const SIZES: [usize; 10] = [8, 32, 128, 512, 2048, 8192, 32768, 131072, 524288, 2097152];

/// One size's median half round trip.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct PingPongPoint {
    pub bytes: usize,
    pub seconds: f64,
}

/// The measured points and the fitted α (s) and β (bytes/s).
#[derive(Debug, Clone, Serialize)]
pub struct PingPong {
    pub points: Vec<PingPongPoint>,
    pub alpha: f64,
    pub beta: f64,
}

/// Runs the ping-pong on `world` (ranks 0 and 1; any others only wait): `repeats`
/// round trips per size after a few warm-up ones. Rank 0 gets the result.
pub fn ping_pong(world: &SimpleCommunicator, repeats: usize) -> Option<PingPong> {
    let rank = world.rank();
    let mut points = Vec::new();
    for &bytes in &SIZES {
        let mut buffer = vec![0u8; bytes];
        // Fewer trips for the largest sizes, which take long and vary little.
        let trips = (repeats * 8192 / bytes.max(8192)).max(5);
        let mut halves = Vec::with_capacity(trips);
        for trip in 0..trips + 3 {
            world.barrier();
            let start = Instant::now();
            if rank == 0 {
                world.process_at_rank(1).send(&buffer[..]);
                world.process_at_rank(1).receive_into(&mut buffer[..]);
            } else if rank == 1 {
                world.process_at_rank(0).receive_into(&mut buffer[..]);
                world.process_at_rank(0).send(&buffer[..]);
            }
            if trip >= 3 {
                halves.push(start.elapsed().as_secs_f64() / 2.0);
            }
        }
        halves.sort_by(f64::total_cmp);
        points.push(PingPongPoint {
            bytes,
            seconds: halves[halves.len() / 2],
        });
    }
    (rank == 0).then(|| fit(points))
}

/// α and β of the points (module doc).
pub fn fit(points: Vec<PingPongPoint>) -> PingPong {
    let alpha = points.first().map_or(0.0, |p| p.seconds);
    let large: Vec<&PingPongPoint> = points.iter().filter(|p| p.bytes >= 65536).collect();
    let n = large.len() as f64;
    let mean_x = large.iter().map(|p| p.bytes as f64).sum::<f64>() / n;
    let mean_y = large.iter().map(|p| p.seconds).sum::<f64>() / n;
    let sxy: f64 = large
        .iter()
        .map(|p| (p.bytes as f64 - mean_x) * (p.seconds - mean_y))
        .sum();
    let sxx: f64 = large
        .iter()
        .map(|p| (p.bytes as f64 - mean_x).powi(2))
        .sum();
    let slope = if sxx > 0.0 { sxy / sxx } else { f64::NAN };
    PingPong {
        points,
        alpha,
        beta: 1.0 / slope,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fit_reads_latency_and_bandwidth() {
        let (alpha, beta) = (2e-6, 5e9);
        let points = SIZES
            .iter()
            .map(|&bytes| PingPongPoint {
                bytes,
                seconds: alpha + bytes as f64 / beta,
            })
            .collect();
        let fit = fit(points);
        assert!((fit.alpha - (alpha + 8.0 / beta)).abs() < 1e-15);
        assert!((fit.beta - beta).abs() < 1e-6 * beta);
    }
}
