//! The error estimate (src/estimate.rs, `render --estimate-error`): on the shared views,
//! for the exact and the fixed-Δt GPU images, the interval holds the true PSNR against
//! the f64 reference, and the estimate lies within 2 dB of it; the stats carry it, and
//! carry `null` without the flag.

mod support;

use serde_json::Value;
use tetcast::estimate::{estimate_error, EstimateOptions};
use tetcast::film::compare;
use tetcast::gpu::renderer::{GpuRenderOptions, GpuRenderer};
use tetcast::gpu::twin::Integrator;
use tetcast::reference::Scene;

use support::{context, load_shared, reference};

const SIZE: u32 = 512;

#[test]
fn the_interval_holds_the_true_psnr_on_the_shared_views() {
    for (mesh, camera, tf) in [
        ("cube.vtu", "cam_cube.json", "tf_cube.json"),
        ("forebody.vtu", "cam_fb.json", "tf_fb.json"),
    ] {
        let s = load_shared(mesh, camera, tf);
        let truth = reference(&s, &s.camera, SIZE);
        let scene = Scene::new(&s.mesh, &s.topology, &s.field, &s.tf);
        let mut renderer =
            GpuRenderer::new(context(), &s.mesh, &s.topology, &s.field, &s.tf).expect("gpu");
        for integrator in [
            Integrator::Exact,
            Integrator::Fixed { dt_scale: 1.0 },
            Integrator::Adaptive { dt_scale: 1.0 },
            Integrator::Preintegrated { size: 64 },
        ] {
            let options = GpuRenderOptions {
                integrator,
                termination: 1.0,
            };
            let (image, _) = renderer
                .render(&s.camera, SIZE, SIZE, &options)
                .expect("frame");
            let true_db = compare(&image, &truth).unwrap().psnr_db;
            let e = estimate_error(&scene, &s.camera, &image, &EstimateOptions::default());
            eprintln!(
                "{mesh} {integrator:?}: true {true_db:.2} dB, estimate {:.2} dB in [{:.2}, {:?}] from {} pixels",
                e.psnr_db, e.low_db, e.high_db, e.pixels
            );
            assert_eq!(e.pixels, 2621, "1 % of 512²");
            let high = e.high_db.expect("these images have errors");
            assert!(
                e.low_db <= true_db && true_db <= high,
                "{mesh} {integrator:?}: true {true_db} dB outside {e:?}"
            );
            assert!(
                (e.psnr_db - true_db).abs() < 2.0,
                "{mesh} {integrator:?}: {e:?}"
            );
        }
    }
}

#[test]
fn stats_carry_the_estimate_and_null_without_it() {
    let dir = std::env::temp_dir().join(format!("tetcast-estimate-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let data = support::data_dir();
    let mesh = data.join("cube.vtu");
    let run = |extra: &[&str]| -> (String, Value) {
        let stats = dir.join("s.json");
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_tetcast"))
            .arg("render")
            .arg(&mesh)
            .args(["--size", "40x30", "-v", "-o"])
            .arg(dir.join("x.exr"))
            .arg("--stats")
            .arg(&stats)
            .args(extra)
            .output()
            .expect("runs");
        let err = String::from_utf8_lossy(&o.stderr).to_string();
        assert!(o.status.success(), "{err}");
        let s = serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
        (err, s)
    };
    let (err, s) = run(&["--estimate-error"]);
    let e = &s["error_estimate"];
    assert_eq!(e["pixels"], 12, "{s}");
    assert!(e["low_db"].as_f64().unwrap() > 20.0, "{s}");
    assert!(
        s["seconds"]["error_estimate"].as_f64().unwrap() > 0.0,
        "{s}"
    );
    assert!(err.contains("error estimate: PSNR"), "{err}");
    let (err, s) = run(&[]);
    assert!(
        s["error_estimate"].is_null() && s["seconds"]["error_estimate"].is_null(),
        "{s}"
    );
    assert!(!err.contains("error estimate"), "{err}");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_tetcast"))
        .arg("render")
        .arg(&mesh)
        .args(["--backend", "cpu", "--estimate-error"])
        .output()
        .expect("runs");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("--estimate-error applies"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
