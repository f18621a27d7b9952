//! `tetcast bench balance`: a row per P and deal with P = 1 first (and, with MPI, the
//! same sequence under mpiexec, whose steps are one process's), the fit of k_o and k_l
//! between P and 2P, the table, and the two SVG plots (the paper's Figures 8 and 9).

mod support;

use serde_json::Value;

#[test]
fn bench_balance_writes_rows_fits_and_plots() {
    let dir = std::env::temp_dir().join(format!("tetcast-bench-balance-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let data = support::data_dir();
    let scene = format!(
        "{}:{}:{}",
        data.join("forebody.vtu").display(),
        data.join("cam_fb.json").display(),
        data.join("tf_fb.json").display()
    );
    let (json, plot) = (dir.join("rows.json"), dir.join("study"));
    let out = support::stdout_of_success(
        std::process::Command::new(env!("CARGO_BIN_EXE_tetcast"))
            .args(["bench", "balance", "--scene", &scene, "--ranks", "2"])
            .args([
                "--balances",
                "none,dynamic",
                "--size",
                "40",
                "--frames",
                "orbit:2,zoom:1",
            ])
            .arg("--json")
            .arg(&json)
            .arg("--plot")
            .arg(&plot),
    );
    assert!(out.contains("| forebody | 2 | dynamic |"), "{out}");
    assert!(out.contains("k_o"), "{out}");
    let all: Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let rows = all["rows"].as_array().unwrap();
    let key: Vec<(u64, &str)> = rows
        .iter()
        .map(|r| (r["ranks"].as_u64().unwrap(), r["balance"].as_str().unwrap()))
        .collect();
    let mut want = vec![(1, "none"), (2, "none"), (2, "dynamic")];
    if cfg!(feature = "mpi") {
        // `--mpi-ranks auto` takes P = 2 here: the sequence under mpiexec too.
        want.extend([
            (2, "none (mpirun)"),
            (2, "dynamic (mpirun)"),
            (2, "dynamic+steal (mpirun)"),
        ]);
    }
    assert_eq!(key, want);
    for r in rows {
        assert_eq!(
            r["frame_imbalance_steps"].as_array().unwrap().len(),
            3,
            "{r}"
        );
        // The same rays through the same tets, whatever the deal (dynamic's pilot aside).
        let steps = r["work_vs_p1"].as_f64().unwrap();
        assert!((steps - 1.0).abs() < 0.01, "{r}");
    }
    assert_eq!(rows[0]["imbalance_steps"], 0.0);
    let imbalance = |k: usize| rows[k]["imbalance_steps"].as_f64().unwrap();
    assert!(
        imbalance(2) < imbalance(1),
        "dynamic {} ≥ none {}",
        imbalance(2),
        imbalance(1)
    );
    let fits = all["fits"].as_array().unwrap();
    assert!(
        fits.iter()
            .any(|f| f["balance"] == "none" && f["from_ranks"] == 1),
        "{fits:?}"
    );
    for suffix in ["imbalance", "deals"] {
        let svg = std::fs::read_to_string(dir.join(format!("study-{suffix}.svg"))).unwrap();
        assert!(svg.contains("<svg") && svg.contains("dynamic"), "{suffix}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
