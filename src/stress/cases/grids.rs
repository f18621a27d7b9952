//! The catalogue's cases on Kuhn grids: rays through vertices, along edges and in faces,
//! slivers, needles and zero-volume tets, and jittered grids under random cameras.

use super::{
    axis_ortho, axis_persp, case, constant, fit_angle, kuhn_unit, ortho, persp, steep, CENTRE,
    TAU_UNIT,
};
use crate::stress::meshes::SplitMix64;
use crate::stress::{Case, MeshSpec};
use glam::DVec3;

/// Rays exactly through vertices, along edges and inside faces of Kuhn grids.
pub(super) fn kuhn_views(c: &mut Vec<Case>) {
    let s = (64, 64);
    for n in [4, 8, 16] {
        c.push(
            case(
                format!("kuhn{n}-axis-z-ortho"),
                "rays through every vertex and along every z edge",
                kuhn_unit(n),
                axis_ortho(DVec3::Z, DVec3::Y),
                constant(TAU_UNIT),
                s,
            )
            .unit_slab()
            .ci(),
        );
    }
    for (axis, forward, up, ci) in [
        ("x", DVec3::X, DVec3::Z, true),
        ("y", DVec3::Y, DVec3::Z, false),
        ("nz", -DVec3::Z, DVec3::Y, false),
    ] {
        let k = case(
            format!("kuhn8-axis-{axis}-ortho"),
            "rays through vertices and along edges",
            kuhn_unit(8),
            axis_ortho(forward, up),
            constant(TAU_UNIT),
            s,
        )
        .unit_slab();
        c.push(if ci { k.ci() } else { k });
    }
    c.push(
        case(
            "kuhn8-axis-z-persp",
            "the middle ray along the z edges through the centre",
            kuhn_unit(8),
            axis_persp(DVec3::Z, DVec3::Y),
            constant(TAU_UNIT),
            (63, 63),
        )
        .unit_slab()
        .ci(),
    );
    c.push(
        case(
            "kuhn16-axis-x-persp",
            "the middle ray along x edges",
            kuhn_unit(16),
            axis_persp(DVec3::X, DVec3::Z),
            constant(TAU_UNIT),
            (63, 63),
        )
        .unit_slab(),
    );
    let diag = DVec3::ONE.normalize();
    c.push(
        case(
            "kuhn4-diag-ortho",
            "along the Kuhn tets' shared main diagonal",
            kuhn_unit(4),
            ortho(CENTRE + diag * 3.0, CENTRE, DVec3::Z, 0.9),
            steep(),
            s,
        )
        .ci(),
    );
    c.push(
        case(
            "kuhn8-diag-ortho",
            "along the main diagonals (Kuhn edges)",
            kuhn_unit(8),
            ortho(CENTRE - diag * 3.0, CENTRE, DVec3::Z, 0.9),
            constant(TAU_UNIT),
            s,
        )
        .unit_slab()
        .ci(),
    );
    c.push(
        case(
            "kuhn16-diag-persp",
            "perspective from a diagonal",
            kuhn_unit(16),
            persp(CENTRE + diag * 3.0, CENTRE, DVec3::Z, fit_angle(0.9, 3.0)),
            steep(),
            s,
        )
        .ci(),
    );
    c.push(
        case(
            "kuhn8-facediag-ortho",
            "along the face diagonals (Kuhn edges) in xy",
            kuhn_unit(8),
            ortho(
                CENTRE + DVec3::new(1.0, 1.0, 0.0) * 2.0,
                CENTRE,
                DVec3::Z,
                0.8,
            ),
            constant(TAU_UNIT),
            s,
        )
        .unit_slab(),
    );
    // 65² at parallel scale 65/128: pixel centres at exactly i/64, so the first and
    // last rows and columns lie in the box's side faces.
    c.push(
        case(
            "kuhn8-grazing-faces",
            "rays in the exterior side faces (either side may take them)",
            kuhn_unit(8),
            ortho(DVec3::new(0.5, 0.5, -3.0), CENTRE, DVec3::Y, 65.0 / 128.0),
            constant(TAU_UNIT),
            (65, 65),
        )
        .unit_slab()
        .ci(),
    );
}

/// Slivers, needles and zero-volume tets.
pub(super) fn degenerate(c: &mut Vec<Case>) {
    let needle = MeshSpec::Kuhn {
        cells: [1, 1, 1],
        lo: DVec3::ZERO,
        hi: DVec3::new(1e-4, 1e-4, 1.0),
    };
    c.push(
        case(
            "needle-axis-z",
            "six needles of aspect 1e4, viewed along their length",
            needle,
            ortho(
                DVec3::new(5e-5, 5e-5, -1.0),
                DVec3::new(5e-5, 5e-5, 0.5),
                DVec3::Y,
                6e-5,
            ),
            constant(TAU_UNIT),
            (48, 48),
        )
        .slab(DVec3::ZERO, DVec3::new(1e-4, 1e-4, 1.0))
        .exact_only()
        .ci(),
    );
    let plate_hi = DVec3::new(1.0, 1.0, 1e-4);
    let plate = MeshSpec::Kuhn {
        cells: [4, 4, 1],
        lo: DVec3::ZERO,
        hi: plate_hi,
    };
    c.push(
        case(
            "sliver-plate-oblique",
            "slivers (dihedral angles ≪ 1°) seen obliquely in perspective",
            plate,
            persp(
                DVec3::new(-0.6, -0.9, 1.2),
                DVec3::new(0.5, 0.5, 0.0),
                DVec3::Z,
                50.0,
            ),
            constant(3e3),
            (64, 64),
        )
        .slab(DVec3::ZERO, plate_hi)
        .exact_only(),
    );
    for (name, gap, about, ci) in [
        (
            "sliver-layer-persp",
            1e-6,
            "a layer of slivers inside a good 6³ grid",
            false,
        ),
        (
            "nearzero-layer-persp",
            1e-12,
            "near-zero-volume tets inside a good grid",
            false,
        ),
        (
            "zero-layer-persp",
            0.0,
            "exactly zero-volume tets inside a good grid",
            true,
        ),
    ] {
        let diag = DVec3::new(1.0, 0.8, 0.6).normalize();
        let k = case(
            name,
            about,
            MeshSpec::Squashed {
                n: 6,
                layer: 2,
                gap,
            },
            persp(CENTRE + diag * 3.0, CENTRE, DVec3::Z, fit_angle(0.9, 3.0)),
            constant(TAU_UNIT),
            (64, 64),
        )
        .unit_slab();
        c.push(if ci { k.ci() } else { k });
    }
}

/// Jittered Kuhn grids × random cameras, 20 seeds.
pub(super) fn random(c: &mut Vec<Case>) {
    for seed in 0..20u64 {
        let mut rng = SplitMix64(0x5EED_0000 + seed);
        let dir = loop {
            let d = DVec3::new(rng.signed(), rng.signed(), rng.signed());
            if d.length() > 0.2 && d.length() <= 1.0 {
                break d.normalize();
            }
        };
        let up = if dir.z.abs() > 0.9 {
            DVec3::Y
        } else {
            DVec3::Z
        };
        let distance = 2.5 + 1.5 * rng.unit();
        let orthographic = rng.unit() < 0.5;
        let size = 32 + (rng.next_u64() % 33) as u32;
        let position = CENTRE + dir * distance;
        let camera = if orthographic {
            ortho(position, CENTRE, up, 0.9)
        } else {
            persp(position, CENTRE, up, fit_angle(0.9, distance))
        };
        let k = case(
            format!("jitter-s{seed:02}"),
            "jittered 6³ Kuhn grid, random camera",
            MeshSpec::Jittered {
                n: 6,
                seed,
                amplitude: 0.12,
            },
            camera,
            constant(TAU_UNIT),
            (size, size),
        )
        .unit_slab();
        c.push(if seed < 10 { k.ci() } else { k });
    }
}
