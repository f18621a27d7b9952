//! The partitioned renderer (src/gpu/partitioned.rs) in one process: P parts, segments
//! per start, depth-sorted compositing. With termination off its image is the
//! unpartitioned GPU image to max abs ≤ 1e-4 for P = 2, 4, 8 (METIS and RCB), on the
//! cube and the non-convex forebody, from the demo view, an axis view and an eye inside
//! the mesh; with the default termination the difference stays within 1 − threshold;
//! and pixels whose segments from 3 or more parts interleave in depth exist. The device
//! compositor (src/gpu/composite.rs) agrees with its CPU twin (src/composite) to 1e-6,
//! with the same counts, and depths are the unpartitioned renderer's.

mod support;

use glam::DVec3;
use tetcast::camera::Camera;
use tetcast::film::{assert_images_close, compare, Image};
use tetcast::gpu::partitioned::PartitionedRenderer;
use tetcast::gpu::renderer::{GpuRenderOptions, GpuRenderer};
use tetcast::gpu::twin::{Integrator, DEFAULT_TERMINATION};
use tetcast::partition::{partition, Partitioner};

use support::{context, forebody_eye_inside, load_shared, reference, Shared};

const SIZE: u32 = 64;
const OFF: GpuRenderOptions = GpuRenderOptions {
    integrator: Integrator::Exact,
    termination: 1.0,
};

fn max_abs(a: &Image, b: &Image) -> f32 {
    compare(a, b).expect("same size").max_abs as f32
}

fn axis_x() -> Camera {
    Camera {
        parallel: true,
        parallel_scale: 1.2,
        ..Camera::new(DVec3::new(-6.0, 0.0, 0.0), DVec3::ZERO, DVec3::Z)
    }
}

/// Renders `views` with P = 1 (the plain renderer) and with P parts by `method`; checks
/// the images agree to 1e-4 (termination off) and returns the most interleaved pixels.
fn check(
    name: &str,
    s: &Shared,
    views: &[(&str, Camera)],
    ps: &[usize],
    method: Partitioner,
) -> u64 {
    let ctx = context();
    let mut whole =
        GpuRenderer::new(ctx.clone(), &s.mesh, &s.topology, &s.field, &s.tf).expect("renderer");
    let singles: Vec<Image> = views
        .iter()
        .map(|(_, c)| whole.render(c, SIZE, SIZE, &OFF).expect("P = 1").0)
        .collect();
    let mut most_interleaved = 0;
    for &p in ps {
        let parts = partition(&s.mesh, &s.topology, p, method, None).expect("partition");
        let mut renderer =
            PartitionedRenderer::new(ctx.clone(), &s.mesh, &s.topology, &s.field, &s.tf, &parts)
                .expect("partitioned renderer");
        for ((view, camera), single) in views.iter().zip(&singles) {
            let (image, stats) = renderer.render(camera, SIZE, SIZE, &OFF).expect("frame");
            let d = max_abs(&image, single);
            println!(
                "{name} {view} P={p} {method}: max abs {d:.2e} vs P = 1, {} segments, \
                 {} interleaved pixels, imbalance (steps) {:.3}",
                stats.segments,
                stats.interleaved_pixels,
                stats.imbalance_steps()
            );
            assert!(d <= 1e-4, "{name} {view} P={p} {method}: max abs {d:.2e}");
            assert_eq!(stats.step_cap_hits(), 0, "{name} {view} P={p}");
            most_interleaved = most_interleaved.max(stats.interleaved_pixels);
            // Depth from the eye, as P = 1 has it (segments' t_in are rebased).
            let depth_error = image
                .depth
                .iter()
                .zip(&single.depth)
                .filter(|(a, b)| a.is_finite() || b.is_finite())
                .map(|(a, b)| (a - b).abs() / b.abs().max(1.0))
                .fold(0.0f32, f32::max);
            assert!(
                depth_error <= 1e-4,
                "{name} {view} P={p}: depth {depth_error:.2e}"
            );
            // The device compositor against its CPU twin: the same segments, pixels and
            // interleaved pixels, and the image to rounding (lavapipe, a CPU adapter,
            // composites on the host by default).
            renderer.set_gpu_composite(true);
            let (image, stats) = renderer.render(camera, SIZE, SIZE, &OFF).expect("frame");
            assert!(
                stats.gpu_composite,
                "{name} {view} P={p}: composited on the host"
            );
            renderer.set_gpu_composite(false);
            let (host, host_stats) = renderer.render(camera, SIZE, SIZE, &OFF).expect("frame");
            assert!(!host_stats.gpu_composite);
            let twin = max_abs(&image, &host);
            assert!(
                twin <= 1e-6,
                "{name} {view} P={p}: GPU vs CPU composite {twin:.2e}"
            );
            assert_eq!(image.depth, host.depth, "{name} {view} P={p}: depth");
            assert_eq!(
                (stats.segments, stats.rays, stats.interleaved_pixels),
                (
                    host_stats.segments,
                    host_stats.rays,
                    host_stats.interleaved_pixels
                ),
                "{name} {view} P={p}: segments, rays, interleaved pixels"
            );
        }
    }
    most_interleaved
}

#[test]
fn forebody_parts_give_the_unpartitioned_image() {
    let s = load_shared("forebody.vtu", "cam_fb.json", "tf_fb.json");
    let views = [
        ("demo", s.camera.clone()),
        ("axis +x", axis_x()),
        ("eye inside", forebody_eye_inside()),
    ];
    let interleaved = check("forebody", &s, &views, &[2, 4, 8], Partitioner::Metis);
    assert!(
        interleaved > 0,
        "no pixel has segments of 3 parts interleaved"
    );
    check("forebody", &s, &views[..2], &[4], Partitioner::Rcb);
}

#[test]
fn cube_parts_give_the_unpartitioned_image() {
    let s = load_shared("cube.vtu", "cam_cube.json", "tf_cube.json");
    let axis = Camera {
        parallel: true,
        parallel_scale: 1.2,
        ..Camera::new(DVec3::new(0.0, 0.0, 5.0), DVec3::ZERO, DVec3::Y)
    };
    let views = [("demo", s.camera.clone()), ("axis -z", axis)];
    check("cube", &s, &views, &[2, 4, 8], Partitioner::Metis);
    check("cube", &s, &views, &[4], Partitioner::Rcb);
}

/// Against the f64 reference too, and with the default termination within 1 − threshold
/// of the unpartitioned frame (a terminated segment stops, the next one still starts).
#[test]
fn forebody_parts_match_the_reference_and_bound_termination() {
    let s = load_shared("forebody.vtu", "cam_fb.json", "tf_fb.json");
    let ctx = context();
    let parts = partition(&s.mesh, &s.topology, 4, Partitioner::Metis, None).expect("parts");
    let mut renderer =
        PartitionedRenderer::new(ctx.clone(), &s.mesh, &s.topology, &s.field, &s.tf, &parts)
            .expect("renderer");
    let (image, _) = renderer.render(&s.camera, SIZE, SIZE, &OFF).expect("frame");
    let expected = reference(&s, &s.camera, SIZE);
    println!(
        "P = 4 vs reference: {}",
        compare(&image, &expected).unwrap()
    );
    assert_images_close("forebody P=4", &image, &expected, 60.0, 2e-3);

    let on = GpuRenderOptions {
        integrator: Integrator::Exact,
        termination: DEFAULT_TERMINATION,
    };
    let mut whole = GpuRenderer::new(ctx, &s.mesh, &s.topology, &s.field, &s.tf).expect("renderer");
    let (single, _) = whole.render(&s.camera, SIZE, SIZE, &on).expect("P = 1");
    let (split, _) = renderer.render(&s.camera, SIZE, SIZE, &on).expect("P = 4");
    let d = max_abs(&single, &split);
    println!("termination {DEFAULT_TERMINATION}: max abs {d:.2e} vs P = 1");
    assert!(d <= 1.0 - DEFAULT_TERMINATION + 1e-5, "max abs {d:.2e}");
}

/// `tetcast render` splits a mesh that does not fit the adapter's bindings by itself
/// (forced here by lowering the limit the host plans with to a third of the planes'
/// bytes), says so with -v, writes the partition keys into --stats, and the image
/// matches the f64 reference (`--backend cpu`) to 60 dB.
#[test]
fn render_splits_a_mesh_beyond_one_binding_by_itself() {
    use std::process::Command;
    let dir = std::env::temp_dir().join(format!("tetcast-autosplit-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let mesh = support::data_dir().join("cube.vtu");
    let (gpu, cpu, stats) = (dir.join("gpu.npy"), dir.join("cpu.npy"), dir.join("s.json"));
    let tets = 148_453u64;
    let limit = tets * 64 / 3;
    let run = |backend: &str, out: &std::path::Path, extra: &[&str]| {
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_tetcast"));
        cmd.args([
            "render",
            mesh.to_str().unwrap(),
            "--size",
            "48x48",
            "--termination",
            "1",
        ])
        .args(["--backend", backend, "-o", out.to_str().unwrap(), "-v"])
        .args(extra)
        .env("TETCAST_MAX_BINDING_BYTES", limit.to_string());
        let o = cmd.output().expect("runs");
        let err = String::from_utf8_lossy(&o.stderr).to_string();
        assert!(o.status.success(), "{backend}: {err}");
        err
    };
    let err = run("gpu", &gpu, &["--stats", stats.to_str().unwrap()]);
    println!("{err}");
    assert!(err.contains("does not fit one storage binding"), "{err}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
    let parts = json["partitions"].as_u64().expect("partitions key");
    assert!(parts >= 4, "{parts} parts for a third of the bytes");
    assert_eq!(json["ranks"].as_array().unwrap().len() as u64, parts);
    assert!(json["imbalance_steps"].as_f64().is_some());
    // Per-part set-up is measured per part; rank 0 alone composites in one process.
    let ranks = json["ranks"].as_array().unwrap();
    assert!(ranks
        .iter()
        .all(|r| r["seconds"]["view_indep_prep"].as_f64().unwrap() > 0.0));
    assert!(ranks[0]["seconds"]["segment_sort"].as_f64().is_some());
    assert!(ranks[1]["seconds"]["segment_sort"].is_null());
    run("cpu", &cpu, &[]);
    let (a, b) = (
        tetcast::film::read_npy(&gpu).unwrap(),
        tetcast::film::read_npy(&cpu).unwrap(),
    );
    assert_images_close("auto-split cube", &a, &b, 60.0, 2e-3);
    // Asking for fewer parts than fit is a clear error.
    let o = Command::new(env!("CARGO_BIN_EXE_tetcast"))
        .args([
            "render",
            mesh.to_str().unwrap(),
            "--size",
            "8x8",
            "--partitions",
            "2",
        ])
        .args(["-o", gpu.to_str().unwrap()])
        .env("TETCAST_MAX_BINDING_BYTES", limit.to_string())
        .output()
        .expect("runs");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("need at least"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// `tetcast bench distributed` prints the tables and writes a row per P, in process and
/// under mpiexec; the tet steps are the same for every P and both ways (watertight: each
/// tet a ray crosses is stepped once, whichever part holds it), so its k_o in tet steps
/// is exactly 0.
#[test]
fn bench_distributed_writes_rows_with_partition_invariant_steps() {
    let dir = std::env::temp_dir().join(format!("tetcast-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let json = dir.join("rows.json");
    let scene = support::cube_scene();
    let out = support::stdout_of_success(
        std::process::Command::new(env!("CARGO_BIN_EXE_tetcast"))
            .args([
                "bench",
                "distributed",
                "--scene",
                &scene,
                "--parts",
                "1,3",
                "--frames",
                "2",
                "--mpi-ranks",
                "3",
            ])
            .args(["--sizes", "32", "--json", json.to_str().unwrap()]),
    );
    assert!(
        out.contains("load imb (steps)") && out.contains("ray casting (max)"),
        "{out}"
    );
    let rows: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let rows = rows.as_array().unwrap();
    let (local, mpi): (Vec<_>, Vec<_>) = rows.iter().partition(|r| r["mode"] == "in-process");
    assert_eq!(local.len(), 2);
    assert_eq!(local[0]["tet_steps"], local[1]["tet_steps"], "{rows:?}");
    // `mpiexec -n 3` frames step the same tets and split them as unevenly as 3 parts in
    // one process.
    assert_eq!(mpi.len(), 1, "{rows:?}");
    assert_eq!(mpi[0]["parts"], 3);
    assert_eq!(mpi[0]["tet_steps"], local[1]["tet_steps"], "{rows:?}");
    assert_eq!(
        mpi[0]["imbalance_steps"], local[1]["imbalance_steps"],
        "{rows:?}"
    );
    assert!(out.contains("under mpiexec"), "{out}");
    assert_eq!(rows[1]["overhead_steps"].as_f64(), Some(0.0));
    assert!(rows[1]["imbalance_steps"].as_f64().unwrap() > 0.0);
    let _ = std::fs::remove_dir_all(&dir);
}

/// `--balance static:N --frames orbit:A,zoom:B` (src/balance.rs, src/camera/sequence.rs):
/// N·P parts dealt round-robin to P ranks, one load record per frame and their means,
/// the top-level imbalance equal to the means, and the image of the last frame within
/// 1e-4 of the same sequence with one part per rank.
#[test]
fn a_static_deal_over_a_sequence_reports_each_frame_and_keeps_the_image() {
    use std::process::Command;
    let dir = std::env::temp_dir().join(format!("tetcast-balance-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let data = support::data_dir();
    let run = |balance: &str| -> (serde_json::Value, tetcast::film::Image) {
        let (stats, out) = (
            dir.join(format!("{balance}.json")),
            dir.join(format!("{}.exr", balance.replace(':', "-"))),
        );
        support::stdout_of_success(
            support::render_forebody()
                .args(["--size", "40x40", "--partitions", "2", "--balance", balance])
                .args([
                    "--frames",
                    "orbit:2,zoom:2",
                    "--termination",
                    "1",
                    "--no-cache",
                ])
                .arg("--stats")
                .arg(&stats)
                .arg("-o")
                .arg(&out),
        );
        let s = serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
        (s, tetcast::film::read_image(&out).unwrap().0)
    };
    let (none, one_each) = run("none");
    let (dealt, image) = run("static:2");
    assert_eq!(dealt["balance"], "static:2");
    assert_eq!(dealt["partitions"], 4, "{dealt}");
    assert_eq!(dealt["ranks"].as_array().unwrap().len(), 2);
    let owners: Vec<u64> = dealt["parts"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["rank"].as_u64().unwrap())
        .collect();
    assert_eq!(owners, [0, 1, 0, 1]);
    for s in [&none, &dealt] {
        let frames = s["frames"].as_array().unwrap();
        assert_eq!(frames.len(), 4, "{s}");
        let mean = frames
            .iter()
            .map(|f| f["imbalance_steps"].as_f64().unwrap())
            .sum::<f64>()
            / 4.0;
        assert!((s["summary"]["imbalance_steps"].as_f64().unwrap() - mean).abs() < 1e-12);
        assert_eq!(s["imbalance_steps"], s["summary"]["imbalance_steps"]);
        assert_eq!(s["imbalance_time"], s["summary"]["imbalance_time"]);
        assert!(frames.iter().all(|f| f["parts_moved"] == 0.0));
        // Each frame's steps are the ranks' sum; the zoom's last frame has the eye inside.
        assert!(frames
            .iter()
            .all(|f| f["tet_steps_total"].as_f64().unwrap() > 0.0));
    }
    // Every frame marches the same tets however they are dealt (the partition differs:
    // 2 against 4 METIS parts, so a ray's steps split differently but add up alike).
    for (a, b) in none["frames"]
        .as_array()
        .unwrap()
        .iter()
        .zip(dealt["frames"].as_array().unwrap())
    {
        assert_eq!(a["tet_steps_total"], b["tet_steps_total"], "{a} vs {b}");
    }
    let diff = compare(&image, &one_each).unwrap();
    assert!(diff.max_abs <= 1e-4, "{diff}");
    // Refusals.
    for (args, wanted) in [
        (vec!["--frames", "orbit:2"], "--partitions P"),
        (vec!["--balance", "dynamic"], "--partitions P"),
        (
            vec!["--partitions", "2", "--balance", "dynamic", "--mpi-steal"],
            "under mpirun",
        ),
        (
            vec!["--partitions", "2", "--frames", "orbit:2", "--repeat", "2"],
            "--repeat",
        ),
    ] {
        let o = Command::new(env!("CARGO_BIN_EXE_tetcast"))
            .arg("render")
            .arg(data.join("cube.vtu"))
            .args(args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && err.contains(wanted), "{err}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
