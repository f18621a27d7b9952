//! The catalogue's cases on the shipped meshes: axis views of `forebody.vtu` and `cube.vtu`.

use super::{axes, case, constant, ortho};
use crate::stress::{Case, MeshSpec, TfSpec};
use glam::DVec3;

/// Axis views of the shipped meshes along ±x, ±y, ±z, sizes 64² to 512², odd ones too.
pub(super) fn shipped_views(c: &mut Vec<Case>) {
    let fb_centre = DVec3::new(1.0, 0.0, 0.0);
    c.push(case(
        "fb-axis-x-256",
        "the reported view: rays tangent to the cavity's cylinder",
        MeshSpec::Shipped("forebody.vtu"),
        ortho(DVec3::new(-6.0, 0.0, 0.0), DVec3::ZERO, DVec3::Z, 1.2),
        TfSpec::Shipped("tf_fb.json"),
        (256, 256),
    ));
    c.push(
        case(
            "fb-axis-x-zoom-129",
            "the reported view at an odd size (CI's copy; 256² is tests/stress_leaks.rs')",
            MeshSpec::Shipped("forebody.vtu"),
            ortho(DVec3::new(-6.0, 0.0, 0.0), DVec3::ZERO, DVec3::Z, 1.2),
            TfSpec::Shipped("tf_fb.json"),
            (129, 129),
        )
        .ci(),
    );
    let mut tau_case = case(
        "fb-axis-x-256-tau",
        "constant τ: the chords of the reported view, cavity re-entries",
        MeshSpec::Shipped("forebody.vtu"),
        ortho(DVec3::new(-6.0, 0.0, 0.0), DVec3::ZERO, DVec3::Z, 1.2),
        constant(0.2),
        (256, 256),
    )
    .exact_only();
    tau_case.bounds.chord_rel = 1e-4;
    tau_case.bound_note = Some(
        "rays grazing the cavity's faceted cylinder: f32 places a crossing to the side \
         value's error over the sine of the grazing angle (tests/stress_leaks.rs)",
    );
    c.push(tau_case);
    let sizes = [97, 64, 128, 199, 512, 333];
    for ((axis, forward, up), size) in axes().into_iter().zip(sizes) {
        let k = case(
            format!("fb-axis-{axis}-{size}"),
            "axis view of the whole forebody box",
            MeshSpec::Shipped("forebody.vtu"),
            ortho(fb_centre - forward * 12.0, fb_centre, up, 4.2),
            TfSpec::Shipped("tf_fb.json"),
            (size, size),
        );
        c.push(if size == 64 { k.ci() } else { k });
    }
    let sizes = [64, 255, 97, 128, 512, 101];
    for ((axis, forward, up), size) in axes().into_iter().zip(sizes) {
        let k = case(
            format!("cube-axis-{axis}-{size}"),
            "axis view of the shipped cube",
            MeshSpec::Shipped("cube.vtu"),
            ortho(-forward * 6.0, DVec3::ZERO, up, 1.05),
            TfSpec::Shipped("tf_cube.json"),
            (size, size),
        );
        c.push(if size == 64 { k.ci() } else { k });
    }
    c.push(
        case(
            "cube-axis-ny-96-tau",
            "constant τ through the shipped cube [−1, 1]³: analytic chords",
            MeshSpec::Shipped("cube.vtu"),
            ortho(DVec3::new(0.0, 6.0, 0.0), DVec3::ZERO, DVec3::Z, 1.05),
            constant(0.75),
            (96, 96),
        )
        .slab(-DVec3::ONE, DVec3::ONE)
        .ci(),
    );
}
