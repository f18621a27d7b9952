//! The CPU twins of the GPU's raster and march stages (`tetcast::gpu::twin`, f32) against
//! the exact f64 reference renderer and against analytic and independent truths: Kuhn
//! grids viewed along axes (rays along edges and through vertices), the shared cube and
//! forebody (cavity, near-plane cut, eye in the mesh), constant-τ watertightness, the
//! entry lists against an f64 ray–triangle test, `Fixed` converging to `Exact`, early
//! ray termination. Images are judged by the one tolerance helper.

mod support;

use glam::DVec3;
use std::sync::OnceLock;
use tetcast::camera::Camera;
use tetcast::film::{assert_images_close, compare, Image};
use tetcast::gpu::twin::march::line_enters_face;
use tetcast::gpu::twin::{pixel_ray, render_twin, Integrator, TwinOptions, TwinScene, TwinStats};
use tetcast::mesh::generate::MeshKind;
use tetcast::transfer::TransferFunction;

use support::{
    axis_camera, constant_tf, forebody_eye_inside, grid_shared, load_shared, reference, slab,
    steep_tf, Shared,
};

/// The GPU issue's accuracy target for `exact`, termination off, against the reference.
const MIN_PSNR_DB: f64 = 60.0;
const MAX_ABS: f64 = 2e-3;

const OFF: TwinOptions = TwinOptions {
    integrator: Integrator::Exact,
    termination: 1.0,
};

fn cube() -> &'static Shared {
    static CUBE: OnceLock<Shared> = OnceLock::new();
    CUBE.get_or_init(|| load_shared("cube.vtu", "cam_cube.json", "tf_cube.json"))
}

fn forebody() -> &'static Shared {
    static FOREBODY: OnceLock<Shared> = OnceLock::new();
    FOREBODY.get_or_init(|| load_shared("forebody.vtu", "cam_fb.json", "tf_fb.json"))
}

fn twin(s: &Shared, camera: &Camera, size: u32, opts: &TwinOptions) -> (Image, TwinStats) {
    render_twin(
        &s.mesh,
        &s.topology,
        &s.field,
        &s.tf,
        camera,
        size,
        size,
        opts,
    )
}

/// Twin `Exact` (termination off) against the reference at the target; no ray
/// may hit the step cap.
fn check_against_reference(name: &str, s: &Shared, camera: &Camera, size: u32) -> TwinStats {
    let expected = reference(s, camera, size);
    let (actual, stats) = twin(s, camera, size, &OFF);
    eprintln!(
        "{name}: {}, {stats:?}",
        compare(&actual, &expected).unwrap()
    );
    assert_images_close(name, &actual, &expected, MIN_PSNR_DB, MAX_ABS);
    assert_eq!(stats.step_cap_hits, 0, "{name}: step cap hit");
    stats
}

const AXES: [(DVec3, DVec3); 3] = [
    (DVec3::NEG_Z, DVec3::Y),
    (DVec3::X, DVec3::Z),
    (DVec3::NEG_Y, DVec3::X),
];

#[test]
fn kuhn_grid_seen_along_axes_matches_the_reference() {
    for (k, (forward, up)) in AXES.into_iter().enumerate() {
        let s = grid_shared(MeshKind::Kuhn, 8, steep_tf(), axis_camera(forward, up));
        let stats = check_against_reference(&format!("twin-kuhn-axis-{k}"), &s, &s.camera, 64);
        assert_eq!(
            stats.fallback_steps, 0,
            "axis {k}: exact ties need no fallback"
        );
    }
}

#[test]
fn shared_cube_in_perspective_and_orthographic_matches_the_reference() {
    let s = cube();
    check_against_reference("twin-cube-perspective", s, &s.camera, 96);
    let ortho = Camera {
        parallel: true,
        parallel_scale: 1.8,
        ..s.camera.clone()
    };
    check_against_reference("twin-cube-orthographic", s, &ortho, 96);
    // The near plane through the middle of the cube, orthographic: entries before it
    // are walked but integrated only from t_near.
    let distance = (s.camera.position - s.camera.focal_point).length();
    let cut = Camera {
        clipping_range: (distance, f64::INFINITY),
        ..ortho
    };
    check_against_reference("twin-cube-orthographic-near-cut", s, &cut, 64);
}

#[test]
fn forebody_through_the_cavity_with_a_near_cut_and_from_inside_matches_the_reference() {
    let s = forebody();
    // Rays pass the body (the cavity): they exit at it and re-enter behind it.
    let stats = check_against_reference("twin-forebody", s, &s.camera, 96);
    assert!(
        stats.entries > stats.rays,
        "some rays must re-enter: {stats:?}"
    );
    let near = Camera {
        clipping_range: (4.5, f64::INFINITY),
        ..s.camera.clone()
    };
    check_against_reference("twin-forebody-near-cut", s, &near, 64);
    // The eye inside the mesh: every ray starts in the eye's tet as well.
    let inside = forebody_eye_inside();
    let scene = TwinScene::new(&s.mesh, &s.topology, &s.field, &s.tf);
    assert!(
        scene.prepare(&inside, 8, 8).eye.is_some(),
        "eye in the mesh"
    );
    let stats = check_against_reference("twin-forebody-eye-inside", s, &inside, 64);
    assert!(stats.rays == 64 * 64 && stats.entries >= stats.rays);
}

#[test]
fn constant_tau_on_a_kuhn_grid_is_watertight() {
    let tau = 2.0;
    let oblique = Camera::new(
        DVec3::new(2.3, -1.6, 1.9),
        DVec3::new(0.5, 0.45, 0.55),
        DVec3::Z,
    );
    let oblique_ortho = Camera {
        parallel: true,
        parallel_scale: 0.9,
        ..oblique.clone()
    };
    let views = [
        ("oblique-perspective", oblique, 5, 80),
        ("oblique-orthographic", oblique_ortho, 5, 80),
        ("axis", axis_camera(DVec3::NEG_Z, DVec3::Y), 8, 64),
        ("axis-x", axis_camera(DVec3::X, DVec3::Z), 8, 64),
    ];
    for (name, camera, n, size) in views {
        let s = grid_shared(MeshKind::Kuhn, n, constant_tf(tau), camera.clone());
        let scene = TwinScene::new(&s.mesh, &s.topology, &s.field, &s.tf);
        let frame = scene.prepare(&camera, size, size);
        let (image, stats) = scene.march(&frame, &OFF);
        assert_eq!(stats.step_cap_hits, 0, "{name}");
        let rays = camera.rays(size, size);
        let mut covered = 0;
        for j in 0..size {
            for i in 0..size {
                let ray = rays.ray(i, j);
                let in_boundary_plane = (0..3)
                    .any(|a| ray.dir[a] == 0.0 && (ray.origin[a] == 0.0 || ray.origin[a] == 1.0));
                if in_boundary_plane {
                    continue;
                }
                let chord = slab(ray.origin, ray.dir, DVec3::ZERO, DVec3::ONE, ray.t_near);
                let want = -(-tau * chord).exp_m1();
                let got = image.rgba[image.index(i, j)][3] as f64;
                assert!(
                    (got - want).abs() <= 1e-5,
                    "{name}: pixel ({i}, {j}): alpha {got} vs 1 − exp(−τL) = {want}"
                );
                // A convex box: one entry where the ray crosses it, never two.
                let line = pixel_ray(&frame.camera, i, j).decision_line();
                let count = frame
                    .entries
                    .pixel(i, j)
                    .iter()
                    .filter(|e| {
                        let f = scene.arrays.exterior_faces[e.face as usize];
                        line_enters_face(&scene.arrays, &line, f.tet(), f.local_face() as usize)
                    })
                    .count();
                assert!(count <= 1, "{name}: pixel ({i}, {j}) entered {count} times");
                if chord > 1e-4 {
                    assert_eq!(count, 1, "{name}: crack at pixel ({i}, {j})");
                    covered += 1;
                }
            }
        }
        assert!(
            covered > (size * size / 8) as usize,
            "{name}: the box is in view"
        );
    }
}

/// f64 Möller–Trumbore: the t where `origin + t dir` crosses the triangle, if it does.
fn ray_triangle(origin: DVec3, dir: DVec3, [p0, p1, p2]: [DVec3; 3]) -> Option<f64> {
    let (e1, e2) = (p1 - p0, p2 - p0);
    let h = dir.cross(e2);
    let det = e1.dot(h);
    if det == 0.0 {
        return None;
    }
    let s = origin - p0;
    let u = s.dot(h) / det;
    let q = s.cross(e1);
    let v = dir.dot(q) / det;
    ((0.0..=1.0).contains(&u) && v >= 0.0 && u + v <= 1.0).then(|| e2.dot(q) / det)
}

/// Distance from `p` to the segment `a`–`b` (2-D, pixels).
fn segment_distance(p: (f64, f64), a: (f64, f64), b: (f64, f64)) -> f64 {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let len2 = dx * dx + dy * dy;
    let w = if len2 > 0.0 {
        (((p.0 - a.0) * dx + (p.1 - a.1) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    ((p.0 - a.0 - w * dx).powi(2) + (p.1 - a.1 - w * dy).powi(2)).sqrt()
}

#[test]
fn entry_lists_are_the_visible_faces_each_ray_crosses_sorted_by_t() {
    // A tunnel (rays leave through its walls and come back) seen obliquely.
    let camera = Camera::new(
        DVec3::new(0.9, 0.1, 2.6),
        DVec3::new(0.5, 0.5, 0.5),
        DVec3::Y,
    );
    let (w, h) = (56u32, 48u32);
    let s = grid_shared(MeshKind::Tunnel, 6, steep_tf(), camera.clone());
    let scene = TwinScene::new(&s.mesh, &s.topology, &s.field, &s.tf);
    let frame = scene.prepare(&camera, w, h);
    let lists = &frame.entries;
    // The layout: an exclusive prefix sum of the counts, and the total.
    let mut sum = 0;
    for p in 0..(w * h) as usize {
        assert_eq!(lists.offsets[p], sum);
        sum += lists.counts[p];
    }
    assert_eq!((lists.total, lists.entries.len()), (sum, sum as usize));

    // The independent truth in f64: faces facing the eye, projected, crossed.
    let eye = camera.position;
    let aspect = w as f64 / h as f64;
    let to_pixel = |p: DVec3| {
        let ndc = camera.to_ndc(p, aspect);
        (
            (ndc.x + 1.0) * 0.5 * w as f64,
            (1.0 - ndc.y) * 0.5 * h as f64,
        )
    };
    let faces: Vec<(u32, [DVec3; 3], DVec3)> = s
        .topology
        .exterior_faces
        .iter()
        .enumerate()
        .filter_map(|(id, f)| {
            let p = f.vertices.map(|v| s.mesh.points[v as usize]);
            let n = (p[1] - p[0]).cross(p[2] - p[0]).normalize();
            (n.dot(p[0] - eye) < 0.0).then_some((id as u32, p, n))
        })
        .collect();
    let projected: Vec<[(f64, f64); 3]> = faces.iter().map(|f| f.1.map(to_pixel)).collect();
    let (mut checked, mut multiple) = (0, 0);
    for j in 0..h {
        for i in 0..w {
            let centre = (i as f64 + 0.5, j as f64 + 0.5);
            let near_edge = projected.iter().any(|tri| {
                (0..3).any(|k| segment_distance(centre, tri[k], tri[(k + 1) % 3]) <= 1e-3)
            });
            let ray = camera.ray(i, j, w, h);
            let mut want: Vec<(f64, u32)> = Vec::new();
            let mut edge_on = false;
            for (id, p, n) in &faces {
                if let Some(t) = ray_triangle(ray.origin, ray.dir, *p) {
                    if t > 0.0 {
                        want.push((t, *id));
                        edge_on |= n.dot(ray.dir).abs() < 1e-3;
                    }
                }
            }
            let got = lists.pixel(i, j);
            assert!(
                got.windows(2)
                    .all(|e| (e[0].t, e[0].face) <= (e[1].t, e[1].face)),
                "pixel ({i}, {j}): not sorted: {got:?}"
            );
            if near_edge || edge_on {
                continue;
            }
            want.sort_by(|a, b| a.0.total_cmp(&b.0));
            // The candidates the march enters (the raster proposes with a margin).
            let line = pixel_ray(&frame.camera, i, j).decision_line();
            let got: Vec<_> = got
                .iter()
                .copied()
                .filter(|e| {
                    let f = scene.arrays.exterior_faces[e.face as usize];
                    line_enters_face(&scene.arrays, &line, f.tet(), f.local_face() as usize)
                })
                .collect();
            let ids: Vec<u32> = got.iter().map(|e| e.face).collect();
            let want_ids: Vec<u32> = want.iter().map(|e| e.1).collect();
            assert_eq!(ids, want_ids, "pixel ({i}, {j})");
            // Entry t runs from the ray's rebased origin (CameraUniform::rebased).
            let offset = pixel_ray(&frame.camera, i, j).t_offset as f64;
            for (e, (t, _)) in got.iter().zip(&want) {
                assert!(
                    (e.t as f64 + offset - t).abs() <= 1e-5,
                    "pixel ({i}, {j}): t {} vs {t}",
                    e.t
                );
            }
            checked += 1;
            multiple += (ids.len() > 1) as u32;
        }
    }
    assert!(
        checked > (w * h / 2) as usize && multiple > 50,
        "{checked} {multiple}"
    );
}

#[test]
fn fixed_converges_toward_exact_as_dt_shrinks() {
    let s = cube();
    let size = 48;
    let expected = reference(s, &s.camera, size);
    let psnr: Vec<f64> = [1.0, 0.5, 0.25]
        .into_iter()
        .map(|dt_scale| {
            let opts = TwinOptions {
                integrator: Integrator::Fixed { dt_scale },
                termination: 1.0,
            };
            let (image, stats) = twin(s, &s.camera, size, &opts);
            assert_eq!(stats.step_cap_hits, 0);
            compare(&image, &expected).unwrap().psnr_db
        })
        .collect();
    eprintln!("fixed PSNR at dt_scale 1, 0.5, 0.25: {psnr:?}");
    assert!(psnr[0] < psnr[1] && psnr[1] < psnr[2], "{psnr:?}");
    assert!(psnr[0] > 30.0, "{psnr:?}");
}

#[test]
fn adaptive_converges_toward_the_reference_as_its_bound_shrinks() {
    let s = cube();
    let size = 48;
    let expected = reference(s, &s.camera, size);
    let psnr: Vec<f64> = [3.0, 1.0, 0.1]
        .into_iter()
        .map(|dt_scale| {
            let opts = TwinOptions {
                integrator: Integrator::Adaptive { dt_scale },
                termination: 1.0,
            };
            let (image, stats) = twin(s, &s.camera, size, &opts);
            assert_eq!(stats.step_cap_hits, 0);
            compare(&image, &expected).unwrap().psnr_db
        })
        .collect();
    eprintln!("adaptive PSNR at dt_scale 3, 1, 0.1: {psnr:?}");
    assert!(psnr[0] < psnr[1] && psnr[1] < psnr[2], "{psnr:?}");
    assert!(psnr[1] > 60.0, "{psnr:?}");
}

#[test]
fn termination_changes_a_pixel_by_at_most_what_is_left_behind_it() {
    let s = cube();
    // Four times the cube's τ, so that many rays reach the termination opacity.
    let tf = TransferFunction {
        tau: s.tf.tau.iter().map(|&(x, t)| (x, 4.0 * t)).collect(),
        ..s.tf.clone()
    };
    let size = 48;
    let render = |opts: &TwinOptions| {
        render_twin(
            &s.mesh,
            &s.topology,
            &s.field,
            &tf,
            &s.camera,
            size,
            size,
            opts,
        )
    };
    let (full, full_stats) = render(&OFF);
    for termination in [0.995f32, 0.999] {
        let (cut, stats) = render(&TwinOptions {
            integrator: Integrator::Exact,
            termination,
        });
        assert!(
            stats.tet_steps < full_stats.tet_steps * 9 / 10,
            "termination saved little: {stats:?} vs {full_stats:?}"
        );
        // What terminates a ray is light from behind opacity A: at most 1 − A.
        let bound = (1.0 - termination) as f64 + 1e-6;
        let diff = compare(&cut, &full).unwrap();
        assert!(diff.max_abs <= bound, "A = {termination}: {diff}");
    }
}
