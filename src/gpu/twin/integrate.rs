//! The integrators of one ray–tet segment, in f32 as the march shader has them:
//! `Exact` (transfer-function pieces, exact optical depth, series emission on thin
//! sub-pieces),
//! `Fixed` (the paper's fixed Δt on one global lattice, trapezoid rule) and
//! `Adaptive` (the paper's per-tet rate: trapezoid steps per tet from the TF's
//! variation over the tet's scalar range), over the transfer function as
//! control-point arrays ([`TfTable`]) and its lookup table ([`TfLut`]). The optical
//! model is `crate::optics`'s; this is its f32 port, not shared code.

use crate::transfer::TransferFunction;
use glam::Vec3;

/// Optical depth past which a piece's emission is neglected (e^{−16} ≈ 1e-7, f32's ulp).
pub const DEPTH_CUTOFF: f32 = 16.0;

/// Sub-pieces of optical depth up to this are integrated by the series of
/// [`thin_absorbed`] and [`thin_ramp`]: relative error ≤ 7e-7 (measured against
/// adaptive quadrature in f64), and no exp or log besides the sub-piece's transmittance.
/// On llvmpipe, which runs every loop's first trip and both sides of every branch, this
/// is what made the exact march fast: a separate thick path (the 8-point
/// Gauss–Legendre rule per panel of depth 4 this replaced) cost every piece its 17
/// exps and 9 logs.
pub const THIN_DEPTH: f32 = 0.25;

/// The transfer function as the GPU holds it for the exact scheme: the union of colour
/// and τ breakpoints, ascending, and (r, g, b, τ) at each, evaluated in f64 and rounded.
#[derive(Debug, Clone, PartialEq)]
pub struct TfTable {
    pub s: Vec<f32>,
    pub rgbt: Vec<[f32; 4]>,
}

impl TfTable {
    pub fn new(tf: &TransferFunction) -> Self {
        let mut s: Vec<f32> = Vec::new();
        let mut rgbt = Vec::new();
        for b in tf.breakpoints() {
            let c = tf.color_at(b);
            let value = [c[0], c[1], c[2], tf.tau_at(b)].map(|v| v as f32);
            // Breakpoints closer than f32 resolves become one s: kept twice when their
            // values differ, as a jump (a zero-width interval, which the cursor walks
            // through and no piece integrates); dropped when they are the same point.
            // (Collapsing a step to its first value turned it into a ramp to the next
            // breakpoint: stress case tf-step-1e-9, 22.6 dB.)
            if s.last() == Some(&(b as f32)) && rgbt.last() == Some(&value) {
                continue;
            }
            s.push(b as f32);
            rgbt.push(value);
        }
        Self { s, rgbt }
    }

    /// (r, g, b, τ) at `s`, clamped outside the breakpoints: the definition that
    /// [`TfCursor::value`] reproduces bit for bit and [`TfLut`] samples.
    pub fn at(&self, s: f32) -> [f32; 4] {
        let n = self.s.len();
        if n == 0 {
            return [0.0; 4];
        }
        if s <= self.s[0] || s.is_nan() {
            return self.rgbt[0];
        }
        if s >= self.s[n - 1] {
            return self.rgbt[n - 1];
        }
        let k = self.s.partition_point(|&x| x <= s) - 1;
        let w = (s - self.s[k]) / (self.s[k + 1] - self.s[k]);
        let (a, b) = (self.rgbt[k], self.rgbt[k + 1]);
        [0, 1, 2, 3].map(|c| a[c] + w * (b[c] - a[c]))
    }
}

/// Entries of [`TfLut`]. On a piecewise-linear TF, linear interpolation of the table
/// is exact except in the cells that hold a breakpoint, where it is off by at most a
/// quarter of the slope's jump times the cell width: 8192 cells over the breakpoints'
/// range keep that below 1e-4 of the range times the jump (see the test), far below
/// the fixed integrator's own error.
pub const LUT_SIZE: usize = 8192;

/// The TF sampled uniformly for the sampling schemes (`Fixed`, `Adaptive`): no search
/// per sample, two loads and a lerp. Built from the [`TfTable`] (the GPU's TF),
/// evaluated in f64.
#[derive(Debug, Clone, PartialEq)]
pub struct TfLut {
    /// s of entry 0 and entries per unit s.
    pub s0: f32,
    pub per_unit: f32,
    pub values: Vec<[f32; 4]>,
    /// `Adaptive`'s cumulative variation W(s) at each entry (see [`variation_density`]):
    /// W(s₁) − W(s₀) is the TF's variation over [s₀, s₁], in units of τ.
    pub variation: Vec<f32>,
}

/// The density of [`TfLut::variation`] on the TF interval from breakpoint `a` to `b`
/// (values `qa`, `qb`): |dτ/ds| + τ_max · Σ|dc/ds|, τ_max the TF's largest τ. Its
/// integral over a tet's scalar range, times the tet's length, bounds how far a
/// straight-line (trapezoid) sample misses the colour–opacity product there; colour
/// only matters in proportion to the opacity it can carry, hence τ_max.
pub fn variation_density(tau_max: f64, (a, qa): (f64, [f32; 4]), (b, qb): (f64, [f32; 4])) -> f64 {
    let ds = b - a;
    if ds <= 0.0 {
        return 0.0;
    }
    let d = |c: usize| (qb[c] as f64 - qa[c] as f64).abs() / ds;
    d(3) + tau_max * (d(0) + d(1) + d(2))
}

impl TfLut {
    pub fn new(table: &TfTable) -> Self {
        let n = table.s.len();
        let (lo, hi) = match (table.s.first(), table.s.last()) {
            (Some(&lo), Some(&hi)) if hi > lo => (lo as f64, hi as f64),
            // One breakpoint (or none): a constant TF.
            (Some(&lo), _) => (lo as f64, lo as f64 + 1.0),
            _ => (0.0, 1.0),
        };
        let step = (hi - lo) / (LUT_SIZE - 1) as f64;
        let tau_max = table.rgbt.iter().map(|q| q[3] as f64).fold(0.0, f64::max);
        // W(s) = ∫ density ds from the first breakpoint: exact at each entry (the
        // density is constant between breakpoints), accumulated in f64.
        let variation_at = |s: f64| -> f64 {
            let mut w = 0.0;
            for k in 1..n {
                let (a, b) = (table.s[k - 1] as f64, table.s[k] as f64);
                if s <= a {
                    break;
                }
                let density =
                    variation_density(tau_max, (a, table.rgbt[k - 1]), (b, table.rgbt[k]));
                w += density * (s.min(b) - a);
            }
            w
        };
        let at = |s: f64| -> [f32; 4] {
            if n == 0 {
                return [0.0; 4];
            }
            let k = table.s.partition_point(|&x| (x as f64) <= s);
            if k == 0 {
                return table.rgbt[0];
            }
            if k >= n {
                return table.rgbt[n - 1];
            }
            let (s_a, s_b) = (table.s[k - 1] as f64, table.s[k] as f64);
            let w = (s - s_a) / (s_b - s_a);
            let (a, b) = (table.rgbt[k - 1], table.rgbt[k]);
            [0, 1, 2, 3].map(|c| (a[c] as f64 + w * (b[c] as f64 - a[c] as f64)) as f32)
        };
        Self {
            s0: lo as f32,
            per_unit: (1.0 / step) as f32,
            values: (0..LUT_SIZE).map(|i| at(lo + i as f64 * step)).collect(),
            variation: (0..LUT_SIZE)
                .map(|i| variation_at(lo + i as f64 * step) as f32)
                .collect(),
        }
    }

    /// (fractional) entry of `s`, clamped to the table (NaN: entry 0), as the shader
    /// computes it: the cell's first entry and the weight of the next.
    fn cell(&self, s: f32) -> (usize, f32) {
        table_cell((s - self.s0) * self.per_unit, self.values.len())
    }

    /// W(s), interpolated like [`TfLut::at`].
    pub fn variation_at(&self, s: f32) -> f32 {
        let (i, w) = self.cell(s);
        let (a, b) = (self.variation[i], self.variation[i + 1]);
        a + w * (b - a)
    }

    /// (r, g, b, τ) at `s`, clamped outside the table (NaN: the first entry).
    pub fn at(&self, s: f32) -> [f32; 4] {
        let (i, w) = self.cell(s);
        let (a, b) = (self.values[i], self.values[i + 1]);
        [0, 1, 2, 3].map(|c| a[c] + w * (b[c] - a[c]))
    }
}

/// The cell of a table of `count` (≥ 2) samples at fractional sample `x`, clamped to the
/// table (NaN: sample 0): its first sample and the weight of the next, as the shaders
/// compute it (march_sampled.wgsl preint_axis).
pub(crate) fn table_cell(x: f32, count: usize) -> (usize, f32) {
    let x = x.clamp(0.0, (count - 1) as f32);
    let x = if x.is_nan() { 0.0 } else { x };
    let i = (x.floor() as usize).min(count - 2);
    (i, x - i as f32)
}

/// Where a ray is in the TF: `k` = the number of breakpoints below `s`, strictly; the
/// breakpoints around it, `s_lo = s[k − 1] < s ≤ s_hi = s[k]` (±f32::MAX past the ends),
/// and the TF there (the end value on both sides past an end). A ray's next tet starts
/// where this one ends, so the march walks the cursor instead of searching the TF.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TfCursor {
    pub k: usize,
    pub s_lo: f32,
    pub s_hi: f32,
    pub q_lo: [f32; 4],
    pub q_hi: [f32; 4],
}

impl TfCursor {
    /// The cursor at `s` (a binary search; once per stretch). `tf` has a breakpoint.
    pub fn at(tf: &TfTable, s: f32) -> Self {
        let n = tf.s.len();
        let k = tf.s.partition_point(|&x| x < s);
        let (below, above) = (k.max(1) - 1, k.min(n - 1));
        Self {
            k,
            s_lo: if k > 0 { tf.s[below] } else { -f32::MAX },
            s_hi: if k < n { tf.s[above] } else { f32::MAX },
            q_lo: tf.rgbt[below],
            q_hi: tf.rgbt[above],
        }
    }

    /// The TF at `s` inside the cursor's interval: [`TfTable::at`]'s value, no search.
    pub fn value(&self, s: f32) -> [f32; 4] {
        if self.k == 0 || s == self.s_hi {
            return self.q_hi;
        }
        let w = (s - self.s_lo) / (self.s_hi - self.s_lo);
        [0, 1, 2, 3].map(|c| self.q_lo[c] + w * (self.q_hi[c] - self.q_lo[c]))
    }

    /// Past the breakpoint above (`up`) or below: the interval beyond it.
    fn step(&mut self, tf: &TfTable, up: bool) {
        let n = tf.s.len();
        if up {
            self.k += 1;
            let next = self.k.min(n - 1);
            (self.s_lo, self.q_lo) = (self.s_hi, self.q_hi);
            self.s_hi = if self.k < n { tf.s[next] } else { f32::MAX };
            self.q_hi = tf.rgbt[next];
        } else {
            self.k -= 1;
            let next = self.k.max(1) - 1;
            (self.s_hi, self.q_hi) = (self.s_lo, self.q_lo);
            self.s_lo = if self.k > 0 { tf.s[next] } else { -f32::MAX };
            self.q_lo = tf.rgbt[next];
        }
    }
}

/// The optical depth at which a ray with early termination at opacity `termination`
/// stops: −ln(1 − A), or f32::MAX (never) for A ≥ 1. Compared with the depth so far, so
/// that no step pays for an exp to get A.
pub fn termination_depth(termination: f32) -> f32 {
    if termination >= 1.0 || termination.is_nan() {
        f32::MAX
    } else {
        (-(1.0 - termination as f64).ln()).max(0.0) as f32
    }
}

/// e^x − 1 without cancellation near 0 (Kahan's trick: only exp and log, as in WGSL).
pub fn expm1(x: f32) -> f32 {
    let u = x.exp();
    if u == 1.0 {
        return x;
    }
    let um1 = u - 1.0;
    if um1 == -1.0 || u.is_infinite() {
        return um1;
    }
    um1 * x / u.ln()
}

/// Front-to-back compositing: premultiplied colour, the optical depth so far and
/// e^{−depth}, kept as a product (one exp per piece, shared with its absorption).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Composite {
    pub rgb: Vec3,
    pub depth: f32,
    pub transmittance: f32,
}

impl Default for Composite {
    fn default() -> Self {
        Self {
            rgb: Vec3::ZERO,
            depth: 0.0,
            transmittance: 1.0,
        }
    }
}

impl Composite {
    /// Adds a piece's emission (light leaving its front) and optical depth behind the
    /// rest; `t_piece` = e^{−depth}.
    pub fn add(&mut self, emission: Vec3, depth: f32, t_piece: f32) {
        self.rgb += emission * self.transmittance;
        self.depth += depth;
        self.transmittance *= t_piece;
    }

    /// A = 1 − T, without cancellation for thin media.
    pub fn alpha(&self) -> f32 {
        -expm1(-self.depth)
    }
}

/// 1 − e^{−d} for d ≤ [`THIN_DEPTH`]: its Taylor series to d⁷ (no cancellation).
pub(crate) fn thin_absorbed(d: f32) -> f32 {
    d * (1.0
        - d / 2.0
            * (1.0
                - d / 3.0 * (1.0 - d / 4.0 * (1.0 - d / 5.0 * (1.0 - d / 6.0 * (1.0 - d / 7.0))))))
}

/// B / e^{−D(1)} for a thin piece, B = ∫₀¹ (e^{−D(x)} − e^{−D(1)}) dx the weight of the
/// colour's slope (see `crate::optics`): with y = 1 − x the distance to the piece's end,
/// B / e^{−D(1)} = ∫₀¹ expm1(u(y)) dy, u(y) = b y + c y², c = (a − b)/2; expm1's series
/// to u⁵ integrated term by term is Σ_m Σ_j C(m, j) b^{m−j} c^j / (m! (m + j + 1)),
/// here grouped by powers of c.
fn thin_ramp(a: f32, b: f32) -> f32 {
    let c = 0.5 * (a - b);
    let p0 = b
        * (0.5
            + b * (0.166_666_67 + b * (0.041_666_668 + b * (0.008_333_334 + b * 0.001_388_888_9))));
    let p1 = 0.333_333_34 + b * (0.25 + b * (0.1 + b * (0.027_777_778 + b * 0.005_952_381)));
    let p2 = 0.1 + b * (0.083_333_336 + b * (0.035_714_287 + b * 0.010_416_667));
    let p3 = 0.023_809_524 + b * (0.020_833_334 + b * 0.009_259_259);
    let p4 = 0.004_629_629_7 + b * 0.004_166_667;
    let p5 = 0.000_757_575_8;
    p0 + c * (p1 + c * (p2 + c * (p3 + c * (p4 + c * p5))))
}

/// Adds one piece of length `length` on which colour and τ are linear (`q0` → `q1`,
/// (r, g, b, τ)): cut into sub-pieces of depth at most [`THIN_DEPTH`] (each still
/// linear) integrated by the series; past depth [`DEPTH_CUTOFF`] only the depth is
/// added. See `crate::optics` for the formulas.
pub fn add_piece(acc: &mut Composite, length: f32, q0: [f32; 4], q1: [f32; 4]) {
    let a = q0[3] * length;
    let b = q1[3] * length;
    let depth = 0.5 * (a + b);
    if depth.is_nan() || depth <= 0.0 {
        return;
    }
    let x_end = if depth > DEPTH_CUTOFF {
        // Where D(x) reaches the cutoff: the stable root of the quadratic.
        let disc = (a * a + 2.0 * (b - a) * DEPTH_CUTOFF).max(0.0);
        (2.0 * DEPTH_CUTOFF / (a + disc.sqrt())).min(1.0)
    } else {
        1.0
    };
    // A sub-piece's depth is at most the largest τ·length on [0, x_end] times its share
    // of x.
    let a_end = a + (b - a) * x_end;
    let n = (a.max(a_end) * x_end / THIN_DEPTH).ceil().max(1.0);
    let dx = x_end / n;
    let (mut x0, mut a0, mut q_from, mut covered) = (0.0f32, a, q0, 0.0f32);
    let mut k = 1.0f32;
    while k <= n {
        let x1 = if k == n { x_end } else { k * dx };
        let a1 = a + (b - a) * x1;
        let q_to = if x1 == 1.0 {
            q1
        } else {
            [0, 1, 2, 3].map(|c| q0[c] + (q1[c] - q0[c]) * x1)
        };
        let w = x1 - x0;
        let (sa, sb) = (a0 * w, a1 * w);
        let d = 0.5 * (sa + sb);
        let t_piece = (-d).exp();
        let emission = rgb(q_from) * thin_absorbed(d)
            + (rgb(q_to) - rgb(q_from)) * (t_piece * thin_ramp(sa, sb));
        acc.add(emission, d, t_piece);
        covered += d;
        (x0, a0, q_from) = (x1, a1, q_to);
        k += 1.0;
    }
    if x_end < 1.0 {
        let rest = (depth - covered).max(0.0);
        acc.add(Vec3::ZERO, rest, (-rest).exp());
    }
}

fn rgb(v: [f32; 4]) -> Vec3 {
    Vec3::new(v[0], v[1], v[2])
}

/// `Exact`: the tet segment `[t0, t1]` with the field running linearly from `s0` to
/// `s1` (`cursor` at `s0` on entry, at `s1` on return), split where s crosses a
/// breakpoint; of each piece only its part in `[a, b]` is integrated. The cursor walks
/// every segment, integrated or not, so the next tet starts from it.
pub fn exact_segment(
    tf: &TfTable,
    cursor: &mut TfCursor,
    (t0, t1): (f32, f32),
    (s0, s1): (f32, f32),
    (a, b): (f32, f32),
    acc: &mut Composite,
) {
    let n = tf.s.len();
    let length = t1 - t0;
    let ds = s1 - s0;
    let (rising, falling) = (ds > 0.0, ds < 0.0);
    // [a, b] as fractions of [t0, t1], exact at unclipped ends.
    let fa = if a == t0 { 0.0 } else { (a - t0) / length };
    let fb = if b == t1 { 1.0 } else { (b - t0) / length };
    let live = b > a && length > 0.0;
    let (mut f_prev, mut q_prev) = (0.0f32, cursor.value(s0));
    loop {
        // The next breakpoint in (s0, s1) rising, in [s1, s0) falling (so that the
        // cursor ends with s_lo < s1 ≤ s_hi).
        let up = rising && cursor.k < n && cursor.s_hi < s1;
        let down = falling && cursor.k > 0 && cursor.s_lo >= s1;
        let last = !(up || down);
        let (f, q) = if last {
            (1.0, cursor.value(s1))
        } else if up {
            (((cursor.s_hi - s0) / ds).clamp(0.0, 1.0), cursor.q_hi)
        } else {
            (((cursor.s_lo - s0) / ds).clamp(0.0, 1.0), cursor.q_lo)
        };
        // This piece's part in [a, b].
        let (lo, hi) = (f_prev.max(fa), f.min(fb));
        if live && hi > lo {
            let span = f - f_prev;
            let at = |x: f32, end: [f32; 4], exact: bool| {
                if exact {
                    end
                } else {
                    let w = (x - f_prev) / span;
                    [0, 1, 2, 3].map(|c| q_prev[c] + (q[c] - q_prev[c]) * w)
                }
            };
            let q_lo = at(lo, q_prev, lo == f_prev);
            let q_hi = at(hi, q, hi == f);
            add_piece(acc, length * (hi - lo), q_lo, q_hi);
        }
        if last {
            return;
        }
        cursor.step(tf, up);
        (f_prev, q_prev) = (f, q);
    }
}

/// One trapezoid step between samples `(t, rgbτ)`: optical depth by the trapezoid rule,
/// colour the τ-weighted mean of the two samples.
fn trapezoid(h: f32, qa: [f32; 4], qb: [f32; 4], acc: &mut Composite) {
    let tau_sum = qa[3] + qb[3];
    let depth = 0.5 * h * tau_sum;
    if depth.is_nan() || depth <= 0.0 {
        return;
    }
    let colour = (rgb(qa) * qa[3] + rgb(qb) * qb[3]) / tau_sum;
    let t_piece = (-depth).exp();
    let absorbed = if depth <= THIN_DEPTH {
        thin_absorbed(depth)
    } else {
        1.0 - t_piece
    };
    acc.add(colour * absorbed, depth, t_piece);
}

/// `Fixed`: samples at the segment's ends (face crossings, or near/far), at the lattice
/// points t = k · Δt strictly inside it, and at its midpoint when it holds none;
/// the trapezoid rule between consecutive samples.
pub fn fixed_segment(
    tf: &TfLut,
    dt: f32,
    (t0, t1): (f32, f32),
    (s0, s1): (f32, f32),
    acc: &mut Composite,
) {
    let length = t1 - t0;
    if length.is_nan() || length <= 0.0 {
        return;
    }
    let s_at = |t: f32| s0 + (s1 - s0) * ((t - t0) / length);
    let (mut t_prev, mut q_prev) = (t0, tf.at(s0));
    let mut k = (t0 / dt).floor() + 1.0;
    if k * dt <= t0 {
        k += 1.0;
    }
    if k * dt >= t1 {
        let mid = 0.5 * (t0 + t1);
        let q = tf.at(s_at(mid));
        trapezoid(mid - t0, q_prev, q, acc);
        (t_prev, q_prev) = (mid, q);
    }
    while k * dt < t1 {
        let t = k * dt;
        let q = tf.at(s_at(t));
        trapezoid(t - t_prev, q_prev, q, acc);
        (t_prev, q_prev) = (t, q);
        k += 1.0;
    }
    trapezoid(t1 - t_prev, q_prev, tf.at(s1), acc);
}

/// Most trapezoid steps `Adaptive` takes in one tet segment: llvmpipe ends all loops of
/// an invocation after 65,535 trips, and a ray may take thousands of tet steps.
pub const ADAPTIVE_MAX_STEPS: f32 = 16.0;

/// `Adaptive`'s error bound per trapezoid step at `--dt-scale 1`: a step of length h
/// over which the TF varies by ΔW (units of τ) is kept to h · ΔW ≤ this.
pub const ADAPTIVE_EPSILON: f32 = 0.01;

/// `Adaptive`: the paper's per-tet rate r = k · (f(b) − f(a)) / (b − a) with k from the
/// TF's own variation there: n = ⌈√(L · |W(s₁) − W(s₀)| / ε)⌉ equal trapezoid steps
/// (1 to [`ADAPTIVE_MAX_STEPS`]), so that each step's length times the TF's variation
/// over it is about ε. A tet whose scalar range holds no change of colour or τ takes
/// one step, where the trapezoid rule is exact; steps concentrate where the colour
/// changes. `epsilon` is [`ADAPTIVE_EPSILON`] times `--dt-scale`.
pub fn adaptive_segment(
    tf: &TfLut,
    epsilon: f32,
    (t0, t1): (f32, f32),
    (s0, s1): (f32, f32),
    acc: &mut Composite,
) {
    let length = t1 - t0;
    if length.is_nan() || length <= 0.0 {
        return;
    }
    let n = adaptive_steps(tf, epsilon, length, s0, s1);
    let h = length / n;
    let mut q_prev = tf.at(s0);
    let mut k = 1.0f32;
    while k <= n {
        let s = if k == n { s1 } else { s0 + (s1 - s0) * (k / n) };
        let q = tf.at(s);
        trapezoid(h, q_prev, q, acc);
        q_prev = q;
        k += 1.0;
    }
}

/// The number of `Adaptive` steps of a segment (see [`adaptive_segment`]).
pub fn adaptive_steps(tf: &TfLut, epsilon: f32, length: f32, s0: f32, s1: f32) -> f32 {
    let dw = (tf.variation_at(s1) - tf.variation_at(s0)).abs();
    let n = (length * dw / epsilon).sqrt().ceil();
    if n.is_nan() {
        1.0
    } else {
        n.clamp(1.0, ADAPTIVE_MAX_STEPS)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optics;

    #[test]
    fn expm1_keeps_relative_precision() {
        for x in [1e-30f32, -1e-20, 1e-8, -3e-4, 0.1, -0.7, 2.0, -20.0] {
            let want = (x as f64).exp_m1();
            let got = expm1(x) as f64;
            assert!(((got - want) / want).abs() < 4e-7, "{x}: {got} vs {want}");
        }
    }

    #[test]
    fn pieces_match_the_f64_optics() {
        let (c0, c1) = (Vec3::new(0.9, 0.2, 0.0), Vec3::new(0.1, 0.7, 1.0));
        for depth in [1e-9f32, 1e-4, 0.05, 1.0, 5.0, 14.0, 40.0] {
            for (r0, r1) in [(1.0f32, 1.0f32), (0.0, 2.0), (2.0, 0.0), (1.9, 0.1)] {
                let length = 0.37f32;
                let scale = depth / (length * 0.5 * (r0 + r1));
                let mut acc = Composite::default();
                let (q0, q1) = (
                    [c0.x, c0.y, c0.z, r0 * scale],
                    [c1.x, c1.y, c1.z, r1 * scale],
                );
                add_piece(&mut acc, length, q0, q1);
                let (e, d) = (acc.rgb, acc.depth);
                let want = optics::integrate_piece(
                    length as f64,
                    c0.as_dvec3(),
                    c1.as_dvec3(),
                    (r0 * scale) as f64,
                    (r1 * scale) as f64,
                );
                let err = (e.as_dvec3() - want.emission).abs().max_element();
                let size = want.emission.abs().max_element();
                assert!(err <= 2e-6 * size + 1e-9, "depth {depth}: {e} vs {want:?}");
                assert!((d as f64 - want.optical_depth).abs() <= 1e-6 * want.optical_depth);
            }
        }
    }

    #[test]
    fn fixed_steps_converge_to_the_exact_segment() {
        let tf = TfTable {
            s: vec![0.0, 0.5, 1.0],
            rgbt: vec![
                [1.0, 0.0, 0.0, 0.5],
                [0.0, 1.0, 0.0, 4.0],
                [0.0, 0.0, 1.0, 1.0],
            ],
        };
        let lut = TfLut::new(&tf);
        let mut exact = Composite::default();
        let mut cursor = TfCursor::at(&tf, 0.0);
        exact_segment(
            &tf,
            &mut cursor,
            (0.2, 1.4),
            (0.0, 1.0),
            (0.2, 1.4),
            &mut exact,
        );
        let mut errors = Vec::new();
        for dt in [0.2f32, 0.1, 0.05, 0.025] {
            let mut fixed = Composite::default();
            fixed_segment(&lut, dt, (0.2, 1.4), (0.0, 1.0), &mut fixed);
            errors.push((fixed.rgb - exact.rgb).abs().max_element());
        }
        assert!(errors.windows(2).all(|w| w[1] < w[0] * 0.6), "{errors:?}");
    }

    #[test]
    fn adaptive_steps_follow_the_tf_and_converge_to_the_exact_segment() {
        let tf = table();
        let lut = TfLut::new(&tf);
        // W rises by |Δτ| + τ_max Σ|Δc| across each interval: [0, 0.5] holds
        // 3.5 + 4 · 2 = 11.5 (within the interpolation error of the cells at 0 and 0.5).
        let w = lut.variation_at(0.5) - lut.variation_at(0.0);
        assert!((w - 11.5).abs() < 5e-3, "{w}");
        // Below the first breakpoint the TF is constant: one step.
        assert_eq!(adaptive_steps(&lut, 1e-3, 5.0, -3.0, -1.5), 1.0);
        assert!(adaptive_steps(&lut, 1e-3, 0.1, 0.0, 0.5) > 8.0);
        let mut exact = Composite::default();
        let mut cursor = TfCursor::at(&tf, 0.0);
        exact_segment(
            &tf,
            &mut cursor,
            (0.2, 0.6),
            (0.0, 1.0),
            (0.2, 0.6),
            &mut exact,
        );
        let mut errors = Vec::new();
        // L · ΔW = 0.4 · 22.5: 3, 5 and 10 steps (below the cap).
        for eps in [1.6f32, 0.4, 0.1] {
            let mut adaptive = Composite::default();
            adaptive_segment(&lut, eps, (0.2, 0.6), (0.0, 1.0), &mut adaptive);
            errors.push((adaptive.rgb - exact.rgb).abs().max_element());
        }
        assert!(errors.windows(2).all(|e| e[1] < e[0] * 0.7), "{errors:?}");
    }

    fn table() -> TfTable {
        TfTable {
            s: vec![-1.0, 0.0, 0.5, 1.0, 2.5],
            rgbt: vec![
                [0.2, 0.3, 0.4, 0.0],
                [1.0, 0.0, 0.0, 0.5],
                [0.0, 1.0, 0.0, 4.0],
                [0.0, 0.0, 1.0, 1.0],
                [0.5, 0.5, 0.5, 2.0],
            ],
        }
    }

    #[test]
    fn the_cursor_gives_the_tables_values_and_walks_to_the_searched_cursor() {
        let tf = table();
        let values = [
            -3.0f32, -1.0, -0.5, 0.0, 1e-7, 0.25, 0.5, 0.75, 1.0, 2.0, 2.5, 9.0,
        ];
        for &s0 in &values {
            let c = TfCursor::at(&tf, s0);
            assert_eq!(c.value(s0), tf.at(s0), "value at {s0}");
            for &s1 in &values {
                let mut walked = c;
                let mut acc = Composite::default();
                exact_segment(&tf, &mut walked, (0.0, 1.0), (s0, s1), (0.0, 1.0), &mut acc);
                assert_eq!(walked, TfCursor::at(&tf, s1), "walk {s0} → {s1}");
            }
        }
    }

    #[test]
    fn a_clipped_segment_integrates_only_its_part() {
        let tf = table();
        // [0, 2] with s −1 → 2.5; clipped to [0.5, 1.5], i.e. s from −0.125 to 1.625.
        let mut clipped = Composite::default();
        let mut cursor = TfCursor::at(&tf, -1.0);
        exact_segment(
            &tf,
            &mut cursor,
            (0.0, 2.0),
            (-1.0, 2.5),
            (0.5, 1.5),
            &mut clipped,
        );
        assert_eq!(cursor, TfCursor::at(&tf, 2.5));
        let mut part = Composite::default();
        let mut c = TfCursor::at(&tf, -0.125);
        exact_segment(
            &tf,
            &mut c,
            (0.5, 1.5),
            (-0.125, 1.625),
            (0.5, 1.5),
            &mut part,
        );
        assert!(
            (clipped.rgb - part.rgb).abs().max_element() < 1e-6,
            "{clipped:?} vs {part:?}"
        );
        assert!((clipped.depth - part.depth).abs() < 1e-6 * part.depth);
        assert!(part.depth > 0.5);
    }

    #[test]
    fn termination_depth_matches_the_opacity() {
        assert_eq!(termination_depth(1.0), f32::MAX);
        assert_eq!(termination_depth(0.0), 0.0);
        let d = termination_depth(0.995);
        assert!((-expm1(-d) - 0.995).abs() < 1e-6, "{d}");
    }

    #[test]
    fn the_lut_is_exact_between_breakpoints_and_close_at_them() {
        let tf = table();
        let lut = TfLut::new(&tf);
        let range = 2.5 - -1.0;
        let cell = range / (LUT_SIZE - 1) as f32;
        // The largest jump of slope among the table's channels (τ at 0.5: 7 → −6).
        let jump = 13.0;
        for i in 0..=20_000 {
            let s = -1.5 + 4.5 * i as f32 / 20_000.0;
            let (want, got) = (tf.at(s), lut.at(s));
            let err = (0..4).map(|c| (want[c] - got[c]).abs()).fold(0.0, f32::max);
            let near = tf.s.iter().any(|&b| (b - s).abs() <= cell);
            let bound = if near {
                0.25 * jump * cell + 1e-5
            } else {
                1e-5
            };
            assert!(err <= bound, "s {s}: {got:?} vs {want:?}");
        }
        assert!(0.25 * jump * cell < 1e-4 * range * jump);
    }
}
