//! The optical model, written down once for the whole project, and its exact integration
//! over a piece of ray where colour and extinction are linear.
//!
//! # Model: emission–absorption (Max 1995; Ma 1996 §3.4)
//!
//! Along a ray parametrised by world distance t from where it starts counting, the scalar
//! field gives s(t); the transfer function gives a colour c(s) ∈ [0, 1]³ and an
//! extinction τ(s) ≥ 0 per unit world length. The pixel's premultiplied colour and
//! opacity are
//!
//! ```text
//!     C = ∫ c(s(t)) τ(s(t)) T(t) dt,    T(t) = exp(−∫₀ᵗ τ(s(u)) du),    A = 1 − T(∞),
//! ```
//!
//! i.e. the image composited over black, with A the opacity. It is the limit Δt → 0 of the
//! discrete front-to-back rule α = 1 − exp(−τ Δt), C += (1 − A) α c, A += (1 − A) α.
//! The field is linear inside each tet (barycentric), and between two consecutive
//! breakpoints of the transfer function c and τ are linear in s, so the ray splits into
//! pieces on which c and τ are linear in t: [`integrate_piece`] integrates one exactly,
//! [`Composite`] chains the pieces front to back.
//!
//! # One piece, exactly
//!
//! On a piece of length L with τ(t) = τ₀ + (τ₁ − τ₀) t / L and c(t) = c₀ + (c₁ − c₀) t / L:
//!
//! ```text
//!     D(t) = τ₀ t + (τ₁ − τ₀) t² / (2L),     T = exp(−D(L)),  D(L) = L (τ₀ + τ₁) / 2,
//!     ∫₀ᴸ τ e^{−D} dt = 1 − T                          (exactly; computed as −expm1(−D(L))),
//!     C = c₀ (1 − T) + (c₁ − c₀) B,   B = (1/L) ∫₀ᴸ (e^{−D(t)} − T) dt   (by parts).
//! ```
//!
//! B is written without cancellation: with x = t / L and u(x) = D(L) − D(x)
//! = (1 − x) L (τ₀ (1 − x) / 2 + τ₁ (1 + x) / 2) ≥ 0 (a product of nonnegative factors),
//! the integrand is T · expm1(u) where u < 1 and e^{−D(x)} − T elsewhere, both accurate
//! to a few ulps, nonnegative and smooth. It is integrated by 8-point Gauss–Legendre on
//! equal sub-intervals of optical depth at most [`MAX_DEPTH_PER_PANEL`]; the panel error
//! is ~1e-18 relative, and for D(L) < 2 one panel integrates the integrand's Taylor
//! series exactly through degree 15, so thin pieces (τ L down to 1e-300) keep full
//! relative precision. Beyond optical depth [`DEPTH_CUTOFF`] the integrand is below
//! e^{−60} and is dropped (relative effect < 1e-26 · τ L).
//!
//! The compositing state keeps the accumulated optical depth rather than T, so that
//! A = −expm1(−depth) has full relative precision for thin media too.

use glam::DVec3;

/// Optical depth per Gauss–Legendre panel: small enough that the 8-point rule's error
/// (∝ h¹⁷ / 16!-ish) is ~1e-18 of the panel's integral.
pub const MAX_DEPTH_PER_PANEL: f64 = 2.0;

/// Optical depth past which the emission integrand (< e^{−60}) is neglected.
pub const DEPTH_CUTOFF: f64 = 60.0;

/// 8-point Gauss–Legendre on [−1, 1]: the positive nodes and their weights.
const GL8_NODES: [f64; 4] = [
    0.183_434_642_495_649_8,
    0.525_532_409_916_329,
    0.796_666_477_413_626_7,
    0.960_289_856_497_536_3,
];
const GL8_WEIGHTS: [f64; 4] = [
    0.362_683_783_378_362,
    0.313_706_645_877_887_3,
    0.222_381_034_453_374_5,
    0.101_228_536_290_376_3,
];

/// The exact integral of one piece: premultiplied emission and optical depth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PieceIntegral {
    /// ∫ c τ T dt over the piece, T measured from the piece's start.
    pub emission: DVec3,
    /// ∫ τ dt over the piece.
    pub optical_depth: f64,
}

impl PieceIntegral {
    pub const EMPTY: Self = Self {
        emission: DVec3::ZERO,
        optical_depth: 0.0,
    };

    /// exp(−optical depth): the fraction of light from behind that passes.
    pub fn transmittance(&self) -> f64 {
        (-self.optical_depth).exp()
    }
}

/// Integrates a piece of length `length` (world units) on which colour runs linearly from
/// `c0` to `c1` and extinction from `tau0` to `tau1` (≥ 0, per unit length). Exact to
/// ~1e-15 relative (see the module doc). The optical depth is returned rather than the
/// transmittance so that compositing thin media loses nothing to 1 − T.
pub fn integrate_piece(length: f64, c0: DVec3, c1: DVec3, tau0: f64, tau1: f64) -> PieceIntegral {
    let a = tau0 * length;
    let b = tau1 * length;
    let depth = 0.5 * (a + b);
    if depth <= 0.0 {
        // τ ≡ 0 (or an empty piece): nothing emitted, nothing absorbed.
        return PieceIntegral::EMPTY;
    }
    let absorbed = -(-depth).exp_m1();
    let ramp = emission_ramp(a, b);
    PieceIntegral {
        emission: c0 * absorbed + (c1 - c0) * ramp,
        optical_depth: depth,
    }
}

/// B = ∫₀¹ (e^{−D(x)} − e^{−D(1)}) dx for D(x) = x (a (1 − x/2) + b x/2), a = τ₀ L,
/// b = τ₁ L: the weight of c₁ − c₀ in a piece's emission.
fn emission_ramp(a: f64, b: f64) -> f64 {
    let depth = 0.5 * (a + b);
    let t_end = (-depth).exp();
    // Optical depth from x to the end, as a product of nonnegative factors.
    let depth_to_end = |x: f64| (1.0 - x) * (a * (1.0 - x) + b * (1.0 + x)) * 0.5;
    let depth_from_start = |x: f64| x * (a * (2.0 - x) + b * x) * 0.5;
    let integrand = |x: f64| {
        let u = depth_to_end(x);
        if u < 1.0 {
            t_end * u.exp_m1()
        } else {
            (-depth_from_start(x)).exp() - t_end
        }
    };
    // Integrate up to where the depth reaches the cutoff (all of [0, 1] when thinner).
    let (x_end, covered_depth) = if depth > DEPTH_CUTOFF {
        (depth_reaching(a, b, DEPTH_CUTOFF), DEPTH_CUTOFF)
    } else {
        (1.0, depth)
    };
    let panels = (covered_depth / MAX_DEPTH_PER_PANEL).ceil().max(1.0) as usize;
    let width = x_end / panels as f64;
    let mut sum = 0.0;
    for p in 0..panels {
        let mid = (p as f64 + 0.5) * width;
        let half = 0.5 * width;
        let mut panel = 0.0;
        for (node, weight) in GL8_NODES.iter().zip(GL8_WEIGHTS) {
            panel += weight * (integrand(mid - half * node) + integrand(mid + half * node));
        }
        sum += panel * half;
    }
    sum
}

/// The x ∈ [0, 1] where D(x) = x a + x² (b − a)/2 reaches `target` (< D(1)); the stable
/// root of the quadratic (no cancellation whether τ rises or falls).
fn depth_reaching(a: f64, b: f64, target: f64) -> f64 {
    let disc = (a * a + 2.0 * (b - a) * target).max(0.0);
    (2.0 * target / (a + disc.sqrt())).min(1.0)
}

/// Front-to-back compositing state: premultiplied colour so far and the optical depth in
/// front of the next piece (T = exp(−depth), A = 1 − T).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Composite {
    pub rgb: DVec3,
    pub optical_depth: f64,
}

impl Composite {
    /// Adds a piece behind everything composited so far.
    pub fn add(&mut self, piece: PieceIntegral) {
        self.rgb += piece.emission * self.transmittance();
        self.optical_depth += piece.optical_depth;
    }

    pub fn transmittance(&self) -> f64 {
        (-self.optical_depth).exp()
    }

    /// Opacity A = 1 − T, without cancellation for thin media.
    pub fn alpha(&self) -> f64 {
        -(-self.optical_depth).exp_m1()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Gauss–Legendre nodes and weights by Newton's method on P_n, to check the table.
    fn gauss_legendre(n: usize) -> Vec<(f64, f64)> {
        (0..n)
            .map(|i| {
                let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
                let mut dp = 0.0;
                for _ in 0..100 {
                    let (mut p0, mut p1) = (1.0, x);
                    for k in 2..=n {
                        let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
                        p0 = p1;
                        p1 = p2;
                    }
                    dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
                    let step = p1 / dp;
                    x -= step;
                    if step.abs() < 1e-17 {
                        break;
                    }
                }
                (x, 2.0 / ((1.0 - x * x) * dp * dp))
            })
            .collect()
    }

    #[test]
    fn gauss_legendre_table_matches_newton() {
        let mut computed = gauss_legendre(8);
        computed.sort_by(|a, b| b.0.total_cmp(&a.0));
        for k in 0..4 {
            let (x, w) = computed[3 - k];
            assert!((x - GL8_NODES[k]).abs() < 2e-16, "node {k}: {x}");
            assert!((w - GL8_WEIGHTS[k]).abs() < 2e-16, "weight {k}: {w}");
        }
        let total: f64 = GL8_WEIGHTS.iter().sum::<f64>() * 2.0;
        assert!((total - 2.0).abs() < 1e-15);
    }

    /// The discrete rule of the module doc with N midpoint steps, A kept as optical depth
    /// and α through expm1 so that thin media keep their digits.
    fn discrete(length: f64, c0: DVec3, c1: DVec3, tau0: f64, tau1: f64, n: usize) -> DVec3 {
        let dt = length / n as f64;
        let mut rgb = DVec3::ZERO;
        let mut depth = 0.0f64;
        for k in 0..n {
            let f = (k as f64 + 0.5) / n as f64;
            let tau = tau0 + (tau1 - tau0) * f;
            let c = c0 + (c1 - c0) * f;
            let alpha = -(-tau * dt).exp_m1();
            rgb += c * alpha * (-depth).exp();
            depth += tau * dt;
        }
        rgb
    }

    /// Richardson extrapolation of the discrete rule (error ∝ Δt²).
    fn brute_force(length: f64, c0: DVec3, c1: DVec3, tau0: f64, tau1: f64) -> DVec3 {
        let n = 1 << 16;
        let coarse = discrete(length, c0, c1, tau0, tau1, n);
        let fine = discrete(length, c0, c1, tau0, tau1, 2 * n);
        (fine * 4.0 - coarse) / 3.0
    }

    fn relative_error(a: DVec3, b: DVec3) -> f64 {
        (a - b).abs().max_element() / b.abs().max_element().max(1e-300)
    }

    #[test]
    fn pieces_match_the_limit_of_the_discrete_rule() {
        let c0 = DVec3::new(0.9, 0.2, 0.0);
        let c1 = DVec3::new(0.1, 0.7, 1.0);
        for &depth in &[1e-12, 1e-8, 1e-4, 0.01, 0.3, 1.0, 3.0, 10.0, 25.0, 50.0] {
            for &(r0, r1) in &[(1.0, 1.0), (0.0, 2.0), (2.0, 0.0), (0.5, 1.5), (1.9, 0.1)] {
                let length = 0.37;
                // Mean τ times length is the depth.
                let scale = depth / (length * 0.5 * (r0 + r1));
                let (tau0, tau1) = (r0 * scale, r1 * scale);
                let piece = integrate_piece(length, c0, c1, tau0, tau1);
                assert!((piece.optical_depth - depth).abs() <= 1e-15 * depth);
                let reference = brute_force(length, c0, c1, tau0, tau1);
                let error = relative_error(piece.emission, reference);
                // The brute force itself is good to ~2e-13 (rounding over 2¹⁷ steps,
                // Richardson's O((τΔt)⁴) at depth 50).
                assert!(error < 1e-12, "depth {depth}, τ {r0}→{r1}: {error:e}");
            }
        }
    }

    #[test]
    fn constant_colour_emits_exactly_one_minus_t() {
        let c = DVec3::new(0.25, 0.5, 1.0);
        for &depth in &[1e-300, 1e-12, 1e-3, 1.0, 40.0, 700.0, 1e5] {
            let piece = integrate_piece(2.0, c, c, depth, 0.0);
            let expected = c * -(-depth).exp_m1();
            assert!(relative_error(piece.emission, expected) < 1e-15, "{depth}");
        }
    }

    #[test]
    fn thin_pieces_keep_full_relative_precision() {
        // For τ L → 0 the emission is L (c₀ τ₀ / 3 + c₀ τ₁ / 6 + c₁ τ₀ / 6 + c₁ τ₁ / 3).
        let (c0, c1) = (DVec3::new(1.0, 0.0, 0.5), DVec3::new(0.0, 1.0, 0.5));
        let (length, tau0, tau1) = (0.5, 2e-13, 6e-13);
        let piece = integrate_piece(length, c0, c1, tau0, tau1);
        let expected = (c0 * (tau0 / 3.0 + tau1 / 6.0) + c1 * (tau0 / 6.0 + tau1 / 3.0)) * length;
        assert!(relative_error(piece.emission, expected) < 1e-11);
        assert_eq!(integrate_piece(0.0, c0, c1, 1.0, 1.0), PieceIntegral::EMPTY);
        assert_eq!(integrate_piece(1.0, c0, c1, 0.0, 0.0), PieceIntegral::EMPTY);
    }

    #[test]
    fn very_thick_pieces_are_finite_and_saturate() {
        // Constant τ: B = (1 − e^{−x} (1 + x)) / x → 1/x, the colour at the front.
        let (c0, c1) = (DVec3::ONE, DVec3::ZERO);
        for &x in &[100.0, 1e3, 1e6] {
            let piece = integrate_piece(1.0, c0, c1, x, x);
            let expected = 1.0 - 1.0 / x;
            assert!(piece.emission.is_finite());
            assert!(
                (piece.emission.x - expected).abs() < 1e-13,
                "{x}: {piece:?}"
            );
        }
    }

    #[test]
    fn splitting_a_piece_and_compositing_changes_nothing() {
        let (c0, c1) = (DVec3::new(0.2, 0.4, 0.9), DVec3::new(1.0, 0.3, 0.0));
        let (length, tau0, tau1) = (1.3, 0.4, 4.1);
        let whole = integrate_piece(length, c0, c1, tau0, tau1);
        let mut parts = Composite::default();
        let cuts = [0.0, 0.1, 0.45, 0.5, 0.93, 1.0];
        for w in cuts.windows(2) {
            let lerp = |f: f64| (c0 + (c1 - c0) * f, tau0 + (tau1 - tau0) * f);
            let ((ca, ta), (cb, tb)) = (lerp(w[0]), lerp(w[1]));
            parts.add(integrate_piece(length * (w[1] - w[0]), ca, cb, ta, tb));
        }
        assert!(relative_error(parts.rgb, whole.emission) < 1e-14);
        assert!((parts.optical_depth - whole.optical_depth).abs() < 1e-14);
        let mut single = Composite::default();
        single.add(whole);
        assert!((single.alpha() - (1.0 - whole.transmittance())).abs() < 1e-15);
    }

    #[test]
    fn alpha_of_a_thin_medium_has_no_cancellation() {
        let mut state = Composite::default();
        state.add(integrate_piece(1.0, DVec3::ONE, DVec3::ONE, 1e-14, 1e-14));
        assert!((state.alpha() - 1e-14).abs() < 1e-28);
        assert!((state.rgb.x - 1e-14).abs() < 1e-28);
    }
}
