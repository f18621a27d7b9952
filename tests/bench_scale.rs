//! `tetcast bench scale` on a small scene: the model's validation (simulated against
//! measured imbalance and steps, in one process and, where MPICH is installed, under
//! mpiexec -n 2), a prediction per deal and P with the speed-up against one rank, the
//! refined mesh, the table, the JSON and the two SVG plots.

mod support;

use serde_json::Value;

#[test]
fn bench_scale_validates_and_predicts() {
    let dir = std::env::temp_dir().join(format!("tetcast-bench-scale-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (json, plot) = (dir.join("scale.json"), dir.join("scale"));
    let out = support::stdout_of_success(
        std::process::Command::new(env!("CARGO_BIN_EXE_tetcast"))
            .args([
                "bench",
                "scale",
                "--scene",
                &support::cube_scene(),
                "--refine",
            ])
            .args(["--size", "32", "--frames", "orbit:2,zoom:1"])
            .args([
                "--ranks",
                "1,2,4,64",
                "--deals",
                "none,static:2,dynamic,dynamic-dealt",
            ])
            .args([
                "--calibrate-ranks",
                "2",
                "--calibrate-deals",
                "none,dynamic",
            ])
            .args(["--mpi-ranks", "2", "--mpi-frames", "0,2"])
            .arg("--json")
            .arg(&json)
            .arg("--plot")
            .arg(&plot),
    );
    assert!(out.contains("cpu: "), "{out}");
    assert!(out.contains("in-process validation"), "{out}");
    let all: Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    // The trace reproduces the GPU's counters: the same steps, the same imbalance.
    let checks = all["in_process_checks"].as_array().unwrap();
    assert_eq!(checks.len(), 3, "P = 1 none, P = 2 none and dynamic");
    for c in checks {
        let f = |k: &str| c[k].as_f64().unwrap();
        assert!(
            (f("simulated_steps") / f("measured_steps") - 1.0).abs() < 1e-3,
            "{c}"
        );
        assert!(
            (f("simulated_imbalance") - f("measured_imbalance")).abs() <= 0.02,
            "{c}"
        );
        assert!(f("predicted_cast_seconds") > 0.0, "{c}");
    }
    let mpi = all["mpi_checks"].as_array().unwrap();
    // CI builds with MPI and installs MPICH: the runs must be there.
    if cfg!(feature = "mpi") {
        assert_eq!(mpi.len(), 2, "frames 0 and 2 under mpiexec -n 2");
        for c in mpi {
            let f = |k: &str| c[k].as_f64().unwrap();
            assert!(
                (f("simulated_imbalance") - f("measured_imbalance")).abs() <= 0.02,
                "{c}"
            );
            assert!(
                f("predicted_seconds") > 0.0 && f("measured_seconds") > 0.0,
                "{c}"
            );
        }
        let nets = all["networks"].as_array().unwrap();
        assert_eq!(nets.len(), 3, "two cited and one measured here");
        assert!(nets[2]["alpha"].as_f64().unwrap() > 0.0);
        assert!(nets[2]["beta"].as_f64().unwrap() > 0.0);
        // lavapipe's speed-up on this node's threads, which the shared-node model uses.
        let node = &all["shared_node"];
        assert!(node["cores"].as_u64().unwrap() >= 1, "{node}");
        assert!(node["thread_speedup"].as_f64().unwrap() > 0.0, "{node}");
    }
    let predictions = all["predictions"].as_array().unwrap();
    for mesh in ["cube", "cube ×8"] {
        for deal in ["none", "static:2", "dynamic", "dynamic-dealt"] {
            let rows: Vec<&Value> = predictions
                .iter()
                .filter(|p| {
                    p["mesh"] == mesh && p["deal"] == deal && p["network"] == "EDR InfiniBand"
                })
                .collect();
            let ranks: Vec<u64> = rows.iter().map(|p| p["ranks"].as_u64().unwrap()).collect();
            assert_eq!(ranks, [1, 2, 4, 64], "{mesh} {deal}");
            for p in &rows {
                let t = &p["time"];
                let sum: f64 = ["pilot", "fetch", "cast", "exchange", "composite"]
                    .iter()
                    .map(|k| t[k].as_f64().unwrap())
                    .sum();
                assert!((sum - t["total"].as_f64().unwrap()).abs() < 1e-9, "{p}");
                assert_eq!(p["frame_imbalance_steps"].as_array().unwrap().len(), 3);
            }
        }
        let one = predictions
            .iter()
            .find(|p| p["mesh"] == mesh && p["deal"] == "none" && p["ranks"] == 1)
            .unwrap();
        assert_eq!(one["speedup"].as_f64().unwrap(), 1.0);
        assert_eq!(one["imbalance_steps"].as_f64().unwrap(), 0.0);
    }
    // The refined mesh: twice the resolution, about twice the steps per ray.
    let steps = |mesh: &str| {
        predictions
            .iter()
            .find(|p| p["mesh"] == mesh && p["deal"] == "none" && p["ranks"] == 1)
            .unwrap()["tet_steps_total"]
            .as_f64()
            .unwrap()
    };
    let ratio = steps("cube ×8") / steps("cube");
    assert!(
        (1.5..2.5).contains(&ratio),
        "refined / original steps {ratio}"
    );
    for suffix in ["speedup", "imbalance"] {
        let svg = std::fs::read_to_string(dir.join(format!("scale-{suffix}.svg"))).unwrap();
        assert!(svg.contains("<svg") && svg.contains("dynamic"), "{suffix}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
