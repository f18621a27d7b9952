//! The GPU's visible-face selection against its CPU twin (exactly, outside the edge-on
//! band of src/gpu/visible_faces.rs) and the twin against an f64 evaluation of the
//! original planes and camera; plus analytic counts on box meshes viewed along axes.

mod support;

use glam::DVec3;
use std::time::Instant;
use tetcast::camera::Camera;
use tetcast::gpu::device::GpuContext;
use tetcast::gpu::layout::CameraUniform;
use tetcast::gpu::twin::entries::face_plane;
use tetcast::gpu::visible_faces::{
    cpu_flags, cpu_visible_faces, facing, facing_scale, facing_slack, is_edge_on, VisibleFaces,
    VisibleFacesPipelines, EDGE_ON_EPS,
};
use tetcast::gpu::{GpuMesh, MeshArrays};
use tetcast::mesh::generate::{generate, GridParams, MeshKind};
use tetcast::mesh::{Field, FieldKind, FieldSource, MeshReport, TetMesh};
use tetcast::topology::Topology;

use support::{context, data_dir};

const SIZE: (u32, u32) = (64, 48);

struct Scene {
    mesh: TetMesh,
    topology: Topology,
    arrays: MeshArrays,
    visible: VisibleFaces,
}

fn scene(ctx: &GpuContext, pipelines: &VisibleFacesPipelines, mesh: TetMesh) -> Scene {
    let topology = Topology::build(&mesh);
    let field = mesh.default_field().expect("a field").values.clone();
    let arrays = MeshArrays::new(&mesh, &topology, &field).expect("arrays");
    let gpu_mesh = GpuMesh::from_arrays(ctx, &arrays).expect("fits the device");
    let visible = VisibleFaces::new(ctx, pipelines, &gpu_mesh).expect("selection buffers");
    Scene {
        mesh,
        topology,
        arrays,
        visible,
    }
}

fn grid(kind: MeshKind, n: usize, bounds: (DVec3, DVec3)) -> TetMesh {
    let mut params = GridParams::new(kind, [n, n, n]);
    params.bounds = bounds;
    generate(&params).expect("valid grid")
}

fn uniform(scene: &Scene, camera: &Camera) -> CameraUniform {
    CameraUniform::new(camera, SIZE.0, SIZE.1, scene.arrays.origin)
}

/// GPU == twin except near the candidate threshold; twin == f64 truth outside the band
/// from the threshold to the edge-on band: every face that faces the camera is a
/// candidate, no face beyond the slack is. Returns the faces that face the camera (f64).
fn check(ctx: &GpuContext, scene: &Scene, camera: &Camera, what: &str) -> Vec<u32> {
    let cam = uniform(scene, camera);
    let gpu = scene
        .visible
        .select_visible(ctx, &cam)
        .expect("GPU selection");
    let gpu_flags = scene.visible.read_flags(ctx).expect("flags");
    let twin_flags = cpu_flags(&cam, &scene.arrays);
    let twin = cpu_visible_faces(&cam, &scene.arrays);
    assert!(
        gpu.windows(2).all(|w| w[0] < w[1]),
        "{what}: ids not ascending"
    );
    let mut edge_on = 0;
    let mut differ = 0;
    let mut front = Vec::new();
    let (origin, b) = (scene.arrays.origin, camera.basis());
    for (i, face) in scene.arrays.exterior_faces.iter().enumerate() {
        let points = [face.v0, face.v1, face.v2].map(|v| scene.arrays.points[v as usize]);
        let p = points.map(|p| glam::Vec3::new(p[0], p[1], p[2]));
        let plane = face_plane([face.v0, face.v1, face.v2], p);
        let band = is_edge_on(&cam, plane);
        edge_on += usize::from(band);
        // Candidates reach below zero by the slack: GPU and twin may differ in the band
        // around that threshold.
        let eps = EDGE_ON_EPS * facing_scale(&cam, plane);
        let threshold = eps + facing_slack(&cam, points);
        let at_threshold = (facing(&cam, plane) + threshold).abs() <= eps;
        if gpu_flags[i] != twin_flags[i] {
            differ += 1;
            assert!(
                at_threshold,
                "{what}: face {i} GPU {} twin {}",
                gpu_flags[i], twin_flags[i]
            );
        }
        // The f64 evaluation from the topology's world-space plane and the f64 camera.
        let p = scene.topology.planes[face.tet() as usize][face.local_face() as usize];
        let (s, scale) = if camera.parallel {
            (-p.normal.dot(b.forward), 1.0)
        } else {
            let offset_local = p.offset - p.normal.dot(origin);
            (
                p.signed_distance(camera.position),
                (camera.position - origin).length() + offset_local.abs(),
            )
        };
        let eps64 = EDGE_ON_EPS as f64 * scale;
        if s > eps64 {
            front.push(i as u32);
        }
        if s > eps64 || s < -(threshold as f64 + eps64) {
            assert_eq!(
                twin_flags[i],
                u32::from(s > 0.0),
                "{what}: face {i} twin vs f64, s = {s}"
            );
        }
    }
    let gpu_set: Vec<u32> = (0..gpu_flags.len() as u32)
        .filter(|&i| gpu_flags[i as usize] == 1)
        .collect();
    assert_eq!(gpu, gpu_set, "{what}: compacted list vs flags");
    if differ == 0 {
        assert_eq!(gpu, twin, "{what}");
    }
    println!(
        "{what}: {} of {} faces candidates, {} facing, {edge_on} edge-on, {differ} differ",
        gpu.len(),
        gpu_flags.len(),
        front.len()
    );
    // Every face that faces the camera is a candidate.
    assert!(front.iter().all(|f| gpu.binary_search(f).is_ok()), "{what}");
    front
}

fn look(position: [f64; 3], focal: [f64; 3], up: [f64; 3], parallel: bool) -> Camera {
    let mut c = Camera::new(position.into(), focal.into(), up.into());
    c.parallel = parallel;
    c
}

fn orbits(mesh: &TetMesh) -> Vec<(String, Camera)> {
    let (lo, hi) = mesh.bounds();
    let radius = (hi - lo).length() * 0.5;
    let mut out = Vec::new();
    for (az, el) in [
        (30.0, 20.0),
        (0.0, 0.0),
        (45.0, 35.264),
        (200.0, -50.0),
        (90.0, 90.0),
    ] {
        let camera = Camera::orbit(lo, hi, az, el);
        let mut parallel = camera.clone();
        parallel.parallel = true;
        parallel.parallel_scale = radius;
        out.push((format!("orbit {az},{el} perspective"), camera));
        out.push((format!("orbit {az},{el} orthographic"), parallel));
    }
    out
}

#[test]
fn kuhn_grid_axis_views_see_exactly_the_faces_they_face() {
    let ctx = context();
    let pipelines = VisibleFacesPipelines::new(&ctx).expect("pipelines");
    let n = 4;
    let s = scene(
        &ctx,
        &pipelines,
        grid(MeshKind::Kuhn, n, (DVec3::ZERO, DVec3::ONE)),
    );
    let side = 2 * n * n;
    let cases = [
        (
            "ortho along -z",
            look([0.5, 0.5, 3.0], [0.5, 0.5, 0.5], [0.0, 1.0, 0.0], true),
            side,
        ),
        (
            "ortho along +x",
            look([-3.0, 0.5, 0.5], [0.5, 0.5, 0.5], [0.0, 0.0, 1.0], true),
            side,
        ),
        (
            "perspective above",
            look([0.5, 0.5, 3.0], [0.5, 0.5, 0.5], [0.0, 1.0, 0.0], false),
            side,
        ),
        (
            "perspective corner",
            look([3.0, 3.0, 3.0], [0.5, 0.5, 0.5], [0.0, 0.0, 1.0], false),
            3 * side,
        ),
        (
            "perspective, eye inside",
            look([0.3, 0.4, 0.6], [0.5, 0.5, 0.5], [0.0, 0.0, 1.0], false),
            0,
        ),
    ];
    for (what, camera, expected) in cases {
        let visible = check(&ctx, &s, &camera, what);
        assert_eq!(visible.len(), expected, "{what}");
    }
}

#[test]
fn cavity_and_tunnel_axis_views_count_the_walls_they_face() {
    let ctx = context();
    let pipelines = VisibleFacesPipelines::new(&ctx).expect("pipelines");
    let n = 6;
    // Middle third of 6 cells: 2..4, so the hole is a = 2 cells wide.
    let (outer, hole) = (2 * n * n, 2 * 2 * 2);
    let down = look([0.5, 0.5, 3.0], [0.5, 0.5, 0.5], [0.0, 1.0, 0.0], true);
    let corner = look([3.0, 3.0, 3.0], [0.5, 0.5, 0.5], [0.0, 0.0, 1.0], false);
    let cavity = scene(
        &ctx,
        &pipelines,
        grid(MeshKind::Cavity, n, (DVec3::ZERO, DVec3::ONE)),
    );
    // Top face and the cavity's floor (its normal points up, into the cavity).
    assert_eq!(
        check(&ctx, &cavity, &down, "cavity ortho down").len(),
        outer + hole
    );
    // Three outer sides and the three cavity walls whose normals point towards the eye.
    assert_eq!(
        check(&ctx, &cavity, &corner, "cavity corner").len(),
        3 * (outer + hole)
    );
    let tunnel = scene(
        &ctx,
        &pipelines,
        grid(MeshKind::Tunnel, n, (DVec3::ZERO, DVec3::ONE)),
    );
    // The top less the tunnel's mouth; the tunnel walls are exactly edge-on (s = 0).
    assert_eq!(
        check(&ctx, &tunnel, &down, "tunnel ortho down").len(),
        outer - hole
    );
}

#[test]
fn generated_meshes_match_the_twin_from_orbits() {
    let ctx = context();
    let pipelines = VisibleFacesPipelines::new(&ctx).expect("pipelines");
    // Far from the world origin: the mesh-local origin keeps f32 precision.
    let far = (
        DVec3::new(1.0e4, -2.0e4, 3.0e4),
        DVec3::new(1.0e4 + 2.0, -2.0e4 + 1.0, 3.0e4 + 1.5),
    );
    for (kind, n, bounds) in [
        (MeshKind::Kuhn, 5, (DVec3::ZERO, DVec3::ONE)),
        (MeshKind::Cavity, 6, far),
        (MeshKind::Tunnel, 6, (DVec3::splat(-1.0), DVec3::ONE)),
    ] {
        let s = scene(&ctx, &pipelines, grid(kind, n, bounds));
        for (what, camera) in orbits(&s.mesh) {
            check(&ctx, &s, &camera, &format!("{} {what}", kind.name()));
        }
    }
}

#[test]
fn forebody_matches_the_twin_and_times_the_pass() {
    let data = data_dir();
    let mesh = tetcast::mesh::load_mesh(&data.join("forebody.vtu")).expect("forebody");
    let (camera, _) = Camera::from_json_file(data.join("cam_fb.json")).expect("camera");
    let ctx = context();
    let pipelines = VisibleFacesPipelines::new(&ctx).expect("pipelines");
    let s = scene(&ctx, &pipelines, mesh);
    let visible = check(&ctx, &s, &camera, "forebody cam_fb");
    assert!(!visible.is_empty());
    let mut parallel = camera.clone();
    parallel.parallel = true;
    check(&ctx, &s, &parallel, "forebody cam_fb orthographic");
    for (what, camera) in orbits(&s.mesh) {
        check(&ctx, &s, &camera, &format!("forebody {what}"));
    }

    // CPU-timed: write the camera, submit, wait; minus an empty submit's fixed cost.
    let cam = uniform(&s, &camera);
    s.visible.run(&ctx, &cam).expect("warm-up");
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let time = |f: &dyn Fn()| {
        median(
            (0..9)
                .map(|_| {
                    let t = Instant::now();
                    f();
                    t.elapsed().as_secs_f64()
                })
                .collect(),
        )
    };
    let pass = time(&|| s.visible.run(&ctx, &cam).expect("run"));
    let empty = time(&|| {
        let encoder = ctx.device.create_command_encoder(&Default::default());
        ctx.submit_and_wait(encoder).expect("empty submit");
    });
    let t = Instant::now();
    let twin = cpu_visible_faces(&cam, &s.arrays);
    let twin_secs = t.elapsed().as_secs_f64();
    println!(
        "forebody visible faces on {}: {:.3} ms per pass (median of 9, {:.3} ms empty submit \
         included), {} of {} faces; CPU twin {:.3} ms",
        ctx.info.name,
        pass * 1e3,
        empty * 1e3,
        twin.len(),
        s.arrays.exterior_faces.len(),
        twin_secs * 1e3
    );
}

/// 20,000 separate tets in random orientations: 80,000 exterior faces in 313 blocks, so
/// the block scan runs over more than one chunk of WORKGROUP_SIZE blocks; and a device
/// limit of 100 workgroups per dimension forces a 2-D grid (100 × 4, the last 87 idle).
#[test]
fn a_tet_soup_exercises_the_multi_chunk_scan_and_the_2d_grid() {
    let mut state = 0x2545_f491_4f6c_dd1d_u64;
    let mut random = move || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1);
        (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let (mut points, mut tets) = (Vec::new(), Vec::new());
    for t in 0..20_000u32 {
        let base = DVec3::new(random(), random(), random()) * 10.0;
        let mut corner = || base + DVec3::new(random(), random(), random()) * 0.1;
        let mut p = [corner(), corner(), corner(), corner()];
        if (p[1] - p[0]).dot((p[2] - p[0]).cross(p[3] - p[0])) < 0.0 {
            p.swap(2, 3);
        }
        points.extend(p);
        tets.push([0, 1, 2, 3].map(|i| 4 * t + i));
    }
    let mesh = TetMesh {
        fields: vec![Field {
            name: "zero".into(),
            values: vec![0.0; points.len()],
            source: FieldSource::Point,
            kind: FieldKind::Scalar,
            array: "zero".into(),
        }],
        points,
        tets,
        report: MeshReport::default(),
    };
    let mut ctx = context();
    ctx.limits.max_compute_workgroups_per_dimension = 100;
    let pipelines = VisibleFacesPipelines::new(&ctx).expect("pipelines");
    let s = scene(&ctx, &pipelines, mesh);
    assert_eq!(s.arrays.exterior_faces.len(), 80_000);
    for (what, camera) in orbits(&s.mesh).into_iter().take(4) {
        let visible = check(&ctx, &s, &camera, &format!("soup {what}"));
        // Each tet shows one to three faces to any outside viewpoint.
        assert!(visible.len() > 20_000 && visible.len() < 60_000, "{what}");
    }
}
