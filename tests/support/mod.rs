//! Helpers shared by the GPU integration tests (tests/gpu_*.rs): each test file is its
//! own crate and does `mod support;`, so one copy serves them all.

// Each test crate compiles this whole module but uses only some of it; the rest would
// warn as dead code in that crate.
#![allow(dead_code)]

use glam::DVec3;
use std::path::{Path, PathBuf};
use tetcast::camera::Camera;
use tetcast::film::Image;
use tetcast::gpu::device::{ensure_runtime_dir, GpuContext};
use tetcast::mesh::generate::{generate, GridParams, MeshKind};
use tetcast::mesh::TetMesh;
use tetcast::reference::{RenderOptions, Scene};
use tetcast::topology::Topology;
use tetcast::transfer::{load_transfer_function, TfContext, TransferFunction};

/// The shared test data folder (`data/` at the crate root).
pub fn data_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("data")
}

/// A GPU context; panics if there is no adapter (a GPU test never skips).
pub fn context() -> GpuContext {
    ensure_runtime_dir();
    GpuContext::new(None).unwrap_or_else(|e| panic!("no GPU context: {e}"))
}

/// A mesh with its topology, the field rendered, a transfer function and a camera.
pub struct Shared {
    pub mesh: TetMesh,
    pub topology: Topology,
    pub field: Vec<f64>,
    pub tf: TransferFunction,
    pub camera: Camera,
}

/// One of the shared scenes in `data/`: mesh (default field), camera and transfer function.
pub fn load_shared(mesh_file: &str, camera_file: &str, tf_file: &str) -> Shared {
    let data = data_dir();
    let mesh = tetcast::mesh::load_mesh(&data.join(mesh_file)).expect("shared mesh");
    let topology = Topology::build(&mesh);
    let field = mesh.default_field().expect("a field");
    let ctx = TfContext {
        field_range: mesh.field_range(field),
        range: None,
        unit_distance: 1.0,
    };
    let tf = load_transfer_function(&data.join(tf_file), &ctx)
        .expect("shared tf")
        .tf;
    let (camera, _) = Camera::from_json_file(data.join(camera_file)).expect("shared camera");
    Shared {
        field: field.values.clone(),
        mesh,
        topology,
        tf,
        camera,
    }
}

/// A generated n³ grid of `kind` with its `radial` field.
pub fn grid_shared(kind: MeshKind, n: usize, tf: TransferFunction, camera: Camera) -> Shared {
    let mesh = generate(&GridParams::new(kind, [n, n, n])).expect("grid");
    let topology = Topology::build(&mesh);
    let field = mesh.field("radial").expect("radial").values.clone();
    Shared {
        mesh,
        topology,
        field,
        tf,
        camera,
    }
}

/// The f64 reference image of `s` from `camera`, `size` × `size`.
pub fn reference(s: &Shared, camera: &Camera, size: u32) -> Image {
    Scene::new(&s.mesh, &s.topology, &s.field, &s.tf)
        .render(camera, &RenderOptions::new(size, size), &|| {})
        .0
}

/// Steep τ with breakpoints inside the radial field's range.
pub fn steep_tf() -> TransferFunction {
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

/// White, with the same τ everywhere.
pub fn constant_tf(tau: f64) -> TransferFunction {
    TransferFunction {
        color: vec![(-10.0, [1.0; 3]), (10.0, [1.0; 3])],
        tau: vec![(-10.0, tau), (10.0, tau)],
    }
}

/// An orthographic camera looking along the axis `forward` at the middle of the unit box,
/// parallel scale 1/4, shifted by 1/256 across: a 64 × 64 image then has its pixel
/// centres exactly on multiples of 1/128 from 1/4 to 3/4 − 1/128, so on every vertex
/// and edge of an 8³ Kuhn grid seen end-on, with the box's silhouette outside the image
/// (a centre exactly on a silhouette is a ray in a boundary face, which either side may
/// take).
pub fn axis_camera(forward: DVec3, up: DVec3) -> Camera {
    let across = DVec3::ONE - forward.abs();
    let centre = DVec3::splat(0.5) + across / 256.0;
    Camera {
        parallel: true,
        parallel_scale: 0.25,
        ..Camera::new(centre - forward * 3.0, centre, up)
    }
}

/// The interval of a ray inside the box `[lo, hi]` (slab test), clipped to t ≥ t_near.
pub fn slab(origin: DVec3, dir: DVec3, lo: DVec3, hi: DVec3, t_near: f64) -> f64 {
    let (mut t0, mut t1) = (t_near, f64::INFINITY);
    for a in 0..3 {
        if dir[a] == 0.0 {
            if origin[a] < lo[a] || origin[a] > hi[a] {
                return 0.0;
            }
            continue;
        }
        let (u, v) = ((lo[a] - origin[a]) / dir[a], (hi[a] - origin[a]) / dir[a]);
        t0 = t0.max(u.min(v));
        t1 = t1.min(u.max(v));
    }
    (t1 - t0).max(0.0)
}

/// A perspective eye inside the forebody's mesh, far from the body (every ray starts in
/// the eye's tet as well as at its entries).
pub fn forebody_eye_inside() -> Camera {
    Camera {
        view_angle: 60.0,
        ..Camera::new(
            DVec3::new(-2.0, -1.5, 1.0),
            DVec3::new(0.75, 0.0, 0.0),
            DVec3::Z,
        )
    }
}

/// `tetcast` run as `mpiexec -n ranks tetcast` when ranks > 1, else directly (the MPI
/// tests: tests/mpi_render.rs, tests/pieces.rs).
pub fn tetcast_on_ranks(ranks: u32) -> std::process::Command {
    let bin = env!("CARGO_BIN_EXE_tetcast");
    if ranks > 1 {
        let mut c = std::process::Command::new("mpiexec");
        c.args(["-n", &ranks.to_string(), bin]);
        c
    } else {
        std::process::Command::new(bin)
    }
}

/// The shipped cube as a bench's `--scene MESH:CAMERA:TF`.
pub fn cube_scene() -> String {
    let data = data_dir();
    format!(
        "{}:{}:{}",
        data.join("cube.vtu").display(),
        data.join("cam_cube.json").display(),
        data.join("tf_cube.json").display()
    )
}

/// Runs `command`; panics with its output unless it succeeds; returns its stdout.
pub fn stdout_of_success(command: &mut std::process::Command) -> String {
    let o = command.output().expect("runs");
    let out = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(
        o.status.success(),
        "{out}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    out
}

/// `tetcast render` of the shipped forebody with its camera and TF (more arguments follow).
pub fn render_forebody() -> std::process::Command {
    let data = data_dir();
    let mut command = std::process::Command::new(env!("CARGO_BIN_EXE_tetcast"));
    command
        .arg("render")
        .arg(data.join("forebody.vtu"))
        .arg("--camera")
        .arg(data.join("cam_fb.json"))
        .arg("--tf")
        .arg(data.join("tf_fb.json"));
    command
}

/// Runs the tetcast binary with `args` and `env`: (success, stdout, stderr).
pub fn tetcast_with_env(args: &[&str], env: &[(&str, &str)]) -> (bool, String, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_tetcast"))
        .args(args)
        .envs(env.iter().copied())
        .output()
        .expect("tetcast runs");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Runs the tetcast binary with `args`: (success, stdout, stderr).
pub fn tetcast(args: &[&str]) -> (bool, String, String) {
    tetcast_with_env(args, &[])
}
