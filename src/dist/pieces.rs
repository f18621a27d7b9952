//! What ranks that each read their own piece of a `.pvtu` (src/partition/pieces.rs)
//! agree on without any of them holding the whole mesh: whether all could read, the
//! whole mesh's extent (hence its `PartGlobals`, the same bits as in one process), the
//! field's range, and which rank's piece holds a perspective eye.

use crate::gpu::renderer::PartGlobals;
use crate::gpu::twin::entries::EyeStart;
use crate::partition::pieces::Extent;
use glam::DVec3;
use mpi::collective::SystemOperation;
use mpi::topology::SimpleCommunicator;
use mpi::traits::*;

/// Whether `ok` on every rank.
pub fn all_ok(world: &SimpleCommunicator, ok: bool) -> bool {
    let mut all = 0u8;
    world.all_reduce_into(&u8::from(ok), &mut all, SystemOperation::min());
    all == 1
}

/// The pieces' extents combined ([`Extent::combine`] over the ranks: exact).
pub fn reduce_extent(world: &SimpleCommunicator, mine: Extent) -> Extent {
    let (mut lo, mut hi, mut tets) = ([0.0f64; 3], [0.0f64; 3], 0u64);
    world.all_reduce_into(&mine.lo.to_array()[..], &mut lo[..], SystemOperation::min());
    world.all_reduce_into(&mine.hi.to_array()[..], &mut hi[..], SystemOperation::max());
    world.all_reduce_into(&mine.tets, &mut tets, SystemOperation::sum());
    Extent {
        lo: DVec3::from_array(lo),
        hi: DVec3::from_array(hi),
        tets,
    }
}

/// The whole mesh's globals from the pieces' extents.
pub fn reduce_globals(world: &SimpleCommunicator, mine: Extent) -> (Extent, PartGlobals) {
    let whole = reduce_extent(world, mine);
    let globals = PartGlobals::of_bounds(whole.lo, whole.hi, whole.tets as usize);
    (whole, globals)
}

/// The (min, max) of every rank's (min, max).
pub fn reduce_range(world: &SimpleCommunicator, (lo, hi): (f64, f64)) -> (f64, f64) {
    let (mut min, mut max) = (0.0, 0.0);
    world.all_reduce_into(&lo, &mut min, SystemOperation::min());
    world.all_reduce_into(&hi, &mut max, SystemOperation::max());
    (min, max)
}

/// The largest of every rank's `seconds` (the time until the slowest rank was done).
pub fn slowest(world: &SimpleCommunicator, seconds: f64) -> f64 {
    let mut max = 0.0;
    world.all_reduce_into(&seconds, &mut max, SystemOperation::max());
    max
}

/// The eye start of the lowest rank whose piece holds the eye (`mine`: this rank's, in
/// its own piece), as `(rank, start)` on every rank: exactly one part starts a segment
/// at the eye, even when it lies on a face two pieces share.
pub fn first_eye(world: &SimpleCommunicator, mine: Option<EyeStart>) -> Option<(u32, EyeStart)> {
    let words = match mine {
        Some(e) => [1, e.tet, e.s.to_bits()],
        None => [0; 3],
    };
    let mut all = vec![0u32; 3 * world.size() as usize];
    world.all_gather_into(&words[..], &mut all[..]);
    all.chunks_exact(3)
        .enumerate()
        .find(|(_, w)| w[0] == 1)
        .map(|(rank, w)| {
            (
                rank as u32,
                EyeStart {
                    tet: w[1],
                    s: f32::from_bits(w[2]),
                },
            )
        })
}
