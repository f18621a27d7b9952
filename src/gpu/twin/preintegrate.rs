//! `Preintegrated`: one table lookup per tet segment instead of integrating the TF's
//! pieces. The table holds, for a segment whose field runs linearly from s_f (front) to
//! s_b (back) over length l, its exact integral (the `Exact` integrator's, so the
//! table is only as wrong as its interpolation) as an effective colour C̄ and a mean
//! extinction τ̄: the segment adds depth D = τ̄ l and emission C̄ (1 − e^{−D}).
//!
//! Why this table: Engel, Kraus & Ertl (2001) tabulate (s_f, s_b) for one slab length;
//! a tet mesh has every length, so the length is the third axis, as in Röttger, Kraus &
//! Ertl (2000). Moreland & Angel's partial pre-integration (2004) is independent of the
//! TF but still splits each segment at the TF's breakpoints, which is what `Exact`
//! already does with a series per piece; the point of a table here is a fixed cost per
//! step whatever the TF. C̄ (not the emission) is stored because it stays in [0, 1] and
//! smooth in l, from the τ-weighted mean colour at l → 0 to the front's colour for a
//! thick segment.
//!
//! Layout (the GPU's 3-D texture, x fastest): x = s_f, y = s_b, both `size` samples
//! from `s0` at `per_unit` samples per unit s over the field's and the TF's range
//! together (so no segment's s is clamped); z = length, `lengths` samples at
//! l = l_max (k / (lengths − 1))², denser at short lengths where C̄ changes fastest
//! relative to l, l_max the mesh's longest tet edge (no segment in a tet is longer).
//! Lookup: trilinear in (x, y, √(l / l_max)). The accuracy knob is `size`
//! (`--table-size`); `lengths` = max(size / 4, 8).

use super::integrate::{
    exact_segment, table_cell, thin_absorbed, Composite, TfCursor, TfTable, THIN_DEPTH,
};
use crate::gpu::mesh_buffers::MeshArrays;
use glam::Vec3;

/// `--table-size` when not given: 128² × 32 entries, 8 MiB on the device.
pub const DEFAULT_TABLE_SIZE: u32 = 128;
/// The sizes `--table-size` accepts: the 3-D texture copy needs rows of at least 256
/// bytes (16 samples), and 256 (64 MiB) is well inside one binding.
pub const TABLE_SIZES: std::ops::RangeInclusive<u32> = 16..=256;

/// The length of a table's k = 0 samples, as a fraction of l_max: C̄ has a limit at
/// l → 0 (the τ-weighted mean colour) but the division by 1 − e^{−D} does not, so the
/// shortest sample is short but not zero.
const SHORTEST: f32 = 1e-6;

/// Where a table samples: its s axis and its length axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TableLayout {
    /// Samples per s axis.
    pub size: u32,
    /// Samples along the length.
    pub lengths: u32,
    /// s of sample 0 and samples per unit s.
    pub s0: f32,
    pub per_unit: f32,
    /// The longest length sampled (world units, mesh-local f32).
    pub l_max: f32,
}

/// What a table's layout needs of the mesh, view-independent and TF-independent: the
/// field's range and the longest tet edge. Computed once per mesh (it walks every tet),
/// so that a TF change or a new table size costs no pass over the mesh.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeshExtent {
    pub s_min: f32,
    pub s_max: f32,
    pub l_max: f32,
}

impl MeshExtent {
    pub fn of(arrays: &MeshArrays) -> Self {
        let finite = arrays.scalars.iter().copied().filter(|s| s.is_finite());
        let s_min = finite.clone().fold(f32::INFINITY, f32::min);
        let s_max = finite.fold(f32::NEG_INFINITY, f32::max);
        let mut l_max = 0.0f32;
        for tet in &arrays.tets {
            let p = tet.map(|v| {
                let q = arrays.points[v as usize];
                Vec3::new(q[0], q[1], q[2])
            });
            for a in 0..4 {
                for b in a + 1..4 {
                    l_max = l_max.max(p[a].distance(p[b]));
                }
            }
        }
        Self {
            s_min,
            s_max,
            l_max,
        }
    }
}

impl TableLayout {
    /// The table of `size` samples per s axis for a mesh of `extent` under `tf`.
    pub fn new(extent: MeshExtent, tf: &TfTable, size: u32) -> Self {
        let finite = tf.s.iter().copied().filter(|s| s.is_finite());
        let mut lo = finite.clone().fold(extent.s_min, f32::min);
        let mut hi = finite.fold(extent.s_max, f32::max);
        if lo > hi {
            (lo, hi) = (0.0, 1.0);
        }
        if hi <= lo {
            hi = lo + 1.0;
        }
        Self {
            size,
            lengths: (size / 4).max(8),
            s0: lo,
            per_unit: ((size - 1) as f64 / (hi as f64 - lo as f64)) as f32,
            l_max: if extent.l_max > 0.0 {
                extent.l_max
            } else {
                1.0
            },
        }
    }

    /// Entries of the table.
    pub fn entries(&self) -> usize {
        (self.size as usize).pow(2) * self.lengths as usize
    }

    /// (s_f, s_b, l) of sample (i, j, k), as the build shader computes them.
    pub fn sample(&self, i: u32, j: u32, k: u32) -> (f32, f32, f32) {
        let u = k as f32 / (self.lengths - 1) as f32;
        let l = self.l_max * (u * u).max(SHORTEST);
        (
            self.s0 + i as f32 / self.per_unit,
            self.s0 + j as f32 / self.per_unit,
            l,
        )
    }
}

/// One entry: the exact segment's C̄ (r, g, b) and τ̄ = D / l.
pub fn entry(tf: &TfTable, (sf, sb, l): (f32, f32, f32)) -> [f32; 4] {
    let mut acc = Composite::default();
    if !tf.s.is_empty() {
        let mut cursor = TfCursor::at(tf, sf);
        exact_segment(tf, &mut cursor, (0.0, l), (sf, sb), (0.0, l), &mut acc);
    }
    // 1 − e^{−D} as the march computes it (the series for thin D: the GPU's expm1 is
    // too coarse at the k = 0 samples' depths, ~1e-8).
    let d = acc.depth;
    let absorbed = if d <= THIN_DEPTH {
        thin_absorbed(d)
    } else {
        1.0 - (-d).exp()
    };
    let c = if absorbed > 0.0 {
        acc.rgb / absorbed
    } else {
        Vec3::ZERO
    };
    [c.x, c.y, c.z, acc.depth / l]
}

/// The table on the host (the build shader's twin).
#[derive(Debug, Clone, PartialEq)]
pub struct PreintegratedTable {
    pub layout: TableLayout,
    /// Index (k · size + j) · size + i.
    pub values: Vec<[f32; 4]>,
}

impl PreintegratedTable {
    pub fn new(tf: &TfTable, layout: TableLayout) -> Self {
        let n = layout.size;
        let mut values = Vec::with_capacity(layout.entries());
        for k in 0..layout.lengths {
            for j in 0..n {
                for i in 0..n {
                    values.push(entry(tf, layout.sample(i, j, k)));
                }
            }
        }
        Self { layout, values }
    }

    /// (C̄, τ̄) of a segment, trilinear between samples (march.wgsl preint_lookup).
    pub fn lookup(&self, sf: f32, sb: f32, l: f32) -> [f32; 4] {
        let t = &self.layout;
        let axis = |x: f32, count: u32| {
            let (i, w) = table_cell(x, count as usize);
            (i as u32, w)
        };
        let (i, wx) = axis((sf - t.s0) * t.per_unit, t.size);
        let (j, wy) = axis((sb - t.s0) * t.per_unit, t.size);
        let u = (l / t.l_max).clamp(0.0, 1.0).sqrt();
        let (k, wz) = axis(u * (t.lengths - 1) as f32, t.lengths);
        let at = |i: u32, j: u32, k: u32| self.values[((k * t.size + j) * t.size + i) as usize];
        let lerp =
            |a: [f32; 4], b: [f32; 4], w: f32| [0, 1, 2, 3].map(|c| a[c] + w * (b[c] - a[c]));
        let plane = |k: u32| {
            let near = lerp(at(i, j, k), at(i + 1, j, k), wx);
            let far = lerp(at(i, j + 1, k), at(i + 1, j + 1, k), wx);
            lerp(near, far, wy)
        };
        lerp(plane(k), plane(k + 1), wz)
    }
}

/// `Preintegrated`: the segment `[t0, t1]` with the field running `s0 → s1`, from the
/// table.
pub fn preintegrated_segment(
    table: &PreintegratedTable,
    (t0, t1): (f32, f32),
    (s0, s1): (f32, f32),
    acc: &mut Composite,
) {
    let length = t1 - t0;
    if length.is_nan() || length <= 0.0 {
        return;
    }
    let q = table.lookup(s0, s1, length);
    let depth = q[3] * length;
    if depth.is_nan() || depth <= 0.0 {
        return;
    }
    let t_piece = (-depth).exp();
    let absorbed = if depth <= THIN_DEPTH {
        thin_absorbed(depth)
    } else {
        1.0 - t_piece
    };
    acc.add(Vec3::new(q[0], q[1], q[2]) * absorbed, depth, t_piece);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gpu::twin::integrate::expm1;

    fn tf() -> TfTable {
        TfTable {
            s: vec![0.0, 0.5, 1.0],
            rgbt: vec![
                [1.0, 0.0, 0.0, 0.5],
                [0.0, 1.0, 0.0, 4.0],
                [0.0, 0.0, 1.0, 1.0],
            ],
        }
    }

    fn layout(size: u32) -> TableLayout {
        TableLayout {
            size,
            lengths: (size / 4).max(8),
            s0: 0.0,
            per_unit: (size - 1) as f32,
            l_max: 2.0,
        }
    }

    fn exact(sf: f32, sb: f32, l: f32) -> Composite {
        let mut acc = Composite::default();
        let mut cursor = TfCursor::at(&tf(), sf);
        exact_segment(&tf(), &mut cursor, (0.0, l), (sf, sb), (0.0, l), &mut acc);
        acc
    }

    #[test]
    fn the_table_equals_the_exact_segment_at_its_samples_and_converges_between() {
        let tf = tf();
        let small = PreintegratedTable::new(&tf, layout(16));
        // At a sample the lookup is the exact segment.
        let (sf, sb, l) = small.layout.sample(3, 11, 5);
        let mut acc = Composite::default();
        preintegrated_segment(&small, (0.0, l), (sf, sb), &mut acc);
        let want = exact(sf, sb, l);
        assert!(
            (acc.rgb - want.rgb).abs().max_element() < 1e-5,
            "{acc:?} vs {want:?}"
        );
        assert!((acc.depth - want.depth).abs() < 1e-5 * want.depth);
        // Between samples the error falls as the table grows.
        let large = PreintegratedTable::new(&tf, layout(64));
        let err = |table: &PreintegratedTable| {
            let mut worst = 0.0f32;
            for &(sf, sb, l) in &[(0.13, 0.71, 0.37), (0.9, 0.05, 1.3), (0.42, 0.44, 0.02)] {
                let mut acc = Composite::default();
                preintegrated_segment(table, (0.0, l), (sf, sb), &mut acc);
                let want = exact(sf, sb, l);
                worst = worst.max((acc.rgb - want.rgb).abs().max_element());
                worst = worst.max((acc.alpha() - want.alpha()).abs());
            }
            worst
        };
        let (e16, e64) = (err(&small), err(&large));
        assert!(e64 < 0.3 * e16 && e64 < 5e-3, "16: {e16}, 64: {e64}");
    }

    #[test]
    fn a_constant_tf_is_exact_at_any_length() {
        let tf = TfTable {
            s: vec![0.0],
            rgbt: vec![[0.2, 0.4, 0.6, 3.0]],
        };
        let table = PreintegratedTable::new(&tf, layout(16));
        for l in [1e-4f32, 0.1, 0.77, 2.0] {
            let mut acc = Composite::default();
            preintegrated_segment(&table, (0.0, l), (0.3, 0.8), &mut acc);
            let a = -expm1(-3.0 * l);
            assert!((acc.alpha() - a).abs() < 1e-5 * a.max(1e-3), "{l}");
            assert!(
                (acc.rgb - Vec3::new(0.2, 0.4, 0.6) * a).abs().max_element()
                    < 2e-5 * a.max(1e-3) + 1e-7,
                "{l}: {acc:?}"
            );
        }
    }
}
