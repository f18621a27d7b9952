//! A partition's per-part counters from a frame's trace ([`super::trace::FrameTrace`]),
//! as the GPU counts them when each part is cast on its own: a part's tet steps are the
//! steps in its tets, and its starts (segments) are the stretches of consecutive steps
//! in it, one per entry through a face of the part (exterior, cut or active-set
//! boundary) plus the eye's. Both are kept per image row, so that any run of rows a
//! task casts (src/balance/dynamic.rs) and the rank that owns a row's pixels
//! (src/composite/ownership.rs) can be counted.

use super::trace::FrameTrace;
use crate::gpu::march::{BandSteps, STEP_BANDS};
use crate::gpu::twin::march::STRETCH_START;
use crate::topology::{Topology, NO_NEIGHBOR};

/// Pixels a CPU device marches in lock step: llvmpipe runs a workgroup's invocations
/// 8 at a time in AVX2's 8 f32 lanes, and a group of lanes loops until its longest ray
/// is done. (A GPU's warp is 32 or 64 wide.)
pub const LANES: usize = 8;

/// Per part and row: tet steps, lane steps and starts.
#[derive(Debug, Clone)]
pub struct PartWork {
    pub parts: usize,
    pub height: u32,
    /// `steps[k · height + j]`: part k's steps in row j.
    pub steps: Vec<u32>,
    /// Part k's steps in row j as the lanes pay for them: for each run of [`LANES`]
    /// pixels (aligned in the image's pixel order, as the march's workgroups take
    /// them), LANES × the most steps any of them takes in the part.
    pub lane_steps: Vec<u32>,
    pub starts: Vec<u32>,
}

impl PartWork {
    /// The counters of the parts `part_of` (one per tet) over `trace`.
    pub fn of(trace: &FrameTrace, part_of: &[u32], parts: usize) -> Self {
        let (w, h) = (trace.width as usize, trace.height as usize);
        let mut steps = vec![0u32; parts * h];
        let mut lane_steps = vec![0u32; parts * h];
        let mut starts = vec![0u32; parts * h];
        // Per part: the most steps one pixel of the current lane group took in it.
        let mut group_max: Vec<(u32, u32)> = Vec::new();
        let mut pixel_steps: Vec<(u32, u32)> = Vec::new();
        let pixels = w * h;
        for p in 0..pixels {
            let j = p / w.max(1);
            let mut last = u32::MAX;
            pixel_steps.clear();
            for &t in trace.pixel(p) {
                if t == STRETCH_START {
                    last = u32::MAX;
                    continue;
                }
                let k = part_of[t as usize];
                let at = k as usize * h + j;
                steps[at] += 1;
                if k != last {
                    starts[at] += 1;
                    last = k;
                }
                match pixel_steps.iter_mut().find(|(part, _)| *part == k) {
                    Some((_, n)) => *n += 1,
                    None => pixel_steps.push((k, 1)),
                }
            }
            for &(k, n) in &pixel_steps {
                match group_max.iter_mut().find(|(part, _)| *part == k) {
                    Some((_, most)) => *most = (*most).max(n),
                    None => group_max.push((k, n)),
                }
            }
            // A group ends every LANES pixels, and at the image's end; its row is
            // its last pixel's (rows a multiple of LANES wide never share a group).
            if (p + 1) % LANES == 0 || p + 1 == pixels {
                for &(k, most) in &group_max {
                    lane_steps[k as usize * h + j] += LANES as u32 * most;
                }
                group_max.clear();
            }
        }
        Self {
            parts,
            height: trace.height,
            steps,
            lane_steps,
            starts,
        }
    }

    pub fn row_steps(&self, part: usize) -> &[u32] {
        let h = self.height as usize;
        &self.steps[part * h..(part + 1) * h]
    }

    pub fn row_lane_steps(&self, part: usize) -> &[u32] {
        let h = self.height as usize;
        &self.lane_steps[part * h..(part + 1) * h]
    }

    pub fn row_starts(&self, part: usize) -> &[u32] {
        let h = self.height as usize;
        &self.starts[part * h..(part + 1) * h]
    }

    /// Part k's steps by band of rows, as the march counts them.
    pub fn band_steps(&self, part: usize) -> BandSteps {
        let mut bands = BandSteps::default();
        let h = self.height as usize;
        for (j, &s) in self.row_steps(part).iter().enumerate() {
            bands.0[j * STEP_BANDS / h] += s;
        }
        bands
    }

    pub fn part_steps(&self, part: usize) -> u64 {
        self.row_steps(part).iter().map(|&s| s as u64).sum()
    }
}

/// What each part is, whatever the view: its exterior faces (faces with no neighbour in
/// the part: the count `faces_tested` adds per rank and part cast, as
/// src/cli/render_parts.rs does) and its size on the wire when a rank fetches it (32 B
/// per point, 16 B per tet, as the MPI scatter sends it).
#[derive(Debug, Clone)]
pub struct PartShape {
    pub faces: Vec<u64>,
    pub bytes: Vec<u64>,
}

impl PartShape {
    /// The shape of the parts `part_of` of a mesh with `tets` (vertex ids) and
    /// `topology`.
    pub fn of(tets: &[[u32; 4]], topology: &Topology, part_of: &[u32], parts: usize) -> Self {
        let mut faces = vec![0u64; parts];
        let mut tet_count = vec![0u64; parts];
        let mut points: Vec<Vec<u32>> = vec![Vec::new(); parts];
        for (t, tet) in tets.iter().enumerate() {
            let k = part_of[t] as usize;
            tet_count[k] += 1;
            points[k].extend_from_slice(tet);
            for &n in &topology.neighbors[t] {
                let inside = n != NO_NEIGHBOR && part_of[n as usize] as usize == k;
                faces[k] += u64::from(!inside);
            }
        }
        let bytes = points
            .iter_mut()
            .zip(&tet_count)
            .map(|(p, &n)| {
                p.sort_unstable();
                p.dedup();
                32 * p.len() as u64 + 16 * n
            })
            .collect();
        Self { faces, bytes }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn steps_and_starts_follow_part_changes() {
        // One row of two pixels: tets 0 1 2 | 3 (a new stretch) and nothing.
        let trace = FrameTrace {
            width: 2,
            height: 1,
            offsets: vec![0, 6, 6],
            path: vec![STRETCH_START, 0, 1, 2, STRETCH_START, 3],
        };
        // Tets 0, 2, 3 in part 0; 1 in part 1: part 0 is entered three times.
        let work = PartWork::of(&trace, &[0, 1, 0, 0], 2);
        assert_eq!(work.row_steps(0), [3]);
        assert_eq!(work.row_starts(0), [3]);
        assert_eq!(work.row_steps(1), [1]);
        assert_eq!(work.row_starts(1), [1]);
        assert_eq!(work.band_steps(0).0.iter().sum::<u32>(), 3);
        assert_eq!(work.part_steps(1), 1);
        // Both pixels in one lane group: the longest pixel's steps, LANES times.
        assert_eq!(work.row_lane_steps(0), [3 * LANES as u32]);
        assert_eq!(work.row_lane_steps(1), [LANES as u32]);
    }
}
