//! Transfer functions: RGB colour and extinction τ, each piecewise linear in the scalar s
//! (absolute field units) and clamped outside its control points.
//!
//! τ is extinction per unit world length (it may exceed 1). Between two consecutive
//! [`TransferFunction::breakpoints`] both colour and τ are linear in s, which is what the
//! exact integrators rely on.

/// A transfer function. Control points are sorted by s, strictly increasing, and finite;
/// colours are in [0, 1], τ ≥ 0.
#[derive(Debug, Clone, PartialEq)]
pub struct TransferFunction {
    pub color: Vec<(f64, [f64; 3])>,
    pub tau: Vec<(f64, f64)>,
}

impl TransferFunction {
    /// Colour at scalar `s` (clamped outside the control points).
    pub fn color_at(&self, s: f64) -> [f64; 3] {
        let (k, w) = locate(&self.color, s);
        let a = self.color[k].1;
        let b = self.color[(k + 1).min(self.color.len() - 1)].1;
        [0, 1, 2].map(|c| a[c] + w * (b[c] - a[c]))
    }

    /// Extinction τ at scalar `s` (clamped outside the control points).
    pub fn tau_at(&self, s: f64) -> f64 {
        let (k, w) = locate(&self.tau, s);
        let a = self.tau[k].1;
        let b = self.tau[(k + 1).min(self.tau.len() - 1)].1;
        a + w * (b - a)
    }

    /// The sorted union of colour and τ control points: between two consecutive ones
    /// both are linear in s.
    pub fn breakpoints(&self) -> Vec<f64> {
        let mut s: Vec<f64> = self
            .color
            .iter()
            .map(|p| p.0)
            .chain(self.tau.iter().map(|p| p.0))
            .collect();
        s.sort_by(f64::total_cmp);
        s.dedup();
        s
    }

    /// The largest τ anywhere.
    pub fn max_tau(&self) -> f64 {
        self.tau.iter().map(|p| p.1).fold(0.0, f64::max)
    }
}

/// The control point `k` at or below `s` and the weight `w` ∈ [0, 1] towards `k + 1`;
/// clamped: below the first point (0, 0), above the last (last, 0).
fn locate<T>(points: &[(f64, T)], s: f64) -> (usize, f64) {
    let n = points.len();
    if n < 2 || s <= points[0].0 {
        return (0, 0.0);
    }
    if s >= points[n - 1].0 {
        return (n - 1, 0.0);
    }
    let k = points.partition_point(|p| p.0 <= s) - 1;
    (k, (s - points[k].0) / (points[k + 1].0 - points[k].0))
}
