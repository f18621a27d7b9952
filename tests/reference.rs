//! The exact reference renderer against analytic truths (pbrt-style, explicit deltas):
//! constant τ in a box on a Kuhn grid with rays exactly along edges, through vertices and
//! inside faces; oblique and perspective rays against the slab chord; linear fields
//! through one tet and through the box against closed forms and an independent nested
//! Gauss–Legendre quadrature; entry counts through the cavity and tunnel meshes; the
//! camera inside the mesh and the near plane cutting it; depth; termination.
//!
//! Every traced ray must also be clean: no step-cap hit and no plane fallback.

use glam::DVec3;
use tetcast::camera::{Camera, Ray};
use tetcast::mesh::generate::{generate, GridParams, MeshKind};
use tetcast::mesh::{signed_volume, Field, FieldKind, FieldSource, MeshReport, TetMesh};
use tetcast::reference::{render, trace_ray, RaySample, RenderOptions, RenderStats, Scene};
use tetcast::topology::Topology;
use tetcast::transfer::TransferFunction;

/// Agreement asked of values with an analytic or quadrature truth.
const EXACT: f64 = 1e-12;

fn grid(kind: MeshKind, resolution: [usize; 3], bounds: (DVec3, DVec3)) -> (TetMesh, Topology) {
    let mut params = GridParams::new(kind, resolution);
    params.bounds = bounds;
    let mesh = generate(&params).expect("valid grid");
    let topology = Topology::build(&mesh);
    (mesh, topology)
}

fn unit_box() -> (DVec3, DVec3) {
    (DVec3::ZERO, DVec3::ONE)
}

fn constant_tf(tau: f64, rgb: [f64; 3]) -> TransferFunction {
    TransferFunction {
        color: vec![(-10.0, rgb), (10.0, rgb)],
        tau: vec![(-10.0, tau), (10.0, tau)],
    }
}

/// A transfer function with several breakpoints inside [0, 1] and steep τ.
fn steep_tf() -> TransferFunction {
    TransferFunction {
        color: vec![
            (-0.2, [1.0, 0.0, 0.0]),
            (0.3, [0.0, 1.0, 0.0]),
            (0.7, [0.0, 0.0, 1.0]),
            (1.2, [1.0, 1.0, 1.0]),
        ],
        tau: vec![(-0.2, 0.5), (0.1, 3.0), (0.5, 0.2), (0.9, 6.0), (1.2, 1.0)],
    }
}

/// The ray's interval inside the box `[lo, hi]` (slab test), or `None`.
fn slab(origin: DVec3, dir: DVec3, (lo, hi): (DVec3, DVec3)) -> Option<(f64, f64)> {
    let (mut t0, mut t1) = (f64::NEG_INFINITY, f64::INFINITY);
    for a in 0..3 {
        if dir[a] == 0.0 {
            if origin[a] < lo[a] || origin[a] > hi[a] {
                return None;
            }
            continue;
        }
        let (u, v) = ((lo[a] - origin[a]) / dir[a], (hi[a] - origin[a]) / dir[a]);
        t0 = t0.max(u.min(v));
        t1 = t1.min(u.max(v));
    }
    (t0 < t1).then_some((t0, t1))
}

/// The chord length of a ray in a box, clipped to its range.
fn chord(ray: &Ray, bounds: (DVec3, DVec3)) -> Option<(f64, f64)> {
    let (t0, t1) = slab(ray.origin, ray.dir, bounds)?;
    let (t0, t1) = (t0.max(ray.t_near), t1.min(ray.t_far));
    (t0 < t1).then_some((t0, t1))
}

fn assert_clean(sample: &RaySample, what: &str) {
    assert!(!sample.step_cap_hit, "{what}: step cap hit");
    assert_eq!(sample.fallback_steps, 0, "{what}: plane fallback");
}

fn assert_clean_stats(stats: &RenderStats) {
    assert_eq!(stats.step_cap_hits, 0);
    assert_eq!(stats.fallback_steps, 0);
}

fn close(a: f64, b: f64, delta: f64) -> bool {
    (a - b).abs() <= delta
}

fn ray(origin: DVec3, toward: DVec3) -> Ray {
    Ray {
        origin,
        dir: (toward - origin).normalize(),
        t_near: 0.0,
        t_far: f64::INFINITY,
    }
}

/// An orthographic camera looking along the axis `forward` at the unit box, with the
/// other two world coordinates of its position 9/16 and parallel scale 1: a 16 × 16
/// image then has its pixel centres exactly on multiples of 1/8 from −3/8 to 3/2 in both
/// image axes. The box's near face is 2.5 away.
fn axis_camera(forward: DVec3, up: DVec3, near: f64) -> Camera {
    let across = DVec3::ONE - forward.abs();
    Camera {
        position: across * (9.0 / 16.0) + forward.abs() * 0.5 - forward * 3.0,
        focal_point: across * (9.0 / 16.0) + forward.abs() * 0.5,
        up,
        view_angle: 30.0,
        parallel: true,
        parallel_scale: 1.0,
        clipping_range: (near, f64::INFINITY),
    }
}

const AXES: [(DVec3, DVec3); 6] = [
    (DVec3::NEG_Z, DVec3::Y),
    (DVec3::Z, DVec3::Y),
    (DVec3::NEG_X, DVec3::Z),
    (DVec3::X, DVec3::Z),
    (DVec3::NEG_Y, DVec3::X),
    (DVec3::Y, DVec3::X),
];

/// The two in-plane world coordinates of an axis ray's origin.
fn in_plane(origin: DVec3, forward: DVec3) -> (f64, f64) {
    let c: Vec<f64> = (0..3)
        .filter(|&a| forward[a] == 0.0)
        .map(|a| origin[a])
        .collect();
    (c[0], c[1])
}

#[test]
fn constant_tau_axis_rays_on_a_kuhn_grid_along_edges_through_vertices_and_in_faces() {
    let (mesh, topology) = grid(MeshKind::Kuhn, [4, 4, 4], unit_box());
    let (tau, rgb) = (0.7, [0.2, 0.5, 0.9]);
    let tf = constant_tf(tau, rgb);
    let field = vec![0.0; mesh.points.len()];
    let scene = Scene::new(&mesh, &topology, &field, &tf);
    let full = -(-tau).exp_m1();
    for (forward, up) in AXES {
        let camera = axis_camera(forward, up, 0.0);
        let (image, stats) = render(
            &mesh,
            &topology,
            &field,
            &tf,
            &camera,
            &RenderOptions::new(16, 16),
        );
        assert_clean_stats(&stats);
        let (mut inside, mut boundary) = (0, 0);
        for j in 0..16 {
            for i in 0..16 {
                let r = camera.ray(i, j, 16, 16);
                let (a, b) = in_plane(r.origin, forward);
                assert!(
                    (a * 8.0).fract() == 0.0 && (b * 8.0).fract() == 0.0,
                    "{a} {b}"
                );
                let s = trace_ray(&scene, &r);
                let what = format!("{forward} pixel ({i}, {j}) at ({a}, {b})");
                assert_clean(&s, &what);
                let px = image.rgba[image.index(i, j)];
                assert!(close(px[3] as f64, s.alpha, 1e-7), "{what}: image vs trace");
                let strictly = a > 0.0 && a < 1.0 && b > 0.0 && b < 1.0;
                let on_box = (0.0..=1.0).contains(&a) && (0.0..=1.0).contains(&b);
                if strictly {
                    inside += 1;
                    assert!(
                        close(s.alpha, full, EXACT),
                        "{what}: A {} vs {full}",
                        s.alpha
                    );
                    let expected = DVec3::from_array(rgb) * full;
                    assert!(
                        (s.rgb - expected).abs().max_element() < EXACT,
                        "{what}: rgb"
                    );
                    assert_eq!(s.entries, 1, "{what}");
                    assert!(close(s.depth, 2.5, EXACT), "{what}: depth {}", s.depth);
                } else if on_box {
                    // A ray along a boundary face: the perturbation puts it in or out.
                    boundary += 1;
                    assert!(s.alpha == 0.0 || close(s.alpha, full, EXACT), "{what}");
                    assert!(s.entries <= 1, "{what}");
                } else {
                    assert_eq!(s.alpha, 0.0, "{what}");
                    assert_eq!(s.entries, 0, "{what}");
                    assert_eq!(s.depth, f64::INFINITY, "{what}");
                }
            }
        }
        assert_eq!((inside, boundary), (49, 32));
    }
}

#[test]
fn constant_tau_oblique_and_perspective_rays_match_the_slab_chord() {
    let bounds = (DVec3::new(-0.5, 0.2, 0.1), DVec3::new(1.0, 1.4, 0.85));
    let tau = 1.3;
    let tf = constant_tf(tau, [1.0, 0.5, 0.25]);
    for (kind, resolution) in [(MeshKind::Kuhn, [5, 4, 6]), (MeshKind::HexGrid, [3, 5, 4])] {
        let (mesh, topology) = grid(kind, resolution, bounds);
        let field = vec![0.5; mesh.points.len()];
        let scene = Scene::new(&mesh, &topology, &field, &tf);
        let mut cameras = vec![
            Camera {
                parallel: true,
                parallel_scale: 1.0,
                ..Camera::new(
                    DVec3::new(2.0, -1.5, 1.8),
                    DVec3::new(0.25, 0.8, 0.5),
                    DVec3::Z,
                )
            },
            Camera {
                view_angle: 40.0,
                ..Camera::new(
                    DVec3::new(-1.6, 2.9, 1.3),
                    DVec3::new(0.3, 0.7, 0.4),
                    DVec3::Z,
                )
            },
        ];
        // Near and far planes that cut the box.
        let mut clipped = cameras[1].clone();
        clipped.clipping_range = (2.4, 3.1);
        cameras.push(clipped);
        for (c, camera) in cameras.iter().enumerate() {
            let (w, h) = (24, 20);
            let mut covered = 0;
            for j in 0..h {
                for i in 0..w {
                    let r = camera.ray(i, j, w, h);
                    let s = trace_ray(&scene, &r);
                    let what = format!("{kind:?} camera {c} pixel ({i}, {j})");
                    assert_clean(&s, &what);
                    match chord(&r, bounds) {
                        Some((t0, t1)) => {
                            covered += 1;
                            let full = -(-tau * (t1 - t0)).exp_m1();
                            assert!(close(s.alpha, full, EXACT), "{what}: {} vs {full}", s.alpha);
                            assert!(close(s.depth, t0, EXACT * 10.0), "{what}: depth");
                            assert!(close(s.rgb.y, 0.5 * full, EXACT), "{what}: green");
                        }
                        None => {
                            assert_eq!(s.alpha, 0.0, "{what}");
                            assert_eq!(s.depth, f64::INFINITY, "{what}");
                        }
                    }
                }
            }
            assert!(covered > 100, "camera {c} sees the box: {covered}");
        }
    }
}

/// Gauss–Legendre nodes and weights on [−1, 1] by Newton's method on P_n.
fn gauss_legendre(n: usize) -> Vec<(f64, f64)> {
    (0..n)
        .map(|i| {
            let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
            let mut dp = 1.0;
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
                if step.abs() < 1e-16 {
                    break;
                }
            }
            (x, 2.0 / ((1.0 - x * x) * dp * dp))
        })
        .collect()
}

/// C = ∫ c τ exp(−∫τ) dt over [t0, t1] by nested Gauss–Legendre, written independently of
/// `optics`: the outer integral on 48 panels per smooth stretch between `knots`, the
/// optical depth to each node by its own 16-point rule. Returns (C, A).
fn quadrature(
    (t0, t1): (f64, f64),
    knots: &[f64],
    tau: &dyn Fn(f64) -> f64,
    color: &dyn Fn(f64) -> DVec3,
) -> (DVec3, f64) {
    let gl = gauss_legendre(16);
    let integrate = |a: f64, b: f64, f: &dyn Fn(f64) -> f64| {
        let (mid, half) = ((a + b) / 2.0, (b - a) / 2.0);
        gl.iter().map(|(x, w)| w * f(mid + half * x)).sum::<f64>() * half
    };
    let mut cuts = vec![t0];
    cuts.extend(knots.iter().copied().filter(|&k| k > t0 && k < t1));
    cuts.push(t1);
    cuts.sort_by(f64::total_cmp);
    let (mut rgb, mut depth) = (DVec3::ZERO, 0.0);
    for stretch in cuts.windows(2) {
        let panels = 48;
        let width = (stretch[1] - stretch[0]) / panels as f64;
        for p in 0..panels {
            let a = stretch[0] + p as f64 * width;
            let b = a + width;
            let (mid, half) = ((a + b) / 2.0, (b - a) / 2.0);
            for (x, w) in &gl {
                let t = mid + half * x;
                let d = depth + integrate(a, t, tau);
                rgb += color(t) * (w * half * tau(t) * (-d).exp());
            }
            depth += integrate(a, b, tau);
        }
    }
    (rgb, -(-depth).exp_m1())
}

/// The t where a field linear along the ray, `s0` at `t0` and `s1` at `t1`, crosses each
/// breakpoint of `tf`.
fn knots(tf: &TransferFunction, (t0, t1): (f64, f64), (s0, s1): (f64, f64)) -> Vec<f64> {
    tf.color
        .iter()
        .map(|p| p.0)
        .chain(tf.tau.iter().map(|p| p.0))
        .filter(|_| s1 != s0)
        .map(|b| t0 + (b - s0) / (s1 - s0) * (t1 - t0))
        .collect()
}

fn single_tet(values: [f64; 4]) -> TetMesh {
    let mut points = vec![
        DVec3::new(0.1, -0.2, 0.05),
        DVec3::new(1.3, 0.1, -0.1),
        DVec3::new(0.2, 1.1, 0.3),
        DVec3::new(0.4, 0.3, 1.2),
    ];
    let mut values = values.to_vec();
    if signed_volume([points[0], points[1], points[2], points[3]]) < 0.0 {
        points.swap(1, 2);
        values.swap(1, 2);
    }
    TetMesh {
        points,
        tets: vec![[0, 1, 2, 3]],
        fields: vec![Field {
            name: "s".into(),
            values,
            source: FieldSource::Point,
            kind: FieldKind::Scalar,
            array: "s".into(),
        }],
        report: MeshReport::default(),
    }
}

/// The test's own view of a tet: its interval along a ray (from the four face planes)
/// and the linear field at a point (from the gradient solved by Cramer's rule).
struct TetTruth {
    p: [DVec3; 4],
    s0: f64,
    gradient: DVec3,
}

impl TetTruth {
    fn new(p: [DVec3; 4], s: [f64; 4]) -> Self {
        let (e1, e2, e3) = (p[1] - p[0], p[2] - p[0], p[3] - p[0]);
        let ds = DVec3::new(s[1] - s[0], s[2] - s[0], s[3] - s[0]);
        let det = e1.dot(e2.cross(e3));
        // Rows e1, e2, e3 times g = ds: g = (ds.x (e2×e3) + ds.y (e3×e1) + ds.z (e1×e2)) / det.
        let gradient = (e2.cross(e3) * ds.x + e3.cross(e1) * ds.y + e1.cross(e2) * ds.z) / det;
        Self {
            p,
            s0: s[0],
            gradient,
        }
    }

    fn of(mesh: &TetMesh, field: &[f64], t: usize) -> Self {
        Self::new(mesh.tet_points(t), mesh.tets[t].map(|v| field[v as usize]))
    }

    fn s(&self, x: DVec3) -> f64 {
        self.s0 + self.gradient.dot(x - self.p[0])
    }

    fn interval(&self, r: &Ray) -> Option<(f64, f64)> {
        let (mut t0, mut t1) = (r.t_near, r.t_far);
        for skip in 0..4 {
            let f: Vec<DVec3> = (0..4).filter(|&k| k != skip).map(|k| self.p[k]).collect();
            let mut n = (f[1] - f[0]).cross(f[2] - f[0]);
            if n.dot(self.p[skip] - f[0]) > 0.0 {
                n = -n;
            }
            let (height, rate) = (n.dot(r.origin - f[0]), n.dot(r.dir));
            if rate > 0.0 {
                t1 = t1.min(-height / rate);
            } else if rate < 0.0 {
                t0 = t0.max(-height / rate);
            } else if height > 0.0 {
                return None;
            }
        }
        (t0 < t1).then_some((t0, t1))
    }
}

/// Deterministic pseudo-random numbers in [0, 1).
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

#[test]
fn linear_field_through_one_tet_matches_closed_forms_and_quadrature() {
    let mesh = single_tet([-0.1, 0.45, 0.8, 1.1]);
    let topology = Topology::build(&mesh);
    let field = mesh.fields[0].values.clone();
    let truth = TetTruth::of(&mesh, &field, 0);
    let (c_lo, c_hi) = (DVec3::new(1.0, 0.2, 0.0), DVec3::new(0.0, 0.6, 1.0));
    let (s_lo, s_hi) = (-0.5, 1.5);
    let colour_of = |s: f64| c_lo + (c_hi - c_lo) * ((s - s_lo) / (s_hi - s_lo));
    let tau_const = 2.3;
    let ramp_colour = TransferFunction {
        color: vec![(s_lo, c_lo.to_array()), (s_hi, c_hi.to_array())],
        tau: vec![(s_lo, tau_const), (s_hi, tau_const)],
    };
    let (tau_lo, tau_hi) = (0.5, 7.5);
    let tau_of = |s: f64| tau_lo + (tau_hi - tau_lo) * ((s - s_lo) / (s_hi - s_lo));
    let ramp_tau = TransferFunction {
        color: vec![(s_lo, [0.3, 0.6, 0.9]), (s_hi, [0.3, 0.6, 0.9])],
        tau: vec![(s_lo, tau_lo), (s_hi, tau_hi)],
    };
    let steep = steep_tf();
    let scene_colour = Scene::new(&mesh, &topology, &field, &ramp_colour);
    let scene_tau = Scene::new(&mesh, &topology, &field, &ramp_tau);
    let scene_steep = Scene::new(&mesh, &topology, &field, &steep);
    let mut rng = Lcg(7);
    let mut traced = 0;
    for _ in 0..40 {
        // A ray from a point around the tet through a point inside it.
        let w = [rng.next(), rng.next(), rng.next(), rng.next()];
        let total: f64 = w.iter().sum();
        let target = (0..4).fold(DVec3::ZERO, |acc, k| acc + truth.p[k] * (w[k] / total));
        let from = DVec3::new(rng.next(), rng.next(), rng.next()) * 6.0 - DVec3::splat(3.0);
        let r = ray(from, target);
        let Some((t0, t1)) = truth.interval(&r) else {
            continue;
        };
        traced += 1;
        let (sa, sb) = (truth.s(r.at(t0)), truth.s(r.at(t1)));
        let length = t1 - t0;

        // Constant τ, colour linear in t: C = c0 (1 − T) + (c1 − c0) ((1 − T)/(τL) − T).
        let s = trace_ray(&scene_colour, &r);
        assert_clean(&s, "ramp colour");
        let (a, t) = (-(-tau_const * length).exp_m1(), (-tau_const * length).exp());
        let (c0, c1) = (colour_of(sa), colour_of(sb));
        let expected = c0 * a + (c1 - c0) * (a / (tau_const * length) - t);
        assert!(close(s.alpha, a, EXACT), "ramp colour A");
        assert!(
            (s.rgb - expected).abs().max_element() < EXACT,
            "ramp colour C"
        );
        assert!(close(s.depth, t0, EXACT), "depth");

        // τ linear in t, constant colour: A = 1 − exp(−L (τ0 + τ1)/2), C = c A.
        let s = trace_ray(&scene_tau, &r);
        assert_clean(&s, "ramp tau");
        let a = -(-length * (tau_of(sa) + tau_of(sb)) / 2.0).exp_m1();
        assert!(close(s.alpha, a, EXACT), "ramp tau A: {} vs {a}", s.alpha);
        assert!((s.rgb - DVec3::new(0.3, 0.6, 0.9) * a).abs().max_element() < EXACT);

        // Several breakpoints inside the tet: the quadrature.
        let s = trace_ray(&scene_steep, &r);
        assert_clean(&s, "steep");
        let s_at = |t: f64| truth.s(r.at(t));
        let (rgb, a) = quadrature(
            (t0, t1),
            &knots(&steep, (t0, t1), (sa, sb)),
            &|t| steep.tau_at(s_at(t)),
            &|t| DVec3::from_array(steep.color_at(s_at(t))),
        );
        assert!(close(s.alpha, a, EXACT), "steep A: {} vs {a}", s.alpha);
        assert!(
            (s.rgb - rgb).abs().max_element() < EXACT,
            "steep C: {} vs {rgb}",
            s.rgb
        );
    }
    assert!(traced >= 20, "{traced} rays hit the tet");
}

/// The generator's "linear" field on the unit box.
fn linear_field(p: DVec3) -> f64 {
    (p.x + 2.0 * p.y + 3.0 * p.z) / 6.0
}

fn check_against_quadrature(scene: &Scene, r: &Ray, what: &str) {
    let tf = scene.transfer_function();
    let s = trace_ray(scene, r);
    assert_clean(&s, what);
    let Some((t0, t1)) = chord(r, unit_box()) else {
        assert_eq!(s.alpha, 0.0, "{what}");
        return;
    };
    let s_at = |t: f64| linear_field(r.at(t));
    let (rgb, a) = quadrature(
        (t0, t1),
        &knots(tf, (t0, t1), (s_at(t0), s_at(t1))),
        &|t| tf.tau_at(s_at(t)),
        &|t| DVec3::from_array(tf.color_at(s_at(t))),
    );
    assert!(close(s.alpha, a, EXACT), "{what}: A {} vs {a}", s.alpha);
    assert!(
        (s.rgb - rgb).abs().max_element() < EXACT,
        "{what}: C {} vs {rgb}",
        s.rgb
    );
}

#[test]
fn linear_field_through_the_kuhn_box_matches_quadrature_on_degenerate_and_oblique_rays() {
    let (mesh, topology) = grid(MeshKind::Kuhn, [4, 4, 4], unit_box());
    let field = mesh.field("linear").unwrap().values.clone();
    let tf = steep_tf();
    let scene = Scene::new(&mesh, &topology, &field, &tf);
    // Along grid lines (edges, through vertices), in grid faces, along the cubes' main
    // diagonals (edges of all 6 Kuhn tets, through vertices shared by 24), along face
    // diagonals.
    let rays = [
        ray(DVec3::new(-1.0, 0.25, 0.5), DVec3::new(2.0, 0.25, 0.5)),
        ray(DVec3::new(0.75, -1.0, 0.5), DVec3::new(0.75, 2.0, 0.5)),
        ray(DVec3::new(0.5, 0.5, 2.0), DVec3::new(0.5, 0.5, -1.0)),
        ray(DVec3::new(0.375, 0.5, -1.0), DVec3::new(0.375, 0.5, 2.0)),
        ray(
            DVec3::new(0.625, 0.625, -1.0),
            DVec3::new(0.625, 0.625, 2.0),
        ),
        ray(DVec3::splat(-0.5), DVec3::splat(2.0)),
        ray(DVec3::splat(1.5), DVec3::splat(-1.0)),
        ray(DVec3::new(-0.25, -0.25, 0.25), DVec3::new(2.0, 2.0, 0.25)),
        ray(DVec3::new(0.5, -0.5, -0.5), DVec3::new(0.5, 2.0, 2.0)),
    ];
    for (k, r) in rays.iter().enumerate() {
        check_against_quadrature(&scene, r, &format!("degenerate ray {k}"));
    }
    let mut rng = Lcg(11);
    for k in 0..30 {
        let from = DVec3::new(rng.next(), rng.next(), rng.next()) * 5.0 - DVec3::splat(2.0);
        let to = DVec3::new(rng.next(), rng.next(), rng.next());
        check_against_quadrature(&scene, &ray(from, to), &format!("oblique ray {k}"));
    }
}

#[test]
fn rays_through_a_vertex_shared_by_many_tets_and_along_edges_give_the_analytic_chord() {
    let (mesh, topology) = grid(MeshKind::Kuhn, [4, 4, 4], unit_box());
    let field = vec![0.0; mesh.points.len()];
    let tau = 0.9;
    let tf = constant_tf(tau, [1.0; 3]);
    let scene = Scene::new(&mesh, &topology, &field, &tf);
    let centre = DVec3::splat(0.5);
    let mut rng = Lcg(3);
    let mut rays = vec![
        ray(DVec3::splat(-0.5), DVec3::splat(1.0)),
        ray(DVec3::new(-1.0, 0.25, 0.5), DVec3::new(0.0, 0.25, 0.5)),
        ray(DVec3::new(0.5, 0.5, -1.0), centre),
        ray(DVec3::new(-0.5, -0.5, 0.75), DVec3::new(1.5, 1.5, 0.75)),
    ];
    for _ in 0..20 {
        let d = DVec3::new(rng.next(), rng.next(), rng.next()) - DVec3::splat(0.5);
        rays.push(ray(centre - d.normalize() * 3.0, centre));
    }
    for (k, r) in rays.iter().enumerate() {
        let s = trace_ray(&scene, r);
        let what = format!("ray {k}");
        assert_clean(&s, &what);
        let (t0, t1) = chord(r, unit_box()).unwrap();
        let a = -(-tau * (t1 - t0)).exp_m1();
        assert!(close(s.alpha, a, EXACT), "{what}: {} vs {a}", s.alpha);
        assert_eq!(s.entries, 1, "{what}");
    }
}

#[test]
fn entries_through_the_cavity_and_the_tunnel() {
    let tau = 1.1;
    let tf = constant_tf(tau, [1.0; 3]);
    let a_of = |length: f64| -(-tau * length).exp_m1();
    let third = 1.0 / 3.0;

    let (mesh, topology) = grid(MeshKind::Cavity, [6, 6, 6], unit_box());
    let field = vec![0.0; mesh.points.len()];
    let scene = Scene::new(&mesh, &topology, &field, &tf);
    let hole = (DVec3::splat(third), DVec3::splat(2.0 * third));
    let cases = [
        // Through the cavity along a grid line: in, out into the cavity, in again.
        (
            ray(DVec3::new(0.5, 0.5, -1.0), DVec3::new(0.5, 0.5, 0.0)),
            2,
        ),
        (
            ray(DVec3::new(-0.5, 0.45, 0.52), DVec3::new(1.5, 0.55, 0.47)),
            2,
        ),
        (
            ray(DVec3::new(0.1, 0.2, -1.0), DVec3::new(0.1, 0.2, 0.0)),
            1,
        ),
        (
            ray(DVec3::new(2.0, 0.9, 0.1), DVec3::new(-1.0, 0.8, 0.2)),
            1,
        ),
    ];
    for (k, (r, entries)) in cases.iter().enumerate() {
        let s = trace_ray(&scene, r);
        let what = format!("cavity ray {k}");
        assert_clean(&s, &what);
        assert_eq!(s.entries, *entries, "{what}");
        let (t0, t1) = chord(r, unit_box()).unwrap();
        let cavity = slab(r.origin, r.dir, hole).map_or(0.0, |(a, b)| b - a);
        assert!(
            close(s.alpha, a_of(t1 - t0 - cavity), EXACT),
            "{what}: {}",
            s.alpha
        );
        assert!(close(s.depth, t0, EXACT), "{what}: depth");
    }

    let (mesh, topology) = grid(MeshKind::Tunnel, [6, 6, 6], unit_box());
    let field = vec![0.0; mesh.points.len()];
    let scene = Scene::new(&mesh, &topology, &field, &tf);
    let cases = [
        // Down the hole: nothing; through the wall beside it: one; across it: two.
        (
            ray(DVec3::new(0.5, 0.5, -1.0), DVec3::new(0.5, 0.5, 0.0)),
            0,
            0.0,
        ),
        (
            ray(DVec3::new(0.45, 0.6, 2.0), DVec3::new(0.55, 0.4, 0.0)),
            0,
            0.0,
        ),
        (
            ray(DVec3::new(0.1, 0.5, -1.0), DVec3::new(0.1, 0.5, 0.0)),
            1,
            1.0,
        ),
        (
            ray(DVec3::new(-1.0, 0.5, 0.5), DVec3::new(0.0, 0.5, 0.5)),
            2,
            2.0 * third,
        ),
        (
            ray(DVec3::new(0.5, 2.0, 0.3), DVec3::new(0.5, 0.0, 0.3)),
            2,
            2.0 * third,
        ),
    ];
    for (k, (r, entries, length)) in cases.iter().enumerate() {
        let s = trace_ray(&scene, r);
        let what = format!("tunnel ray {k}");
        assert_clean(&s, &what);
        assert_eq!(s.entries, *entries, "{what}");
        assert!(close(s.alpha, a_of(*length), EXACT), "{what}: {}", s.alpha);
        if *entries == 0 {
            assert_eq!(s.depth, f64::INFINITY, "{what}");
        }
    }
}

#[test]
fn camera_inside_the_mesh_integrates_from_the_eye_to_the_exit_wall() {
    let (mesh, topology) = grid(MeshKind::Kuhn, [4, 4, 4], unit_box());
    let field = vec![0.0; mesh.points.len()];
    let tau = 1.7;
    let tf = constant_tf(tau, [1.0; 3]);
    let scene = Scene::new(&mesh, &topology, &field, &tf);
    // The eye on a grid vertex shared by 24 tets, then off the grid.
    for (eye, near) in [
        (DVec3::splat(0.5), 0.0),
        (DVec3::splat(0.5), 0.2),
        (DVec3::new(0.31, 0.62, 0.44), 0.0),
    ] {
        let camera = Camera {
            view_angle: 70.0,
            clipping_range: (near, f64::INFINITY),
            ..Camera::new(eye, DVec3::new(0.9, 0.75, 0.6), DVec3::Z)
        };
        let (image, stats) = render(
            &mesh,
            &topology,
            &field,
            &tf,
            &camera,
            &RenderOptions::new(16, 16),
        );
        assert_clean_stats(&stats);
        assert_eq!(stats.inside_starts, 256);
        assert_eq!(stats.entries, 256);
        for j in 0..16 {
            for i in 0..16 {
                let r = camera.ray(i, j, 16, 16);
                let s = trace_ray(&scene, &r);
                let what = format!("eye {eye} near {near} pixel ({i}, {j})");
                assert_clean(&s, &what);
                assert!(s.inside_start, "{what}");
                assert_eq!(s.entries, 1, "{what}");
                let (t0, t1) = chord(&r, unit_box()).unwrap();
                assert_eq!(t0, r.t_near);
                let a = -(-tau * (t1 - t0)).exp_m1();
                assert!(close(s.alpha, a, EXACT), "{what}: {} vs {a}", s.alpha);
                assert_eq!(s.depth, r.t_near, "{what}: depth");
                assert_eq!(image.depth[image.index(i, j)], r.t_near as f32);
            }
        }
    }
}

#[test]
fn near_plane_cutting_the_box_integrates_from_the_cut_and_reports_its_depth() {
    let (mesh, topology) = grid(MeshKind::Kuhn, [4, 4, 4], unit_box());
    let field = vec![0.0; mesh.points.len()];
    let tau = 0.8;
    let tf = constant_tf(tau, [1.0; 3]);
    let scene = Scene::new(&mesh, &topology, &field, &tf);
    // The box's top face is 2.5 below the camera; cuts on grid planes (pixel centres then
    // lie on vertices and edges of the cut), off them, and exactly on the top face.
    for (near, expected_inside) in [
        (2.75, true),
        (3.0, true),
        (3.1, true),
        (2.5, false),
        (0.0, false),
    ] {
        let camera = axis_camera(DVec3::NEG_Z, DVec3::Y, near);
        for j in 0..16 {
            for i in 0..16 {
                let r = camera.ray(i, j, 16, 16);
                let (a, b) = in_plane(r.origin, DVec3::NEG_Z);
                if !(a > 0.0 && a < 1.0 && b > 0.0 && b < 1.0) {
                    continue;
                }
                let s = trace_ray(&scene, &r);
                let what = format!("near {near} at ({a}, {b})");
                assert_clean(&s, &what);
                let length = (3.5 - near).min(1.0);
                let full = -(-tau * length).exp_m1();
                assert!(close(s.alpha, full, EXACT), "{what}: {} vs {full}", s.alpha);
                assert_eq!(s.entries, 1, "{what}");
                assert_eq!(s.inside_start, expected_inside, "{what}");
                assert!(
                    close(s.depth, near.max(2.5), EXACT),
                    "{what}: depth {}",
                    s.depth
                );
            }
        }
    }
}

#[test]
fn termination_is_off_by_default_and_stops_early_when_asked() {
    assert_eq!(RenderOptions::new(8, 8).termination, None);
    let (mesh, topology) = grid(MeshKind::Kuhn, [8, 8, 8], unit_box());
    let field = vec![0.0; mesh.points.len()];
    let tf = constant_tf(5.0, [1.0; 3]);
    let scene = Scene::new(&mesh, &topology, &field, &tf);
    let r = ray(DVec3::new(0.3, 0.4, -1.0), DVec3::new(0.3, 0.4, 0.0));
    let whole = trace_ray(&scene, &r);
    assert!(close(whole.alpha, -(-5.0f64).exp_m1(), EXACT));
    let early = scene.trace(&r, Some(0.5));
    assert!(early.alpha >= 0.5 && early.alpha < 0.9, "{}", early.alpha);
    assert!(early.steps < whole.steps);
}

#[test]
fn render_matches_traced_rays_and_counts_its_work() {
    let (mesh, topology) = grid(MeshKind::Cavity, [6, 6, 6], unit_box());
    let field = mesh.field("radial").unwrap().values.clone();
    let tf = steep_tf();
    let camera = Camera::new(DVec3::new(2.2, -1.4, 1.7), DVec3::splat(0.5), DVec3::Z);
    let (w, h) = (20, 14);
    let (image, stats) = render(
        &mesh,
        &topology,
        &field,
        &tf,
        &camera,
        &RenderOptions::new(w, h),
    );
    assert_clean_stats(&stats);
    assert_eq!(stats.pixels, (w * h) as u64);
    let scene = Scene::new(&mesh, &topology, &field, &tf);
    let (mut rays, mut entries, mut steps) = (0, 0, 0);
    for j in 0..h {
        for i in 0..w {
            let s = trace_ray(&scene, &camera.ray(i, j, w, h));
            let px = image.rgba[image.index(i, j)];
            let expected = [s.rgb.x, s.rgb.y, s.rgb.z, s.alpha].map(|v| v as f32);
            assert_eq!(px, expected, "pixel ({i}, {j})");
            assert_eq!(image.depth[image.index(i, j)], s.depth as f32);
            rays += (s.entries > 0) as u64;
            entries += s.entries as u64;
            steps += s.steps as u64;
        }
    }
    assert_eq!(
        (stats.rays, stats.entries, stats.tet_steps),
        (rays, entries, steps)
    );
    assert!(
        stats.rays > 0 && stats.entries > stats.rays,
        "some rays cross the cavity"
    );
}

/// A camera from the project's simple JSON form (the JSON loader is written elsewhere).
fn camera_from_json(path: &str) -> Camera {
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let vec3 = |key: &str| {
        let a: Vec<f64> = v[key]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        DVec3::new(a[0], a[1], a[2])
    };
    Camera {
        view_angle: v["view_angle"].as_f64().unwrap_or(30.0),
        parallel: v["parallel"].as_bool().unwrap_or(false),
        parallel_scale: v["parallel_scale"].as_f64().unwrap_or(1.0),
        ..Camera::new(vec3("position"), vec3("focal_point"), vec3("up"))
    }
}

/// A transfer function from `{"color": [[s, r, g, b]...], "opacity": [[s, tau]...]}`.
fn tf_from_json(path: &str) -> TransferFunction {
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let rows = |key: &str| -> Vec<Vec<f64>> {
        v[key]
            .as_array()
            .unwrap()
            .iter()
            .map(|r| {
                r.as_array()
                    .unwrap()
                    .iter()
                    .map(|x| x.as_f64().unwrap())
                    .collect()
            })
            .collect()
    };
    TransferFunction {
        color: rows("color")
            .iter()
            .map(|r| (r[0], [r[1], r[2], r[3]]))
            .collect(),
        tau: rows("opacity").iter().map(|r| (r[0], r[1])).collect(),
    }
}

/// The shared meshes with their field, camera and transfer function.
fn shared_meshes() -> Vec<(&'static str, TetMesh, Camera, TransferFunction)> {
    let root = env!("CARGO_MANIFEST_DIR");
    [
        ("cube.vtu", "cam_cube.json", "tf_cube.json"),
        ("forebody.vtu", "cam_fb.json", "tf_fb.json"),
    ]
    .into_iter()
    .map(|(mesh_file, camera_file, tf_file)| {
        let path = format!("{root}/data/{mesh_file}");
        let mesh = tetcast::mesh::load_mesh(std::path::Path::new(&path)).unwrap();
        let camera = camera_from_json(&format!("{root}/data/{camera_file}"));
        (
            mesh_file,
            mesh,
            camera,
            tf_from_json(&format!("{root}/data/{tf_file}")),
        )
    })
    .collect()
}

/// Brute force for one ray: every tet clipped against the ray by its own four planes, the
/// pieces sorted by t, split at the breakpoints and composited. No marching, no BVH.
fn brute_force(mesh: &TetMesh, field: &[f64], tf: &TransferFunction, r: &Ray) -> (DVec3, f64) {
    let mut segments = Vec::new();
    for t in 0..mesh.tets.len() {
        let truth = TetTruth::of(mesh, field, t);
        if let Some((t0, t1)) = truth.interval(r) {
            segments.push((t0, t1, truth.s(r.at(t0)), truth.s(r.at(t1))));
        }
    }
    segments.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut state = tetcast::optics::Composite::default();
    let breakpoints = tf.breakpoints();
    for (t0, t1, s0, s1) in segments {
        let mut cuts = vec![0.0, 1.0];
        for &b in &breakpoints {
            let f = (b - s0) / (s1 - s0);
            if f > 0.0 && f < 1.0 {
                cuts.push(f);
            }
        }
        cuts.sort_by(f64::total_cmp);
        for w in cuts.windows(2) {
            let (sa, sb) = (s0 + (s1 - s0) * w[0], s0 + (s1 - s0) * w[1]);
            state.add(tetcast::optics::integrate_piece(
                (t1 - t0) * (w[1] - w[0]),
                DVec3::from_array(tf.color_at(sa)),
                DVec3::from_array(tf.color_at(sb)),
                tf.tau_at(sa),
                tf.tau_at(sb),
            ));
        }
    }
    (state.rgb, state.alpha())
}

#[test]
fn shared_meshes_match_brute_force_tet_clipping() {
    for (name, mesh, camera, tf) in shared_meshes() {
        let topology = Topology::build(&mesh);
        let field = mesh.default_field().unwrap().values.clone();
        let scene = Scene::new(&mesh, &topology, &field, &tf);
        let mut worst = (0.0f64, 0.0f64);
        for j in (8..256).step_by(40) {
            for i in (8..256).step_by(40) {
                let r = camera.ray(i, j, 256, 256);
                let s = trace_ray(&scene, &r);
                assert_clean(&s, name);
                let (rgb, a) = brute_force(&mesh, &field, &tf, &r);
                let (da, dc) = ((s.alpha - a).abs(), (s.rgb - rgb).abs().max_element());
                worst = (worst.0.max(da), worst.1.max(dc));
                let what = format!(
                    "{name} ({i}, {j}): A {} vs {a}, C {} vs {rgb}",
                    s.alpha, s.rgb
                );
                assert!(da < EXACT && dc < EXACT, "{what}");
            }
        }
        println!("{name}: worst |ΔA| {:.1e}, |ΔC| {:.1e}", worst.0, worst.1);
    }
}

#[test]
fn rays_along_edges_and_through_vertices_of_the_unstructured_cube_give_the_chord() {
    let path = format!("{}/data/cube.vtu", env!("CARGO_MANIFEST_DIR"));
    let mesh = tetcast::mesh::load_mesh(std::path::Path::new(&path)).unwrap();
    let topology = Topology::build(&mesh);
    let field = vec![0.0; mesh.points.len()];
    let tau = 0.6;
    let tf = constant_tf(tau, [1.0; 3]);
    let scene = Scene::new(&mesh, &topology, &field, &tf);
    let bounds = mesh.bounds();
    let mut rng = Lcg(5);
    let (mut fallbacks, mut rays) = (0, 0);
    for k in 0..400 {
        let tet = mesh.tets[(rng.next() * mesh.tets.len() as f64) as usize];
        let (a, b) = (
            mesh.points[tet[0] as usize],
            mesh.points[tet[1 + k % 3] as usize],
        );
        // Along the edge a → b, or through vertex a from a random direction.
        let dir = if k % 2 == 0 {
            (b - a).normalize()
        } else {
            (DVec3::new(rng.next(), rng.next(), rng.next()) - DVec3::splat(0.5)).normalize()
        };
        // A line in a boundary face is a silhouette: the perturbation decides, skip it.
        let in_boundary =
            (0..3).any(|x| (a[x] == bounds.0[x] || a[x] == bounds.1[x]) && dir[x].abs() < 1e-9);
        if in_boundary {
            continue;
        }
        let r = ray(a - dir * 5.0, a);
        let s = trace_ray(&scene, &r);
        let (t0, t1) = chord(&r, bounds).unwrap();
        let expected = -(-tau * (t1 - t0)).exp_m1();
        let what = format!("ray {k} through {a}");
        assert!(!s.step_cap_hit, "{what}");
        assert!(
            close(s.alpha, expected, EXACT),
            "{what}: {} vs {expected}",
            s.alpha
        );
        fallbacks += s.fallback_steps;
        rays += 1;
    }
    assert_eq!(fallbacks, 0, "{rays} rays");
    assert!(rays > 300, "{rays} rays");
}
