//! The catalogue's numerical extremes: meshes far from the origin, tiny and huge scales,
//! and transfer functions at their limits.

use super::{case, constant, fit_angle, kuhn_unit, persp, with_tau, CENTRE, TAU_UNIT};
use crate::stress::meshes::SplitMix64;
use crate::stress::{Case, MeshSpec};
use glam::DVec3;

/// Far from the origin, tiny and huge scales, and transfer functions at their limits.
pub(super) fn transforms_and_tfs(c: &mut Vec<Case>) {
    let diag = DVec3::new(1.0, 0.7, 0.4).normalize();
    for (name, lo, size, ci) in [
        ("offset-1e6-cells-1e-3", DVec3::splat(1e6), 8e-3, true),
        ("scale-1e-6", DVec3::ZERO, 1e-6, true),
        ("scale-1e6", DVec3::ZERO, 1e6, false),
    ] {
        let hi = lo + DVec3::splat(size);
        let centre = (lo + hi) * 0.5;
        let k = case(
            name,
            "τ scaled by 1/scale: the unit cube's image",
            MeshSpec::Kuhn {
                cells: [8; 3],
                lo,
                hi,
            },
            persp(
                centre + diag * 3.0 * size,
                centre,
                DVec3::Z,
                fit_angle(0.9, 3.0),
            ),
            constant(TAU_UNIT / size),
            (64, 64),
        )
        .slab(lo, hi);
        let k = if lo.x == 1e6 {
            let mut k = k;
            k.bounds.cpu_chord_abs = 5e-7;
            k.bound_note = Some(
                "f64 itself: at 1e6 a coordinate's ulp is 1.2e-10, 1.5e-8 of the 8e-3 box, \
                 so the reference's and the slab's chords differ by that much and alpha \
                 (τ·size = 1.5) by up to ~1e-7 (measured 8.6e-8): the CPU chord bound \
                 is 5e-7, not 1e-12",
            );
            k
        } else {
            k
        };
        c.push(if ci { k.ci() } else { k });
    }
    let view = || {
        let d = DVec3::new(-0.6, 1.0, 0.5).normalize();
        persp(CENTRE + d * 3.0, CENTRE, DVec3::Z, fit_angle(0.9, 3.0))
    };
    c.push(
        case(
            "tau-zero",
            "τ = 0 everywhere: nothing visible",
            kuhn_unit(8),
            view(),
            with_tau(vec![(-0.2, 0.0), (1.2, 0.0)]),
            (48, 48),
        )
        .ci(),
    );
    c.push(
        case(
            "tau-opaque",
            "τ = 1e4: one tet is opaque",
            kuhn_unit(8),
            view(),
            with_tau(vec![(-0.2, 1e4), (1.2, 1e4)]),
            (48, 48),
        )
        .ci(),
    );
    let mut jump = case(
        "tau-jump-1e6-one-tet",
        "τ from 1e-3 to 1e3 across one tet",
        MeshSpec::OneTet,
        persp(
            DVec3::new(1.6, 1.9, 1.4),
            DVec3::splat(0.25),
            DVec3::Z,
            fit_angle(0.8, 2.9),
        ),
        with_tau(vec![(0.0, 1e-3), (1.0, 1e3)]),
        (48, 48),
    );
    // Measured 24.9 dB, max abs 0.21, on twin and GPU alike, at the commit before this
    // bound was stated too: a discretisation error, not f32's.
    jump.bounds.approx_min_psnr_db = 20.0;
    jump.bounds.approx_max_abs = 0.3;
    jump.bound_note = Some(
        "fixed Δt (half the paper's) samples τ that grows 1e6× inside the one tet a few \
         times per ray, so its error is the lattice's (24.9 dB); the exact integrator \
         keeps the default bounds (107.7 dB)",
    );
    c.push(jump);
    let mut rng = SplitMix64(1000);
    let tau: Vec<(f64, f64)> = (0..1000)
        .map(|k| (k as f64 / 999.0, 4.0 * rng.unit()))
        .collect();
    let mut many = case(
        "tf-1000-breakpoints",
        "τ with 1000 breakpoints on the field's range",
        kuhn_unit(8),
        view(),
        with_tau(tau),
        (48, 48),
    )
    .ci();
    // Measured 35.3 dB, max abs 0.19 (twin and GPU) when adaptive and preintegrated
    // joined the suite.
    many.bounds.approx_max_abs = 0.3;
    many.bound_note = Some(
        "a 64² pre-integration table has 64 samples for 1000 breakpoints of τ: it cannot \
         hold them, so its error is its resolution's (35.3 dB, max abs 0.19); exact, \
         fixed and adaptive keep well inside the default bounds",
    );
    c.push(many);
    let mut step = case(
        "tf-step-1e-9",
        "a τ step from 0.2 to 5 over 1e-9 of field",
        kuhn_unit(8),
        view(),
        with_tau(vec![(-0.2, 0.2), (0.5, 0.2), (0.5 + 1e-9, 5.0), (1.2, 5.0)]),
        (48, 48),
    )
    .ci();
    // Measured when adaptive and preintegrated joined the suite (twin and GPU alike):
    // adaptive 52.3 dB, max abs 0.12; preintegrated 41.6 dB, max abs 0.24.
    step.bounds.approx_max_abs = 0.3;
    step.bound_note = Some(
        "the sampling integrators' lookup table turns the step into a ramp one cell wide \
         (1.7e-4 of the field), and a 64² pre-integration table one 1/63 of the range \
         wide: adaptive 52.3 dB, max abs 0.12, preintegrated 41.6 dB, max abs 0.24; \
         exact keeps the default bounds",
    );
    c.push(step);
}
