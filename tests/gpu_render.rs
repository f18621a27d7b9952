//! The whole GPU frame (`GpuRenderer`: visible faces → GPU raster → march → one readback)
//! against the f64 reference (`exact`, termination off, the 60 dB / 2e-3): the
//! shared cube and forebody, a Kuhn grid seen along an axis, the eye inside the forebody's
//! mesh; constant-τ watertightness on an oblique Kuhn grid; determinism; and
//! `tetcast render --backend gpu --stats` end to end against `--backend cpu`.

mod support;

use glam::DVec3;
use std::path::Path;
use std::process::Command;
use tetcast::camera::Camera;
use tetcast::film::{assert_images_close, compare, compare_files, Image};
use tetcast::gpu::device::GpuContext;
use tetcast::gpu::renderer::{GpuFrameStats, GpuRenderOptions, GpuRenderer};
use tetcast::gpu::twin::{Integrator, TwinScene};
use tetcast::mesh::generate::MeshKind;

use support::{
    axis_camera, constant_tf, context, data_dir, forebody_eye_inside, grid_shared, load_shared,
    reference, slab, steep_tf, Shared,
};

const MIN_PSNR_DB: f64 = 60.0;
const MAX_ABS: f64 = 2e-3;

const OFF: GpuRenderOptions = GpuRenderOptions {
    integrator: Integrator::Exact,
    termination: 1.0,
};

/// One GPU frame of `s` from `camera` (after a warm-up frame that compiles the pipelines).
fn gpu_frame(
    ctx: GpuContext,
    s: &Shared,
    camera: &Camera,
    size: u32,
) -> (Image, GpuFrameStats, GpuContext) {
    let mut renderer =
        GpuRenderer::new(ctx, &s.mesh, &s.topology, &s.field, &s.tf).expect("renderer");
    renderer.render(camera, size, size, &OFF).expect("warm-up");
    let (image, stats) = renderer.render(camera, size, size, &OFF).expect("frame");
    (image, stats, renderer.into_context())
}

/// The whole GPU frame vs the reference; returns the frame's stats.
fn check(name: &str, ctx: GpuContext, s: &Shared, camera: &Camera, size: u32) -> GpuFrameStats {
    let (gpu, stats, _) = gpu_frame(ctx, s, camera, size);
    let reference = reference(s, camera, size);
    eprintln!(
        "{name}: GPU frame vs reference {}; {stats:?}",
        compare(&gpu, &reference).unwrap()
    );
    assert_images_close(name, &gpu, &reference, MIN_PSNR_DB, MAX_ABS);
    assert_eq!(stats.step_cap_hits, 0, "{name}: step cap hit");
    assert_eq!(stats.entry_retries, 0, "{name}");
    assert!(stats.rays > 0 && stats.tet_steps > 0, "{name}: {stats:?}");
    stats
}

#[test]
fn cube_frame_matches_reference() {
    let s = load_shared("cube.vtu", "cam_cube.json", "tf_cube.json");
    check("gpu-render-cube", context(), &s, &s.camera, 96);
}

#[test]
fn cube_oblique_orthographic_frame_matches_reference() {
    let s = load_shared("cube.vtu", "cam_cube.json", "tf_cube.json");
    // The shared camera's oblique direction, parallel projection framing the cube.
    let ortho = Camera {
        parallel: true,
        parallel_scale: 2.0,
        ..s.camera.clone()
    };
    let stats = check("gpu-render-cube-ortho", context(), &s, &ortho, 96);
    // The silhouette is inside the image.
    assert!(
        stats.rays > 96 * 96 / 4 && stats.rays < 96 * 96,
        "{stats:?}"
    );
}

#[test]
fn forebody_frame_matches_reference() {
    let s = load_shared("forebody.vtu", "cam_fb.json", "tf_fb.json");
    check("gpu-render-forebody", context(), &s, &s.camera, 96);
}

#[test]
fn kuhn_grid_along_an_axis_matches_reference() {
    let s = grid_shared(
        MeshKind::Kuhn,
        8,
        steep_tf(),
        axis_camera(DVec3::NEG_Z, DVec3::Y),
    );
    let stats = check("gpu-render-kuhn-axis", context(), &s, &s.camera, 64);
    // The silhouette is outside the image: every pixel enters the grid once (candidates
    // the march rejects aside).
    assert_eq!((stats.rays, stats.starts), (64 * 64, 64 * 64));
    assert!(stats.entries >= stats.starts);
}

#[test]
fn eye_inside_the_forebody_mesh_matches_reference() {
    let s = load_shared("forebody.vtu", "cam_fb.json", "tf_fb.json");
    // Far from the body, in the mesh around it (tests/gpu_march.rs's eye-inside view).
    let inside = forebody_eye_inside();
    let twin = TwinScene::new(&s.mesh, &s.topology, &s.field, &s.tf);
    assert!(
        twin.prepare(&inside, 8, 8).eye.is_some(),
        "the eye is in the mesh"
    );
    let stats = check("gpu-render-forebody-eye-inside", context(), &s, &inside, 64);
    assert!(stats.eye_inside);
    // Every ray starts at the eye.
    assert_eq!(stats.rays, 64 * 64);
    assert!(stats.starts >= stats.rays);
}

#[test]
fn constant_tau_on_an_oblique_kuhn_grid_is_watertight() {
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
    let mut ctx = Some(context());
    for (name, camera) in [("perspective", oblique), ("orthographic", oblique_ortho)] {
        let size = 80;
        let s = grid_shared(MeshKind::Kuhn, 5, constant_tf(tau), camera.clone());
        let (image, stats, back) = gpu_frame(ctx.take().expect("context"), &s, &camera, size);
        ctx = Some(back);
        // A convex box: each covered pixel enters exactly once (no double hit, no crack).
        assert_eq!(stats.starts, stats.rays, "{name}: {stats:?}");
        let rays = camera.rays(size, size);
        let mut covered = 0;
        let mut worst = 0.0f64;
        for j in 0..size {
            for i in 0..size {
                let ray = rays.ray(i, j);
                let chord = slab(ray.origin, ray.dir, DVec3::ZERO, DVec3::ONE, ray.t_near);
                let want = -(-tau * chord).exp_m1();
                let got = image.rgba[image.index(i, j)][3] as f64;
                worst = worst.max((got - want).abs());
                assert!(
                    (got - want).abs() <= 2e-5,
                    "{name}: pixel ({i}, {j}): alpha {got} vs 1 − exp(−τL) = {want}"
                );
                covered += (chord > 1e-4) as usize;
            }
        }
        eprintln!("watertight-{name}: {covered} covered pixels, worst |ΔA| {worst:.2e}");
        assert!(covered > (size * size / 8) as usize, "{name}: in view");
    }
}

#[test]
fn two_frames_are_identical() {
    let s = load_shared("forebody.vtu", "cam_fb.json", "tf_fb.json");
    let mut renderer =
        GpuRenderer::new(context(), &s.mesh, &s.topology, &s.field, &s.tf).expect("renderer");
    let opts = GpuRenderOptions::default();
    let (a, sa) = renderer.render(&s.camera, 96, 96, &opts).expect("frame");
    let (b, sb) = renderer.render(&s.camera, 96, 96, &opts).expect("frame");
    // The instrumented variant renders the same image too.
    let (c, _) = renderer
        .render_instrumented(&s.camera, 96, 96, &opts)
        .expect("frame");
    assert_eq!(a.rgba, b.rgba);
    assert_eq!(a.depth, b.depth);
    assert_eq!(a.rgba, c.rgba);
    assert_eq!(
        (sa.rays, sa.entries, sa.tet_steps),
        (sb.rays, sb.entries, sb.tet_steps)
    );
}

#[test]
fn cli_gpu_backend_writes_stats_and_matches_cpu() {
    let dir = std::env::temp_dir().join(format!("tetcast-gpu-render-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let data = data_dir();
    let run = |backend: &str, out: &Path, stats: &Path| {
        let output = support::render_forebody()
            .args([
                "--size",
                "64x48",
                "--termination",
                "1",
                "--backend",
                backend,
            ])
            .args(["--repeat", "2", "-v", "--stats"])
            .arg(stats)
            .arg("-o")
            .arg(out)
            .output()
            .expect("tetcast runs");
        assert!(
            output.status.success(),
            "{backend}: {}",
            String::from_utf8_lossy(&output.stderr)
        );
        output
    };
    let (gpu_exr, cpu_exr) = (dir.join("gpu.exr"), dir.join("cpu.exr"));
    let (gpu_json, cpu_json) = (dir.join("gpu.json"), dir.join("cpu.json"));
    let out = run("gpu", &gpu_exr, &gpu_json);
    assert!(String::from_utf8_lossy(&out.stderr).contains("adapter:"));
    run("cpu", &cpu_exr, &cpu_json);
    let stats: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&gpu_json).unwrap()).unwrap();
    assert_eq!(stats["backend"], "gpu");
    assert!(stats["adapter"]["name"]
        .as_str()
        .is_some_and(|n| !n.is_empty()));
    assert!(stats["adapter"]["backend"].is_string());
    for key in [
        "load",
        "view_indep_prep",
        "upload",
        "visible_faces",
        "raster",
        "march",
        "readback",
        "frame",
    ] {
        assert!(
            stats["seconds"][key].as_f64().is_some(),
            "seconds.{key}: {stats}"
        );
    }
    assert_eq!(stats["entry_retries"], 0);
    assert_eq!(stats["step_cap_hits"], 0);
    assert!(stats["tet_steps"].as_u64().unwrap() > 0);
    let diff = compare_files(&gpu_exr, &cpu_exr).unwrap();
    eprintln!("cli gpu vs cpu: {diff}");
    assert!(diff.psnr_db >= MIN_PSNR_DB, "{diff}");
    // The cpu backend takes no fixed integrator.
    let bad = Command::new(env!("CARGO_BIN_EXE_tetcast"))
        .arg("render")
        .arg(data.join("cube.vtu"))
        .args(["--backend", "cpu", "--integrator", "fixed", "-o"])
        .arg(dir.join("bad.png"))
        .output()
        .unwrap();
    assert!(!bad.status.success());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn near_plane_cutting_the_forebody_matches_reference() {
    let s = load_shared("forebody.vtu", "cam_fb.json", "tf_fb.json");
    // The demo view with `near` 5 from the eye: the plane cuts the mesh through the body,
    // so rays start inside the mesh at `near` (both renderers' [near, far]).
    let mut cut = s.camera.clone();
    cut.clipping_range = (5.0, f64::INFINITY);
    let twin = TwinScene::new(&s.mesh, &s.topology, &s.field, &s.tf);
    assert!(twin.prepare(&cut, 8, 8).eye.is_none(), "the eye is outside");
    let stats = check("gpu-render-forebody-near-cut", context(), &s, &cut, 64);
    // The cut removed what lies before it: the image differs from the uncut one.
    let (uncut, _, _) = gpu_frame(context(), &s, &s.camera, 64);
    let (clipped, _, _) = gpu_frame(context(), &s, &cut, 64);
    let diff = compare(&uncut, &clipped).unwrap();
    assert!(diff.max_abs > 0.05, "near 5 changed nothing: {diff}");
    assert!(stats.rays > 0);
}

#[test]
fn fixed_converges_toward_exact_as_dt_shrinks() {
    let s = load_shared("forebody.vtu", "cam_fb.json", "tf_fb.json");
    let mut renderer =
        GpuRenderer::new(context(), &s.mesh, &s.topology, &s.field, &s.tf).expect("renderer");
    let size = 64;
    let (exact, _) = renderer.render(&s.camera, size, size, &OFF).expect("exact");
    let mut errors = Vec::new();
    for dt_scale in [1.0f32, 0.25, 0.0625] {
        let o = GpuRenderOptions {
            integrator: Integrator::Fixed { dt_scale },
            termination: 1.0,
        };
        let (fixed, stats) = renderer.render(&s.camera, size, size, &o).expect("fixed");
        assert_eq!(stats.step_cap_hits, 0, "dt-scale {dt_scale}");
        let c = compare(&fixed, &exact).unwrap();
        eprintln!("fixed dt-scale {dt_scale} vs exact: {c}");
        errors.push(c.rmse);
    }
    // The error falls with Δt; once Δt is below the tets' size (the samples at face
    // crossings dominate before) it falls fast: measured 2.3e-4, 1.3e-4, 1.6e-5.
    assert!(errors.windows(2).all(|w| w[1] < 0.8 * w[0]), "{errors:?}");
    assert!(errors[2] < 0.2 * errors[0], "{errors:?}");
}

#[test]
fn preintegrated_converges_with_its_table_and_follows_a_tf_change() {
    let s = load_shared("cube.vtu", "cam_cube.json", "tf_cube.json");
    let mut renderer =
        GpuRenderer::new(context(), &s.mesh, &s.topology, &s.field, &s.tf).expect("renderer");
    let size = 48;
    let (exact, _) = renderer.render(&s.camera, size, size, &OFF).expect("exact");
    let options = |size| GpuRenderOptions {
        integrator: Integrator::Preintegrated { size },
        termination: 1.0,
    };
    let errors: Vec<f64> = [16, 64]
        .into_iter()
        .map(|n| {
            let (image, _) = renderer
                .render(&s.camera, size, size, &options(n))
                .expect("table");
            let c = compare(&image, &exact).unwrap();
            eprintln!("preintegrated {n} vs exact: {c}");
            c.rmse
        })
        .collect();
    assert!(errors[1] < 0.5 * errors[0], "{errors:?}");
    // A TF change builds the table again on the device: the frame equals a new
    // renderer's under that TF, bit for bit.
    let denser = tetcast::transfer::TransferFunction {
        tau: s.tf.tau.iter().map(|&(x, t)| (x, 3.0 * t)).collect(),
        ..s.tf.clone()
    };
    renderer.set_transfer_function(&denser);
    let (changed, _) = renderer
        .render(&s.camera, size, size, &options(64))
        .expect("changed");
    let mut fresh =
        GpuRenderer::new(context(), &s.mesh, &s.topology, &s.field, &denser).expect("renderer");
    let (want, _) = fresh
        .render(&s.camera, size, size, &options(64))
        .expect("fresh");
    assert!(
        changed.rgba == want.rgba,
        "{}",
        compare(&changed, &want).unwrap()
    );
    let (before, _) = fresh.render(&s.camera, size, size, &OFF).expect("exact");
    let c = compare(&changed, &before).unwrap();
    assert!(
        c.psnr_db > 60.0,
        "the denser TF's table vs its exact frame: {c}"
    );
}

#[test]
fn adaptive_beats_fixed_at_the_same_knob_and_converges() {
    let s = load_shared("forebody.vtu", "cam_fb.json", "tf_fb.json");
    let mut renderer =
        GpuRenderer::new(context(), &s.mesh, &s.topology, &s.field, &s.tf).expect("renderer");
    let size = 64;
    let (exact, _) = renderer.render(&s.camera, size, size, &OFF).expect("exact");
    let error = |renderer: &mut GpuRenderer, integrator| {
        let o = GpuRenderOptions {
            integrator,
            termination: 1.0,
        };
        let (image, stats) = renderer.render(&s.camera, size, size, &o).expect("render");
        assert_eq!(stats.step_cap_hits, 0, "{integrator:?}");
        let c = compare(&image, &exact).unwrap();
        eprintln!("{integrator:?} vs exact: {c}");
        c.rmse
    };
    let fixed = error(&mut renderer, Integrator::Fixed { dt_scale: 1.0 });
    let adaptive: Vec<f64> = [3.0f32, 1.0, 0.1]
        .into_iter()
        .map(|dt_scale| error(&mut renderer, Integrator::Adaptive { dt_scale }))
        .collect();
    // The lattice aliases the forebody's steep TF; steps placed by the TF's variation
    // do not (measured here at 64²: RMSE fixed 2.1e-4, adaptive 1.1e-4 at 1, 2.3e-5 at
    // 0.1).
    assert!(adaptive[1] < 0.7 * fixed, "{adaptive:?} vs fixed {fixed}");
    assert!(
        adaptive.windows(2).all(|w| w[1] < 0.8 * w[0]),
        "{adaptive:?}"
    );
}

#[test]
fn lists_beyond_the_entry_buffer_render_in_tiles_identically() {
    let s = load_shared("forebody.vtu", "cam_fb.json", "tf_fb.json");
    let size = 64;
    let mut renderer =
        GpuRenderer::new(context(), &s.mesh, &s.topology, &s.field, &s.tf).expect("renderer");
    let (whole, whole_stats) = renderer.render(&s.camera, size, size, &OFF).expect("whole");
    assert_eq!(whole_stats.entry_tiles, 1);
    let entry_bytes = 8;
    // A fifth of the lists per tile (windows of rows), then less than one row's lists
    // (windows of pixels).
    for (name, entries) in [("rows", whole_stats.entries / 5), ("pixels", 40)] {
        renderer
            .set_entry_limit(size, size, entries * entry_bytes)
            .expect("limit");
        let (tiled, stats) = renderer.render(&s.camera, size, size, &OFF).expect(name);
        eprintln!(
            "{name}: {} tiles of at most {entries} entries",
            stats.entry_tiles
        );
        assert!(stats.entry_tiles >= 5, "{name}: {stats:?}");
        assert_eq!(tiled.rgba, whole.rgba, "{name}: tiles changed the image");
        assert_eq!(tiled.depth, whole.depth, "{name}");
        assert_eq!(
            (stats.entries, stats.starts, stats.tet_steps, stats.rays),
            (
                whole_stats.entries,
                whole_stats.starts,
                whole_stats.tet_steps,
                whole_stats.rays
            ),
            "{name}"
        );
    }
    // A buffer smaller than one pixel's list cannot be tiled: a clear error.
    renderer
        .set_entry_limit(size, size, entry_bytes)
        .expect("limit");
    let Err(err) = renderer.render(&s.camera, size, size, &OFF) else {
        panic!("one entry per tile cannot hold the lists");
    };
    let err = err.to_string();
    assert!(err.contains("one pixel's entry list"), "{err}");
}

/// A tiled frame waited for window by window is given up after a window when its cancel
/// check says so (a viewer's newer request), asked once per window but the last; the
/// next frame is the whole frame, bit for bit. A window marched in slices is the same
/// frame, and is given up between slices too.
#[test]
fn a_tiled_frame_is_given_up_between_windows_and_the_next_is_whole() {
    use std::sync::atomic::{AtomicUsize, Ordering};
    use std::sync::Arc;
    use tetcast::gpu::renderer::GpuRenderError;
    let s = load_shared("forebody.vtu", "cam_fb.json", "tf_fb.json");
    let size = 64;
    let mut renderer =
        GpuRenderer::new(context(), &s.mesh, &s.topology, &s.field, &s.tf).expect("renderer");
    let (whole, whole_stats) = renderer.render(&s.camera, size, size, &OFF).expect("whole");
    renderer.set_wait_between_windows(true);
    renderer
        .set_entry_limit(size, size, whole_stats.entries / 4 * 8)
        .expect("limit");
    let asked = Arc::new(AtomicUsize::new(0));
    let give_up_after = |windows: usize| {
        let asked = asked.clone();
        asked.store(0, Ordering::SeqCst);
        Arc::new(move || asked.fetch_add(1, Ordering::SeqCst) + 1 >= windows)
    };
    // Never given up: asked once between each two windows.
    renderer.set_cancel(Some(give_up_after(usize::MAX)));
    let (tiled, stats) = renderer.render(&s.camera, size, size, &OFF).expect("tiled");
    assert!(stats.entry_tiles >= 4, "{stats:?}");
    assert_eq!(asked.load(Ordering::SeqCst) as u64, stats.entry_tiles - 1);
    assert_eq!(tiled.rgba, whole.rgba);
    // Given up after the second window.
    renderer.set_cancel(Some(give_up_after(2)));
    match renderer.render(&s.camera, size, size, &OFF) {
        Err(GpuRenderError::Cancelled) => {}
        other => panic!("not given up: {:?}", other.map(|(_, s)| s)),
    }
    assert_eq!(asked.load(Ordering::SeqCst), 2);
    // The next frame starts afresh.
    renderer.set_cancel(None);
    let (again, again_stats) = renderer.render(&s.camera, size, size, &OFF).expect("again");
    assert_eq!(again.rgba, whole.rgba, "the given-up frame left a trace");
    assert_eq!(again.depth, whole.depth);
    assert_eq!(again_stats.tet_steps, whole_stats.tet_steps);

    // One window marched in 5 slices: the same frame, the check asked between slices.
    renderer
        .set_entry_limit(size, size, u64::MAX)
        .expect("no limit");
    renderer.set_march_slices(5);
    renderer.set_cancel(Some(give_up_after(usize::MAX)));
    let (sliced, sliced_stats) = renderer
        .render(&s.camera, size, size, &OFF)
        .expect("sliced");
    assert_eq!(sliced_stats.entry_tiles, 1);
    assert_eq!(asked.load(Ordering::SeqCst), 4);
    assert_eq!(sliced.rgba, whole.rgba, "slices changed the image");
    assert_eq!(sliced.depth, whole.depth);
    assert_eq!(
        (sliced_stats.tet_steps, sliced_stats.starts),
        (whole_stats.tet_steps, whole_stats.starts)
    );
    renderer.set_cancel(Some(give_up_after(3)));
    assert!(matches!(
        renderer.render(&s.camera, size, size, &OFF),
        Err(GpuRenderError::Cancelled)
    ));
    renderer.set_cancel(None);
    let (again, _) = renderer.render(&s.camera, size, size, &OFF).expect("again");
    assert_eq!(again.rgba, whole.rgba);
}
