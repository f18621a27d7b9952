//! CPU twin of empty-space skipping (src/gpu/skip.rs, shaders/skip_*.wgsl): which tets a
//! transfer function can make visible, and the mesh arrays the march then sees — the
//! neighbours masked to the active sub-mesh and its locally exterior faces as the entry
//! faces. Every other twin (raster, march) runs unchanged on [`active_arrays`].
//!
//! **The rule.** A tet is *inactive* when τ is zero over the whole range [min s, max s]
//! of its four vertex values (f32, as uploaded): the field is linear inside a tet, so the
//! ray's s stays in that range and the tet adds nothing under either integrator. τ is
//! zero on [lo, hi] when the interval lies inside one of [`ZeroIntervals`]: the maximal
//! intervals where the exact scheme's TF table ([`TfTable::at`], piecewise linear,
//! clamped) *and* the fixed scheme's lookup table ([`TfLut::at`]) are both zero, each
//! finite end pulled in by [`EDGE_PAD`] of the TF's s-range so that the rounding of s
//! along a ray (an interpolation of the vertex values, within a few ulps of the range)
//! cannot reach past it. A ray that leaves active tets for inactive ones ends its
//! stretch there and re-enters through the next active face it meets, like a ray through
//! the forebody's cavity: the segments it skips add exactly zero either way.

use super::integrate::{TfLut, TfTable};
use crate::gpu::layout::ExteriorFaceGpu;
use crate::gpu::mesh_buffers::MeshArrays;
use crate::topology::{locally_exterior_faces, NO_NEIGHBOR};
use crate::transfer::TransferFunction;

/// How far each finite end of a zero interval is pulled in, relative to the TF's s-range.
pub const EDGE_PAD: f64 = 1e-5;

/// The s-intervals where τ is zero under both integrators, ascending and disjoint; ends
/// are ±`f32::MAX` where τ stays zero past the TF's first or last breakpoint.
#[derive(Debug, Clone, PartialEq)]
pub struct ZeroIntervals {
    pub intervals: Vec<[f32; 2]>,
}

/// Maximal runs of zero τ of a piecewise-linear function sampled at ascending `s` and
/// clamped past its ends.
fn zero_runs(s: &[f64], tau: &[f32]) -> Vec<[f64; 2]> {
    let n = s.len();
    let mut runs: Vec<[f64; 2]> = Vec::new();
    let mut k = 0;
    while k < n {
        if tau[k] != 0.0 {
            k += 1;
            continue;
        }
        let start = k;
        while k + 1 < n && tau[k + 1] == 0.0 {
            k += 1;
        }
        let lo = if start == 0 {
            f64::NEG_INFINITY
        } else {
            s[start]
        };
        let hi = if k == n - 1 { f64::INFINITY } else { s[k] };
        // A lone zero breakpoint inside the range is a point: nothing lies in it.
        if hi > lo {
            runs.push([lo, hi]);
        }
        k += 1;
    }
    runs
}

/// The intersection of two ascending, disjoint interval lists.
fn intersect(a: &[[f64; 2]], b: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let (mut i, mut j) = (0, 0);
    let mut out = Vec::new();
    while i < a.len() && j < b.len() {
        let lo = a[i][0].max(b[j][0]);
        let hi = a[i][1].min(b[j][1]);
        if hi > lo {
            out.push([lo, hi]);
        }
        if a[i][1] < b[j][1] {
            i += 1;
        } else {
            j += 1;
        }
    }
    out
}

impl ZeroIntervals {
    /// The zero intervals of `table` (and of its lookup table).
    pub fn of(table: &TfTable) -> Self {
        if table.s.is_empty() {
            // No TF: τ is zero everywhere.
            return Self {
                intervals: vec![[-f32::MAX, f32::MAX]],
            };
        }
        let exact_s: Vec<f64> = table.s.iter().map(|&s| s as f64).collect();
        let exact_tau: Vec<f32> = table.rgbt.iter().map(|q| q[3]).collect();
        let lut = TfLut::new(table);
        let lut_s: Vec<f64> = (0..lut.values.len())
            .map(|i| lut.s0 as f64 + i as f64 / lut.per_unit as f64)
            .collect();
        let lut_tau: Vec<f32> = lut.values.iter().map(|q| q[3]).collect();
        let both = intersect(
            &zero_runs(&exact_s, &exact_tau),
            &zero_runs(&lut_s, &lut_tau),
        );
        let range = (exact_s[exact_s.len() - 1] - exact_s[0]).max(f64::MIN_POSITIVE);
        let pad = EDGE_PAD * range;
        let intervals = both
            .into_iter()
            .filter_map(|[lo, hi]| {
                let lo = if lo.is_finite() { lo + pad } else { lo };
                let hi = if hi.is_finite() { hi - pad } else { hi };
                (hi > lo)
                    .then(|| [lo, hi].map(|x| x.clamp(-f32::MAX as f64, f32::MAX as f64) as f32))
            })
            .collect();
        Self { intervals }
    }

    /// What the device holds: the intervals, or one empty `[1, 0]` when there are none.
    pub fn device_words(&self) -> Vec<[f32; 2]> {
        if self.intervals.is_empty() {
            vec![[1.0, 0.0]]
        } else {
            self.intervals.clone()
        }
    }

    /// Whether τ can be non-zero in a tet with these vertex values (skip_active.wgsl).
    pub fn is_active(&self, s: [f32; 4]) -> bool {
        let lo = s[0].min(s[1]).min(s[2].min(s[3]));
        let hi = s[0].max(s[1]).max(s[2].max(s[3]));
        let below = self.intervals.partition_point(|iv| iv[0] <= lo);
        !(below > 0 && hi <= self.intervals[below - 1][1])
    }
}

/// `tf`'s colours with τ zero below the field value that a `share` of the tets stay
/// under (each tet's largest vertex value) and rising linearly from there to `tf`'s
/// largest τ (at least 1) at the field's top: a TF under which about that share of the
/// tets is inactive (the skipping bench and tests).
pub fn tf_hiding(
    tets: &[[u32; 4]],
    field: &[f64],
    tf: &TransferFunction,
    share: f64,
) -> TransferFunction {
    let mut highest: Vec<f64> = tets
        .iter()
        .map(|t| {
            t.iter()
                .map(|&v| field[v as usize])
                .fold(f64::MIN, f64::max)
        })
        .collect();
    highest.sort_by(f64::total_cmp);
    let n = highest.len();
    let cut = highest[((n as f64 * share) as usize).min(n.saturating_sub(1))];
    let top = highest[n - 1];
    let top = if top > cut { top } else { cut + 1.0 };
    TransferFunction {
        color: tf.color.clone(),
        tau: vec![(cut, 0.0), (top, tf.max_tau().max(1.0))],
    }
}

/// The active flag of every tet of `arrays`.
pub fn active_tets(arrays: &MeshArrays, zero: &ZeroIntervals) -> Vec<bool> {
    arrays
        .tets
        .iter()
        .map(|tet| zero.is_active(tet.map(|v| arrays.points[v as usize][3])))
        .collect()
}

/// The arrays the march sees with skipping: neighbours kept only between active tets,
/// and the active sub-mesh's locally exterior faces as the exterior faces, in slot
/// order (skip_count.wgsl + skip_compact.wgsl).
pub fn active_arrays(arrays: &MeshArrays, zero: &ZeroIntervals) -> MeshArrays {
    let active = active_tets(arrays, zero);
    let inside = |t: u32| active[t as usize];
    let neighbors = arrays
        .neighbors
        .iter()
        .enumerate()
        .map(|(t, across)| {
            across.map(|n| {
                if inside(t as u32) && n != NO_NEIGHBOR && inside(n) {
                    n
                } else {
                    NO_NEIGHBOR
                }
            })
        })
        .collect();
    let exterior_faces = locally_exterior_faces(&arrays.tets, &arrays.neighbors, inside)
        .iter()
        .map(ExteriorFaceGpu::of)
        .collect();
    MeshArrays {
        neighbors,
        exterior_faces,
        ..arrays.clone()
    }
}

/// The most locally exterior faces any set of active tets can have: every exterior face,
/// one side of every interior face shared both ways, both sides of any other.
pub fn face_capacity(arrays: &MeshArrays) -> u64 {
    let mut capacity = 0u64;
    for (t, across) in arrays.neighbors.iter().enumerate() {
        for &n in across {
            let mutual = n != NO_NEIGHBOR && arrays.neighbors[n as usize].contains(&(t as u32));
            // A mutual pair is counted once, from its lower tet.
            if !mutual || (t as u32) < n {
                capacity += 1;
            }
        }
    }
    capacity
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(points: &[(f64, f64)]) -> TfTable {
        TfTable::new(&TransferFunction {
            color: vec![(0.0, [1.0, 1.0, 1.0])],
            tau: points.to_vec(),
        })
    }

    #[test]
    fn zero_runs_are_maximal_and_clamped_past_the_ends() {
        let runs = zero_runs(&[0.0, 1.0, 2.0, 3.0, 4.0], &[0.0, 0.0, 1.0, 0.0, 0.0]);
        assert_eq!(runs, vec![[f64::NEG_INFINITY, 1.0], [3.0, f64::INFINITY]]);
        // A lone zero inside is a point.
        assert!(zero_runs(&[0.0, 1.0, 2.0], &[1.0, 0.0, 1.0]).is_empty());
    }

    #[test]
    fn a_tet_is_inactive_only_inside_a_zero_interval() {
        // τ = 0 below 0.25, a ramp to 1 at 0.5, zero again from 0.75.
        let zero = ZeroIntervals::of(&table(&[
            (0.0, 0.0),
            (0.25, 0.0),
            (0.5, 1.0),
            (0.75, 0.0),
            (1.0, 0.0),
        ]));
        assert_eq!(zero.intervals.len(), 2, "{zero:?}");
        assert!(!zero.is_active([0.0, 0.1, 0.2, 0.2]));
        assert!(!zero.is_active([-5.0, 0.1, 0.2, 0.2]), "clamped below");
        assert!(!zero.is_active([0.8, 0.9, 7.0, 0.8]), "clamped above");
        assert!(zero.is_active([0.2, 0.1, 0.26, 0.2]), "reaches the ramp");
        assert!(zero.is_active([0.1, 0.1, 0.9, 0.1]), "spans the ramp");
        assert!(zero.is_active([0.3, 0.3, 0.3, 0.3]));
        // The ends are pulled in: a tet touching 0.25 exactly stays active.
        assert!(zero.is_active([0.25, 0.1, 0.1, 0.1]));
    }

    #[test]
    fn a_tf_with_no_zero_keeps_every_tet() {
        let zero = ZeroIntervals::of(&table(&[(0.0, 0.1), (1.0, 1.0)]));
        assert!(zero.intervals.is_empty());
        assert_eq!(zero.device_words(), vec![[1.0, 0.0]]);
        assert!(zero.is_active([0.5; 4]));
        assert!(zero.is_active([-1e30, 0.0, 1.0, 1e30]));
    }
}
