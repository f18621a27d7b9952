//! The catalogue's cases on where the eye is and how large the image: far eyes, near
//! planes on faces, eyes on a vertex, an edge, a face and in a sliver, image sizes at
//! the limits, one tet and two parts.

use super::{
    axis_ortho, axis_persp, case, constant, fit_angle, kuhn_unit, persp, CENTRE, TAU_UNIT,
};
use crate::camera::Camera;
use crate::stress::{Case, MeshSpec};
use glam::DVec3;

/// Far eyes, near planes on faces, eyes on a vertex, an edge, a face and in a sliver,
/// image sizes at the limits, one tet and two parts.
pub(super) fn eyes_and_sizes(c: &mut Vec<Case>) {
    let diag = DVec3::ONE.normalize();
    let box_diagonal = 3f64.sqrt();
    for (name, away, ci) in [("eye-far-1e3", 1e3, true), ("eye-far-1e6", 1e6, true)] {
        let distance = away * box_diagonal;
        c.push({
            let k = case(
                name,
                "perspective eye many mesh diagonals away (f32 far from the mesh)",
                kuhn_unit(8),
                persp(
                    CENTRE + diag * distance,
                    CENTRE,
                    DVec3::Z,
                    fit_angle(0.9, distance),
                ),
                constant(TAU_UNIT),
                (48, 48),
            )
            .unit_slab();
            // Before the rays were rebased near the mesh (CameraUniform::rebased) these
            // were 62.0 dB (1e3) and 10.6 dB (1e6) on twin and GPU alike.
            let k = if away == 1e6 {
                let mut k = k;
                k.bounds.cpu_chord_abs = 5e-9;
                k.bound_note = Some(
                    "f64 itself: the eye 1.7e6 from the box is off by its ulp, 2.3e-10, and \
                     so is every ray's chord (measured 5.5e-10 against the slab's alpha); \
                     the CPU chord bound is 5e-9 here, not 1e-12",
                );
                k
            } else {
                k
            };
            if ci {
                k.ci()
            } else {
                k
            }
        });
    }
    c.push(
        case(
            "near-on-exterior-face",
            "orthographic near plane exactly on the face z = 0",
            kuhn_unit(8),
            Camera {
                clipping_range: (2.0, f64::INFINITY),
                ..axis_ortho(DVec3::Z, DVec3::Y)
            }
            .with_position_z(-2.0),
            constant(TAU_UNIT),
            (64, 64),
        )
        .unit_slab(),
    );
    c.push(
        case(
            "near-on-interior-face",
            "perspective near plane exactly on the grid plane z = ½",
            kuhn_unit(8),
            Camera {
                clipping_range: (2.5, f64::INFINITY),
                ..axis_persp(DVec3::Z, DVec3::Y).with_position_z(-2.0)
            },
            constant(TAU_UNIT),
            (63, 63),
        )
        .unit_slab()
        .ci(),
    );
    let inside = |eye: DVec3| persp(eye, eye + DVec3::new(0.4, 0.3, 0.2), DVec3::Z, 90.0);
    for (name, eye, about, ci) in [
        (
            "eye-on-vertex",
            CENTRE,
            "perspective eye exactly on a grid vertex",
            false,
        ),
        (
            "eye-on-edge",
            DVec3::new(0.5, 0.5, 0.5625),
            "perspective eye exactly on a z edge",
            true,
        ),
        (
            "eye-on-face",
            DVec3::new(0.53, 0.59, 0.5),
            "perspective eye exactly inside a face (z = ½)",
            false,
        ),
    ] {
        let k = case(
            name,
            about,
            kuhn_unit(8),
            inside(eye),
            constant(TAU_UNIT),
            (48, 48),
        )
        .unit_slab();
        c.push(if ci { k.ci() } else { k });
    }
    let layer_z = 2.0 / 6.0 + 0.5e-6 / 6.0;
    c.push(
        case(
            "eye-in-sliver",
            "perspective eye inside a sliver of the squashed layer",
            MeshSpec::Squashed {
                n: 6,
                layer: 2,
                gap: 1e-6,
            },
            inside(DVec3::new(0.41, 0.47, layer_z)),
            constant(TAU_UNIT),
            (48, 48),
        )
        .unit_slab(),
    );
    let view = persp(
        CENTRE + DVec3::new(0.7, -0.5, 0.5).normalize() * 3.0,
        CENTRE,
        DVec3::Z,
        fit_angle(0.9, 3.0),
    );
    for (name, size) in [
        ("size-1x1", (1, 1)),
        ("size-7x3", (7, 3)),
        ("size-4096x16", (4096, 16)),
    ] {
        c.push(
            case(
                name,
                "image size at the limits",
                kuhn_unit(4),
                view.clone(),
                constant(TAU_UNIT),
                size,
            )
            .unit_slab()
            .ci(),
        );
    }
    c.push(
        case(
            "one-tet",
            "a mesh of one tet, chords from the reference",
            MeshSpec::OneTet,
            persp(
                DVec3::new(1.6, 1.9, 1.4),
                DVec3::splat(0.25),
                DVec3::Z,
                fit_angle(0.8, 2.9),
            ),
            constant(TAU_UNIT),
            (48, 48),
        )
        .ci(),
    );
    c.push(
        case(
            "two-parts",
            "two disconnected boxes, one ray through both",
            MeshSpec::TwoParts { n: 4 },
            persp(
                DVec3::new(-2.0, 0.3, 0.6),
                DVec3::new(1.25, 0.5, 0.5),
                DVec3::Z,
                45.0,
            ),
            constant(TAU_UNIT),
            (64, 48),
        )
        .unit_slab()
        .slab(DVec3::new(1.5, 0.0, 0.0), DVec3::new(2.5, 1.0, 1.0))
        .ci(),
    );
}

trait WithPosition {
    fn with_position_z(self, z: f64) -> Self;
}

impl WithPosition for Camera {
    /// The camera moved along z to `z` (focal point moved with it).
    fn with_position_z(mut self, z: f64) -> Self {
        let shift = z - self.position.z;
        self.position.z += shift;
        self.focal_point.z += shift;
        self
    }
}
