//! `render --target-psnr`: on every shared view the frame it renders meets the target
//! against the f64 reference, the stats name the choice and carry the estimate it was
//! checked with, and the flag is refused where it cannot work.

mod support;

use serde_json::Value;
use tetcast::film::{compare, read_image};

use support::{data_dir, load_shared, reference, tetcast};

const SIZE: u32 = 128;

#[test]
fn target_60_db_is_met_on_every_shared_view() {
    let dir = std::env::temp_dir().join(format!("tetcast-target-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (mesh, camera, tf) in [
        ("cube.vtu", "cam_cube.json", "tf_cube.json"),
        ("forebody.vtu", "cam_fb.json", "tf_fb.json"),
    ] {
        let (image_path, stats_path) = (
            dir.join(format!("{mesh}.exr")),
            dir.join(format!("{mesh}.json")),
        );
        let d = data_dir();
        let size = format!("{SIZE}x{SIZE}");
        let (ok, _, err) = tetcast(&[
            "render",
            d.join(mesh).to_str().unwrap(),
            "--camera",
            d.join(camera).to_str().unwrap(),
            "--tf",
            d.join(tf).to_str().unwrap(),
            "--size",
            &size,
            "--target-psnr",
            "60",
            "-o",
            image_path.to_str().unwrap(),
            "--stats",
            stats_path.to_str().unwrap(),
        ]);
        assert!(ok, "{mesh}: {err}");
        let s = load_shared(mesh, camera, tf);
        let (image, _) = read_image(&image_path).unwrap();
        let truth = compare(&image, &reference(&s, &s.camera, SIZE)).unwrap();
        let stats: Value =
            serde_json::from_str(&std::fs::read_to_string(&stats_path).unwrap()).unwrap();
        let choice = &stats["integrator_choice"];
        eprintln!(
            "{mesh}: {truth}; choice {choice}; estimate {}",
            stats["error_estimate"]
        );
        assert!(truth.psnr_db >= 60.0, "{mesh}: {truth}");
        assert!(choice["predicted_db"].as_f64().unwrap() >= 62.0, "{choice}");
        assert_eq!(choice["target_db"], 60.0);
        assert_eq!(choice["pilots"], 17);
        let name = choice["integrator"].as_str().unwrap();
        assert!(
            stats["integrator"].as_str().unwrap().starts_with(name),
            "{stats}"
        );
        assert!(
            stats["error_estimate"]["low_db"].as_f64().unwrap() > 60.0,
            "{stats}"
        );
        assert!(stats["seconds"]["integrator_choice"].as_f64().unwrap() > 0.0);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bench_figures_spare_the_pilots_of_hopeless_candidates() {
    let dir = std::env::temp_dir().join(format!("tetcast-figures-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // As `bench accuracy --json` writes them: the fixed lattice far short on this mesh
    // (any folder), adaptive close enough, and another mesh's rows ignored.
    let rows: Vec<Value> = [4.0, 2.0, 1.0, 0.5, 0.25, 0.1]
        .iter()
        .map(|k| {
            serde_json::json!({"mesh": "elsewhere/cube.vtu", "size": 512,
            "method": "tetcast fixed", "knob": k, "psnr_db": 30.0})
        })
        .chain([
            serde_json::json!({"mesh": "data/cube.vtu", "size": 512,
                "method": "tetcast adaptive", "knob": 1.0, "psnr_db": 55.0}),
            serde_json::json!({"mesh": "data/forebody.vtu", "size": 512,
                "method": "tetcast preintegrated", "knob": 32.0, "psnr_db": 10.0}),
            serde_json::json!({"mesh": "data/cube.vtu", "size": 512,
                "method": "VTK raycast (linear)", "knob": null, "psnr_db": 10.0}),
        ])
        .collect();
    let figures = dir.join("figures.json");
    std::fs::write(&figures, serde_json::to_string(&rows).unwrap()).unwrap();
    let stats = dir.join("stats.json");
    let d = data_dir();
    let (ok, _, err) = tetcast(&[
        "render",
        d.join("cube.vtu").to_str().unwrap(),
        "--camera",
        d.join("cam_cube.json").to_str().unwrap(),
        "--tf",
        d.join("tf_cube.json").to_str().unwrap(),
        "--size",
        "48x48",
        "--target-psnr",
        "60",
        "--accuracy-figures",
        figures.to_str().unwrap(),
        "-o",
        dir.join("x.png").to_str().unwrap(),
        "--stats",
        stats.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let stats: Value = serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
    // 17 candidates less the six fixed ones.
    assert_eq!(stats["integrator_choice"]["pilots"], 11, "{stats}");
    let (ok, _, err) = tetcast(&[
        "render",
        d.join("cube.vtu").to_str().unwrap(),
        "--accuracy-figures",
        "f.json",
    ]);
    assert!(!ok && err.contains("applies to --target-psnr"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn target_psnr_is_refused_where_it_cannot_work() {
    let m = data_dir().join("cube.vtu");
    let m = m.to_str().unwrap();
    for (extra, want) in [
        (&["--integrator", "fixed"][..], "drop --integrator"),
        (&["--dt-scale", "2"][..], "drop --integrator"),
        (&["--backend", "cpu"][..], "--backend gpu"),
        (&["--partitions", "2"][..], "drop --partitions"),
    ] {
        let mut args = vec!["render", m, "--target-psnr", "60"];
        args.extend_from_slice(extra);
        let (ok, _, err) = tetcast(&args);
        assert!(!ok && err.contains(want), "{extra:?}: {err}");
    }
    let (ok, _, err) = tetcast(&["render", m, "--target-psnr=-3"]);
    assert!(!ok && err.contains("positive"), "{err}");
}
