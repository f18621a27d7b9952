//! Recursive coordinate bisection of tet centroids: split the box of a set's centroids
//! across its longest axis at the (weighted) point that gives each side its share of
//! the parts, and recurse. Any P: a set meant for k parts splits ⌊k/2⌋ : ⌈k/2⌉.
//!
//! Every cut sits where the cumulative weight, counted over the parts before it, comes
//! nearest to `i · W / P` for the cut's global part index `i`. With unit weights the
//! parts so hold round((i + 1)·n/P) − round(i·n/P) tets: ⌊n/P⌋ or ⌈n/P⌉, within one
//! of equal. Ties in a coordinate go by tet index, so the result is deterministic.
//! Unit weights need only a selection per split (linear time); weights need a sort.

use crate::mesh::TetMesh;
use glam::DVec3;
use rayon::prelude::*;

/// Part of each tet; `parts` ≥ 1 and ≤ tets, and `weights` checked, by the caller.
pub fn partition(mesh: &TetMesh, parts: usize, weights: Option<&[i32]>) -> Vec<u32> {
    let centroids: Vec<DVec3> = (0..mesh.tets.len())
        .into_par_iter()
        .map(|t| mesh.tet_points(t).iter().sum::<DVec3>() / 4.0)
        .collect();
    let weight = |t: u32| weights.map_or(1, |w| w[t as usize].max(0) as u64);
    let total: u64 = (0..mesh.tets.len() as u32).map(weight).sum();
    let mut order: Vec<u32> = (0..mesh.tets.len() as u32).collect();
    let mut part_of = vec![0u32; mesh.tets.len()];
    let problem = Problem {
        centroids: &centroids,
        weight: &weight,
        total,
        parts: parts as u64,
        unit_weights: weights.is_none(),
    };
    problem.split(&mut order, 0, parts, 0, &mut part_of);
    part_of
}

struct Problem<'a, W: Fn(u32) -> u64> {
    centroids: &'a [DVec3],
    weight: &'a W,
    /// Total weight of all tets, W.
    total: u64,
    /// P.
    parts: u64,
    /// Every weight is 1 (no weights given).
    unit_weights: bool,
}

impl<W: Fn(u32) -> u64 + Sync> Problem<'_, W> {
    /// Assigns the tets in `set` to parts `first..first + k`; `before` is the weight of
    /// the tets in parts before `first`.
    fn split(&self, set: &mut [u32], first: usize, k: usize, before: u64, part_of: &mut [u32]) {
        if k == 1 {
            for &t in set.iter() {
                part_of[t as usize] = first as u32;
            }
            return;
        }
        let k_left = k / 2;
        let axis = self.longest_axis(set);
        let centroids = self.centroids;
        let key = |&a: &u32, &b: &u32| {
            centroids[a as usize][axis]
                .total_cmp(&centroids[b as usize][axis])
                .then(a.cmp(&b))
        };
        let boundary = (first + k_left) as u64;
        let cut = if self.unit_weights {
            // The cut depends only on the count, so a selection (linear time) puts the
            // `cut` smallest on the left; no full sort is needed.
            let cut = self.cut(set, boundary, k_left, k - k_left, before);
            set.select_nth_unstable_by(cut, key);
            cut
        } else {
            if set.len() > 4096 {
                set.par_sort_unstable_by(key);
            } else {
                set.sort_unstable_by(key);
            }
            self.cut(set, boundary, k_left, k - k_left, before)
        };
        let left_weight: u64 = set[..cut].iter().map(|&t| (self.weight)(t)).sum();
        let (left, right) = set.split_at_mut(cut);
        self.split(left, first, k_left, before, part_of);
        self.split(
            right,
            first + k_left,
            k - k_left,
            before + left_weight,
            part_of,
        );
    }

    /// The axis (0, 1, 2) along which the set's centroids spread most; the lowest on ties.
    fn longest_axis(&self, set: &[u32]) -> usize {
        let (lo, hi) = set.iter().fold(
            (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
            |(lo, hi), &t| {
                let c = self.centroids[t as usize];
                (lo.min(c), hi.max(c))
            },
        );
        let extent = hi - lo;
        let mut axis = 0;
        for a in 1..3 {
            if extent[a] > extent[axis] {
                axis = a;
            }
        }
        axis
    }

    /// The number of tets of the sorted `set` that go left: the one that brings the
    /// cumulative weight `before + Σ` nearest to `boundary · W / P` (the smaller on
    /// ties), kept within `[min_left, len − min_right]` so no part comes out empty.
    fn cut(
        &self,
        set: &[u32],
        boundary: u64,
        min_left: usize,
        min_right: usize,
        before: u64,
    ) -> usize {
        // Compare P · cumulative with boundary · W exactly, in integers.
        let target = u128::from(boundary) * u128::from(self.total);
        let distance =
            |cumulative: u64| (u128::from(cumulative) * u128::from(self.parts)).abs_diff(target);
        let (lo, hi) = (min_left, set.len() - min_right);
        let mut cumulative = before + set[..lo].iter().map(|&t| (self.weight)(t)).sum::<u64>();
        let (mut best, mut best_distance) = (lo, distance(cumulative));
        for (s, &t) in set.iter().enumerate().take(hi).skip(lo) {
            cumulative += (self.weight)(t);
            let d = distance(cumulative);
            if d < best_distance {
                (best, best_distance) = (s + 1, d);
            } else if d > best_distance {
                // The distance falls to the target and rises after it.
                break;
            }
        }
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::generate::{generate, GridParams, MeshKind};

    fn counts(part_of: &[u32], parts: usize) -> Vec<usize> {
        let mut c = vec![0; parts];
        for &p in part_of {
            c[p as usize] += 1;
        }
        c
    }

    #[test]
    fn unit_weights_give_counts_within_one() {
        let mesh = generate(&GridParams::new(MeshKind::Kuhn, [4, 3, 2])).unwrap();
        let n = mesh.tets.len();
        for parts in 1..=n {
            let c = counts(&partition(&mesh, parts, None), parts);
            let (lo, hi) = (n / parts, n.div_ceil(parts));
            assert!(c.iter().all(|&x| x >= lo && x <= hi), "P={parts}: {c:?}");
        }
    }

    #[test]
    fn first_split_is_across_the_longest_axis() {
        // 4 × 1 × 1 cells: two parts are the halves x < 2 and x > 2.
        let mut params = GridParams::new(MeshKind::Kuhn, [4, 1, 1]);
        params.bounds = (DVec3::ZERO, DVec3::new(4.0, 1.0, 1.0));
        let mesh = generate(&params).unwrap();
        let part_of = partition(&mesh, 2, None);
        for (t, &p) in part_of.iter().enumerate() {
            let x = mesh.tet_points(t).iter().map(|q| q.x).sum::<f64>() / 4.0;
            assert_eq!(p, u32::from(x > 2.0), "tet {t} at x {x}");
        }
    }

    #[test]
    fn weights_move_the_cut() {
        let mesh = generate(&GridParams::new(MeshKind::Kuhn, [2, 1, 1])).unwrap();
        // Heavy tets on the low-x side: the low side gets fewer of them.
        let weights: Vec<i32> = (0..mesh.tets.len())
            .map(|t| {
                let x = mesh.tet_points(t).iter().map(|q| q.x).sum::<f64>() / 4.0;
                if x < 0.5 {
                    3
                } else {
                    1
                }
            })
            .collect();
        let part_of = partition(&mesh, 2, Some(&weights));
        let c = counts(&part_of, 2);
        let w: Vec<i32> = (0..2)
            .map(|p| {
                (0..mesh.tets.len())
                    .filter(|&t| part_of[t] == p)
                    .map(|t| weights[t])
                    .sum()
            })
            .collect();
        assert_eq!(w, [12, 12], "counts {c:?}");
    }
}
