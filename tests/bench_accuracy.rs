//! `tetcast bench accuracy`: rows for every integrator and knob with their error against
//! the reference, VTK's points joined from a peers summary, and the log-log SVG.

mod support;

use serde_json::Value;

#[test]
fn bench_accuracy_writes_the_frontier_with_peers_and_a_plot() {
    let dir = std::env::temp_dir().join(format!("tetcast-accuracy-{}", std::process::id()));
    let peers = dir.join("peers").join("cube-24x24");
    std::fs::create_dir_all(&peers).unwrap();
    // A peers summary as benches/peers/run.sh writes it (only the keys read).
    std::fs::write(
        peers.join("summary.json"),
        r#"{"vtk": [{"mapper": "raycast", "integrator": "linear", "median_s": 0.5,
            "compare": {"rmse": 1e-3, "max_abs": 1e-2, "psnr_db": 60.0}}]}"#,
    )
    .unwrap();
    let scene = support::cube_scene();
    let (json, plot) = (dir.join("rows.json"), dir.join("frontier.svg"));
    let out = support::stdout_of_success(
        std::process::Command::new(env!("CARGO_BIN_EXE_tetcast"))
            .args([
                "bench", "accuracy", "--scene", &scene, "--sizes", "24", "--frames", "1",
            ])
            .args([
                "--dt-scales",
                "1,4",
                "--adaptive-scales",
                "1",
                "--image-sample-distances",
                "2",
            ])
            .args(["--table-sizes", "16,64", "--peers"])
            .arg(dir.join("peers"))
            .arg("--json")
            .arg(&json)
            .arg("--plot")
            .arg(&plot),
    );
    assert!(
        out.contains("ms/frame") && out.contains("tetcast exact"),
        "{out}"
    );
    let rows: Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let rows = rows.as_array().unwrap();
    let methods: Vec<&str> = rows.iter().map(|r| r["method"].as_str().unwrap()).collect();
    assert_eq!(
        methods,
        [
            "tetcast exact",
            "tetcast exact, a ray per K² pixels",
            "tetcast fixed",
            "tetcast fixed",
            "tetcast adaptive",
            "tetcast preintegrated",
            "tetcast preintegrated",
            "VTK raycast (linear)"
        ],
        "{rows:?}"
    );
    assert!(rows[0]["psnr_db"].as_f64().unwrap() > 100.0, "{rows:?}");
    assert!(
        rows[0]["knob"].is_null() && rows[3]["knob"] == 4.0,
        "{rows:?}"
    );
    // The fixed lattice and the adaptive steps are coarser than the exact segments.
    assert!(
        rows[2]["rmse"].as_f64() > rows[0]["rmse"].as_f64()
            && rows[4]["rmse"].as_f64() > rows[0]["rmse"].as_f64(),
        "{rows:?}"
    );
    // The table converges with its size.
    assert!(
        rows[6]["rmse"].as_f64() < rows[5]["rmse"].as_f64() && rows[6]["knob"] == 64.0,
        "{rows:?}"
    );
    assert_eq!(rows[7]["ms_per_frame"], 500.0);
    // Interpolated between a quarter of the rays: coarser than a ray per pixel.
    assert!(
        rows[1]["rmse"].as_f64() > rows[0]["rmse"].as_f64() && rows[1]["knob"] == 2.0,
        "{rows:?}"
    );
    assert!(rows
        .iter()
        .all(|r| r["ms_per_frame"].as_f64().unwrap() > 0.0));
    let svg = std::fs::read_to_string(&plot).unwrap();
    assert!(
        svg.starts_with("<svg") && svg.contains("time against error"),
        "{svg:.200}"
    );
    assert!(
        svg.contains("tetcast fixed")
            && svg.contains("tetcast adaptive")
            && svg.contains("VTK raycast"),
        "legend"
    );
    // A plot that is not SVG is refused before any work.
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_tetcast"))
        .args(["bench", "accuracy", "--plot", "x.png"])
        .output()
        .expect("runs");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("x.png") && err.contains(".svg"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
