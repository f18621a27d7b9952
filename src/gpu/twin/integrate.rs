//! The two integrators of one ray–tet segment, in f32 as the march shader will have them:
//! `Exact` (transfer-function pieces, exact optical depth, Gauss–Legendre emission) and
//! `Fixed` (the paper's fixed Δt on one global lattice, trapezoid rule), over the
//! transfer function as control-point arrays ([`TfTable`]). The optical model is
//! `crate::optics`'s; this is its f32 port, not shared code.

use crate::transfer::TransferFunction;
use glam::Vec3;

/// Optical depth per Gauss–Legendre panel: the 8-point rule's error for e^{−D x} over a
/// panel of depth 4 is ~1e-13 relative, far below f32.
pub const MAX_DEPTH_PER_PANEL: f32 = 4.0;

/// Optical depth past which a piece's emission is neglected (e^{−16} ≈ 1e-7, f32's ulp).
pub const DEPTH_CUTOFF: f32 = 16.0;

/// 8-point Gauss–Legendre on [−1, 1]: positive nodes and their weights.
const GL8_NODES: [f32; 4] = [0.183_434_64, 0.525_532_4, 0.796_666_5, 0.960_289_9];
const GL8_WEIGHTS: [f32; 4] = [0.362_683_78, 0.313_706_65, 0.222_381_03, 0.101_228_54];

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
            // Breakpoints closer than f32 resolves collapse into one.
            if s.last() == Some(&(b as f32)) {
                continue;
            }
            s.push(b as f32);
            rgbt.push(value);
        }
        Self { s, rgbt }
    }

    /// (r, g, b, τ) at `s`, clamped outside the breakpoints.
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

/// Front-to-back compositing: premultiplied colour and the optical depth so far.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Composite {
    pub rgb: Vec3,
    pub depth: f32,
}

impl Composite {
    /// Adds a piece's emission (light leaving its front) and optical depth behind the rest.
    pub fn add(&mut self, emission: Vec3, depth: f32) {
        self.rgb += emission * (-self.depth).exp();
        self.depth += depth;
    }

    /// A = 1 − T, without cancellation for thin media.
    pub fn alpha(&self) -> f32 {
        -expm1(-self.depth)
    }
}

/// One piece of length `length` on which colour and τ are linear: its emission and
/// optical depth (see `crate::optics` for the formulas).
pub fn integrate_piece(length: f32, c0: Vec3, c1: Vec3, tau0: f32, tau1: f32) -> (Vec3, f32) {
    let a = tau0 * length;
    let b = tau1 * length;
    let depth = 0.5 * (a + b);
    if depth.is_nan() || depth <= 0.0 {
        return (Vec3::ZERO, 0.0);
    }
    let absorbed = -expm1(-depth);
    (c0 * absorbed + (c1 - c0) * emission_ramp(a, b), depth)
}

/// B = ∫₀¹ (e^{−D(x)} − e^{−D(1)}) dx, D(x) = x (a (1 − x/2) + b x/2): the integrand is
/// written as T · expm1(u) with u the (nonnegative, product-form) depth to the end where
/// u < 1, so thin pieces lose nothing to cancellation.
fn emission_ramp(a: f32, b: f32) -> f32 {
    let depth = 0.5 * (a + b);
    let t_end = (-depth).exp();
    let integrand = |x: f32| {
        let u = (1.0 - x) * (a * (1.0 - x) + b * (1.0 + x)) * 0.5;
        if u < 1.0 {
            t_end * expm1(u)
        } else {
            (-(x * (a * (2.0 - x) + b * x) * 0.5)).exp() - t_end
        }
    };
    let (x_end, covered) = if depth > DEPTH_CUTOFF {
        // Where D(x) reaches the cutoff: the stable root of the quadratic.
        let disc = (a * a + 2.0 * (b - a) * DEPTH_CUTOFF).max(0.0);
        (
            (2.0 * DEPTH_CUTOFF / (a + disc.sqrt())).min(1.0),
            DEPTH_CUTOFF,
        )
    } else {
        (1.0, depth)
    };
    let panels = (covered / MAX_DEPTH_PER_PANEL).ceil().max(1.0) as u32;
    let half = 0.5 * x_end / panels as f32;
    let mut sum = 0.0;
    for p in 0..panels {
        let mid = (2 * p + 1) as f32 * half;
        let mut panel = 0.0;
        for k in 0..4 {
            let (x, w) = (GL8_NODES[k] * half, GL8_WEIGHTS[k]);
            panel += w * (integrand(mid - x) + integrand(mid + x));
        }
        sum += panel * half;
    }
    sum
}

fn rgb(v: [f32; 4]) -> Vec3 {
    Vec3::new(v[0], v[1], v[2])
}

/// `Exact`: the segment `[t0, t1]` with the field running linearly from `s0` to `s1`,
/// split where s crosses a breakpoint, each piece integrated exactly.
pub fn exact_segment(tf: &TfTable, t0: f32, t1: f32, s0: f32, s1: f32, acc: &mut Composite) {
    let length = t1 - t0;
    if length.is_nan() || length <= 0.0 {
        return;
    }
    let ds = s1 - s0;
    let (mut f_prev, mut q_prev) = (0.0f32, tf.at(s0));
    let mut piece = |f: f32, q: [f32; 4], acc: &mut Composite| {
        let (e, d) = integrate_piece(length * (f - f_prev), rgb(q_prev), rgb(q), q_prev[3], q[3]);
        acc.add(e, d);
        (f_prev, q_prev) = (f, q);
    };
    if ds > 0.0 {
        let mut k = tf.s.partition_point(|&x| x <= s0);
        while k < tf.s.len() && tf.s[k] < s1 {
            piece(((tf.s[k] - s0) / ds).clamp(0.0, 1.0), tf.rgbt[k], acc);
            k += 1;
        }
    } else if ds < 0.0 {
        let mut k = tf.s.partition_point(|&x| x < s0);
        while k > 0 && tf.s[k - 1] > s1 {
            k -= 1;
            piece(((tf.s[k] - s0) / ds).clamp(0.0, 1.0), tf.rgbt[k], acc);
        }
    }
    piece(1.0, tf.at(s1), acc);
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
    acc.add(colour * -expm1(-depth), depth);
}

/// `Fixed`: samples at the segment's ends (face crossings, or near/far), at the lattice
/// points t = k · Δt strictly inside it, and at its midpoint when it holds none;
/// the trapezoid rule between consecutive samples.
pub fn fixed_segment(
    tf: &TfTable,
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
                let (e, d) = integrate_piece(length, c0, c1, r0 * scale, r1 * scale);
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
        let mut exact = Composite::default();
        exact_segment(&tf, 0.2, 1.4, 0.0, 1.0, &mut exact);
        let mut errors = Vec::new();
        for dt in [0.2f32, 0.1, 0.05, 0.025] {
            let mut fixed = Composite::default();
            fixed_segment(&tf, dt, (0.2, 1.4), (0.0, 1.0), &mut fixed);
            errors.push((fixed.rgb - exact.rgb).abs().max_element());
        }
        assert!(errors.windows(2).all(|w| w[1] < w[0] * 0.6), "{errors:?}");
    }
}
