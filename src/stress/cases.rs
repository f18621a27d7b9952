//! The stress catalogue: every case built in code from fixed numbers and seeds, so two
//! builds are identical. Names read mesh-view-size (`kuhn8-axis-z-ortho`,
//! `fb-axis-x-256`, `cube-axis-ny-97`); `ci` marks the subset CI runs.

use super::meshes::SplitMix64;
use super::{Bounds, Case, MeshSpec, TfSpec};
use crate::camera::Camera;
use crate::gpu::twin::Integrator;
use crate::transfer::TransferFunction;
use glam::DVec3;

const EXACT: Integrator = Integrator::Exact;
/// Half the paper's Δt: the fixed integrator every case with a fixed run uses.
const FIXED: Integrator = Integrator::Fixed { dt_scale: 0.5 };
/// A τ that gives the unit cube's longest chords (√3) an alpha of 0.93: the chord
/// −ln(1 − α)/τ stays well conditioned in f32.
const TAU_UNIT: f64 = 1.5;

fn case(
    name: impl Into<String>,
    about: &'static str,
    mesh: MeshSpec,
    camera: Camera,
    tf: TfSpec,
    (width, height): (u32, u32),
) -> Case {
    Case {
        name: name.into(),
        about,
        mesh,
        camera,
        tf,
        width,
        height,
        integrators: vec![EXACT, FIXED],
        slabs: None,
        bounds: Bounds::DEFAULT,
        bound_note: None,
        known_failure: None,
        ci: false,
    }
}

impl Case {
    fn ci(mut self) -> Self {
        self.ci = true;
        self
    }

    /// The mesh is the box `lo..hi`: its chords are analytic.
    fn slab(mut self, lo: DVec3, hi: DVec3) -> Self {
        self.slabs.get_or_insert_with(Vec::new).push((lo, hi));
        self
    }

    fn unit_slab(self) -> Self {
        self.slab(DVec3::ZERO, DVec3::ONE)
    }

    fn known(mut self, note: &'static str) -> Self {
        self.known_failure = Some(note);
        self
    }

    fn exact_only(mut self) -> Self {
        self.integrators = vec![EXACT];
        self
    }
}

fn kuhn_unit(n: usize) -> MeshSpec {
    MeshSpec::Kuhn {
        cells: [n; 3],
        lo: DVec3::ZERO,
        hi: DVec3::ONE,
    }
}

fn constant(tau: f64) -> TfSpec {
    TfSpec::Constant { tau }
}

/// Steep τ with breakpoints inside the radial field's [0, 1] (as tests/support's).
fn steep() -> TfSpec {
    TfSpec::Explicit(TransferFunction {
        color: vec![
            (-0.2, [1.0, 0.0, 0.0]),
            (0.3, [0.0, 1.0, 0.0]),
            (0.7, [0.0, 0.0, 1.0]),
            (1.2, [1.0, 1.0, 1.0]),
        ],
        tau: vec![(-0.2, 0.5), (0.1, 3.0), (0.5, 0.2), (0.9, 6.0), (1.2, 1.0)],
    })
}

/// The colour ramp of `steep` with the given τ points.
fn with_tau(tau: Vec<(f64, f64)>) -> TfSpec {
    let TfSpec::Explicit(mut tf) = steep() else {
        unreachable!()
    };
    tf.tau = tau;
    TfSpec::Explicit(tf)
}

const CENTRE: DVec3 = DVec3::splat(0.5);

/// An orthographic view of the unit cube along `forward`, parallel scale ¼, shifted by
/// 1/256 across: at 64² the pixel centres lie exactly on multiples of 1/128, so on
/// every vertex and edge of 4³, 8³ and 16³ Kuhn grids seen end-on.
fn axis_ortho(forward: DVec3, up: DVec3) -> Camera {
    let across = DVec3::ONE - forward.abs();
    let centre = CENTRE + across / 256.0;
    Camera {
        parallel: true,
        parallel_scale: 0.25,
        ..Camera::new(centre - forward * 3.0, centre, up)
    }
}

/// A perspective view along `forward` from 2.5 before the near face, on the grid line
/// through the centre (an odd image puts its middle ray along edges).
fn axis_persp(forward: DVec3, up: DVec3) -> Camera {
    Camera {
        view_angle: 25.0,
        ..Camera::new(CENTRE - forward * 3.0, CENTRE, up)
    }
}

fn ortho(position: DVec3, focal: DVec3, up: DVec3, scale: f64) -> Camera {
    Camera {
        parallel: true,
        parallel_scale: scale,
        ..Camera::new(position, focal, up)
    }
}

fn persp(position: DVec3, focal: DVec3, up: DVec3, view_angle: f64) -> Camera {
    Camera {
        view_angle,
        ..Camera::new(position, focal, up)
    }
}

/// The view angle (degrees) that fits a sphere of `radius` seen from `distance`.
fn fit_angle(radius: f64, distance: f64) -> f64 {
    2.0 * (radius / distance).asin().to_degrees()
}

/// The six axis directions with a name and an up vector.
fn axes() -> [(&'static str, DVec3, DVec3); 6] {
    [
        ("x", DVec3::X, DVec3::Z),
        ("nx", -DVec3::X, DVec3::Z),
        ("y", DVec3::Y, DVec3::Z),
        ("ny", -DVec3::Y, DVec3::Z),
        ("z", DVec3::Z, DVec3::Y),
        ("nz", -DVec3::Z, DVec3::Y),
    ]
}

/// The whole catalogue, in a fixed order.
pub fn catalogue() -> Vec<Case> {
    let mut c = Vec::new();
    kuhn_views(&mut c);
    shipped_views(&mut c);
    degenerate(&mut c);
    transforms_and_tfs(&mut c);
    eyes_and_sizes(&mut c);
    random(&mut c);
    c
}

/// Rays exactly through vertices, along edges and inside faces of Kuhn grids.
fn kuhn_views(c: &mut Vec<Case>) {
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

/// Axis views of the shipped meshes along ±x, ±y, ±z, sizes 64² to 512², odd ones too.
fn shipped_views(c: &mut Vec<Case>) {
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

/// Slivers, needles and zero-volume tets.
fn degenerate(c: &mut Vec<Case>) {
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

/// Far from the origin, tiny and huge scales, and transfer functions at their limits.
fn transforms_and_tfs(c: &mut Vec<Case>) {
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
    c.push(case(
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
    ));
    let mut rng = SplitMix64(1000);
    let tau: Vec<(f64, f64)> = (0..1000)
        .map(|k| (k as f64 / 999.0, 4.0 * rng.unit()))
        .collect();
    c.push(
        case(
            "tf-1000-breakpoints",
            "τ with 1000 breakpoints on the field's range",
            kuhn_unit(8),
            view(),
            with_tau(tau),
            (48, 48),
        )
        .ci(),
    );
    c.push(
        case(
            "tf-step-1e-9",
            "a τ step from 0.2 to 5 over 1e-9 of field",
            kuhn_unit(8),
            view(),
            with_tau(vec![(-0.2, 0.2), (0.5, 0.2), (0.5 + 1e-9, 5.0), (1.2, 5.0)]),
            (48, 48),
        )
        .ci(),
    );
}

/// Far eyes, near planes on faces, eyes on a vertex, an edge, a face and in a sliver,
/// image sizes at the limits, one tet and two parts.
fn eyes_and_sizes(c: &mut Vec<Case>) {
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

/// Jittered Kuhn grids × random cameras, 20 seeds.
fn random(c: &mut Vec<Case>) {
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
        let k = if seed == 2 {
            k.known(
                "chord: relative chord error 1.6e-5 (bound 1e-5) at pixel (47, 29), image \
                 130 dB, max abs 3.6e-6, on twin and GPU alike (3.2e-5 before the rays were \
                 rebased near the mesh): one f32 crossing on a perspective ray through the \
                 jittered grid (march stage)",
            )
        } else {
            k
        };
        c.push(if seed < 10 { k.ci() } else { k });
    }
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
