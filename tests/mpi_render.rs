//! `mpiexec -n P tetcast render` (one part per rank, segments delivered to their pixels'
//! owners over MPI, composited there, gathered on rank 0) gives the one-process image:
//! max abs ≤ 1e-4 with termination off, for P = 2 and 4, every ownership, on the cube and
//! the non-convex forebody from the demo view, an axis view and an eye inside the mesh.
//! Runs with `LP_NUM_THREADS=1` (4 ranks on this 2-core machine). Only with the `mpi`
//! feature (CI enables it); MPICH's `mpiexec` must then be installed.
#![cfg(feature = "mpi")]

mod support;

use std::path::{Path, PathBuf};
use std::process::Command;

fn data(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("data")
        .join(name)
        .display()
        .to_string()
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("tetcast-mpi-render-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir.join(name)
}

/// Runs `tetcast render` (under `mpiexec -n ranks` when ranks > 1) and returns stderr.
fn render(ranks: u32, view: &[String], out: &Path, extra: &[&str]) -> String {
    let mut cmd = support::tetcast_on_ranks(ranks);
    cmd.arg("render")
        .args(view)
        .args([
            "--size",
            "48x48",
            "--termination",
            "1",
            "-o",
            out.to_str().unwrap(),
        ])
        .args(extra)
        .env("LP_NUM_THREADS", "1");
    let o = cmd
        .output()
        .expect("mpiexec must be installed (Debian: mpich)");
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(
        o.status.success(),
        "{ranks} ranks {view:?} {extra:?}: {err}"
    );
    err
}

fn max_abs(a: &Path, b: &Path) -> f32 {
    // The film module's comparison, the one every image check uses.
    tetcast::film::compare_files(a, b)
        .expect("comparable images")
        .max_abs as f32
}

fn camera_file(name: &str, json: &str) -> String {
    let path = scratch(name);
    std::fs::write(&path, json).unwrap();
    path.display().to_string()
}

fn views() -> Vec<(&'static str, Vec<String>)> {
    let axis = camera_file(
        "axis.json",
        r#"{"position": [-6, 0, 0], "focal_point": [0, 0, 0], "up": [0, 0, 1],
            "parallel": true, "parallel_scale": 1.2}"#,
    );
    let inside = camera_file(
        "inside.json",
        r#"{"position": [-2, -1.5, 1], "focal_point": [0.75, 0, 0], "up": [0, 0, 1],
            "view_angle": 60}"#,
    );
    let fb = |camera: String| {
        vec![
            data("forebody.vtu"),
            "--tf".into(),
            data("tf_fb.json"),
            "--camera".into(),
            camera,
        ]
    };
    vec![
        ("forebody demo", fb(data("cam_fb.json"))),
        ("forebody axis +x", fb(axis)),
        ("forebody eye inside", fb(inside)),
        (
            "cube demo",
            vec![
                data("cube.vtu"),
                "--tf".into(),
                data("tf_cube.json"),
                "--camera".into(),
                data("cam_cube.json"),
            ],
        ),
    ]
}

#[test]
fn mpi_ranks_give_the_one_process_image() {
    for (name, view) in views() {
        let single = scratch(&format!("{}-1.npy", name.replace(' ', "_")));
        render(1, &view, &single, &[]);
        for (ranks, ownership) in [
            (2, "interleaved"),
            (4, "interleaved"),
            (4, "strips"),
            (4, "tiles"),
        ] {
            if ownership != "interleaved" && name != "forebody demo" {
                continue;
            }
            let out = scratch(&format!(
                "{}-{ranks}-{ownership}.npy",
                name.replace(' ', "_")
            ));
            let stats = scratch("stats.json");
            render(
                ranks,
                &view,
                &out,
                &["--ownership", ownership, "--stats", stats.to_str().unwrap()],
            );
            let d = max_abs(&out, &single);
            let json: serde_json::Value =
                serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
            println!(
                "{name}: mpiexec -n {ranks} --ownership {ownership}: max abs {d:.2e}, \
                 imbalance (steps) {:.3}, segments sent {}",
                json["imbalance_steps"],
                json["ranks"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|r| r["segments_sent"].as_u64().unwrap())
                    .sum::<u64>()
            );
            assert!(
                d <= 1e-4,
                "{name} {ranks} ranks {ownership}: max abs {d:.2e}"
            );
            assert_eq!(json["partitions"].as_u64(), Some(ranks as u64));
            assert_eq!(json["ranks"].as_array().unwrap().len(), ranks as usize);
            assert_eq!(json["step_cap_hits"].as_u64(), Some(0));
            if ranks == 4 && name.starts_with("forebody") {
                // Counted by the owners: segments of 3+ ranks interleave in depth.
                let interleaved = json["interleaved_pixels"].as_u64().unwrap();
                assert!(interleaved > 0, "{name}: no interleaved pixel");
            }
        }
    }
}

/// A rank's failure on rank 0 (a missing mesh) stops every rank with the file's name.
#[test]
fn a_bad_mesh_under_mpi_fails_every_rank_with_its_name() {
    let o = Command::new("mpiexec")
        .args([
            "-n",
            "2",
            env!("CARGO_BIN_EXE_tetcast"),
            "render",
            "/nonexistent/mesh.vtu",
        ])
        .args(["-o", scratch("x.png").to_str().unwrap()])
        .env("LP_NUM_THREADS", "1")
        .output()
        .expect("mpiexec");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "{err}");
    assert!(err.contains("/nonexistent/mesh.vtu"), "{err}");
}

/// Segments sent band by band while casting goes on (`--send-chunks`) are the segments
/// sent all at once: the same image, bit for bit, and the same traffic. 7 bands do not
/// divide the pixels; 4096 make one band per pixel (more bands than pixels).
#[test]
fn segments_sent_while_casting_give_the_same_image_bit_for_bit() {
    let sent = |stats: &Path| -> (u64, u64, Vec<serde_json::Value>) {
        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(stats).unwrap()).unwrap();
        let ranks = json["ranks"].as_array().unwrap().clone();
        let sum = |k: &str| ranks.iter().map(|r| r[k].as_u64().unwrap()).sum::<u64>();
        let overlapped = ranks
            .iter()
            .map(|r| r["seconds"]["segment_deliver_overlapped"].clone())
            .collect();
        (sum("segments_sent"), sum("segments_received"), overlapped)
    };
    for (name, view) in views() {
        // The demo view, and the eye inside (its eye slots are streamed too).
        if !matches!(name, "forebody demo" | "forebody eye inside") {
            continue;
        }
        let tag = name.replace(' ', "_");
        let (once, once_stats) = (scratch(&format!("{tag}-once.npy")), scratch("once.json"));
        render(4, &view, &once, &["--stats", once_stats.to_str().unwrap()]);
        let (sent_once, received_once, overlapped) = sent(&once_stats);
        assert!(sent_once > 0, "{name}: no segment crossed ranks");
        assert_eq!(sent_once, received_once, "{name}: sent ≠ received");
        assert!(
            overlapped.iter().all(|o| o.is_null()),
            "{name}: {overlapped:?}"
        );
        for chunks in ["7", "4096"] {
            let out = scratch(&format!("{tag}-chunks{chunks}.npy"));
            let stats = scratch("chunks.json");
            render(
                4,
                &view,
                &out,
                &["--send-chunks", chunks, "--stats", stats.to_str().unwrap()],
            );
            assert_eq!(
                std::fs::read(&out).unwrap(),
                std::fs::read(&once).unwrap(),
                "{name}: --send-chunks {chunks} changed the image"
            );
            let (sent_chunked, received_chunked, overlapped) = sent(&stats);
            assert_eq!(
                (sent_chunked, received_chunked),
                (sent_once, received_once),
                "{name}: --send-chunks {chunks} moved other segments"
            );
            assert!(
                overlapped
                    .iter()
                    .all(|o| o.as_f64().is_some_and(|s| s >= 0.0)),
                "{name}: {overlapped:?}"
            );
        }
    }
}

/// `--estimate-error` under mpirun: rank 0 keeps the whole mesh and traces the sample in
/// it after the gather; the interval holds the gathered image's true PSNR, and
/// `--partitions pieces` (no rank holds the whole mesh) is refused.
#[test]
fn the_error_estimate_works_under_mpirun() {
    let view = vec![
        data("cube.vtu"),
        "--camera".into(),
        data("cam_cube.json"),
        "--tf".into(),
        data("tf_cube.json"),
    ];
    let (out, stats) = (scratch("estimate.exr"), scratch("estimate.json"));
    let reference = scratch("estimate-ref.exr");
    render(1, &view, &reference, &["--backend", "cpu"]);
    let err = render(
        2,
        &view,
        &out,
        &["--estimate-error", "-v", "--stats", stats.to_str().unwrap()],
    );
    assert!(err.contains("error estimate: PSNR"), "{err}");
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
    let e = &s["error_estimate"];
    assert_eq!(e["pixels"], 23, "1 % of 48²: {s}");
    let truth = tetcast::film::compare_files(&out, &reference)
        .unwrap()
        .psnr_db;
    let (low, high) = (e["low_db"].as_f64().unwrap(), e["high_db"].as_f64());
    assert!(
        low <= truth && high.is_none_or(|h| truth <= h),
        "true {truth} dB outside {e}"
    );
    let o = support::tetcast_on_ranks(2)
        .args([
            "render",
            &data("cube.vtu"),
            "--partitions",
            "pieces",
            "--estimate-error",
        ])
        .env("LP_NUM_THREADS", "1")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("--estimate-error"),
        "{err}"
    );
}

/// `--balance dynamic` under `mpiexec -n 4` (src/dist/balance.rs): each frame's bands
/// dealt from the all-reduced steps of the frame before (a pilot's for the first), parts
/// fetched from their home ranks; with `--mpi-steal` taken from rank 0's pool, stolen
/// when a rank runs out. The image is `--balance none`'s bit for bit and the
/// one-process image within 1e-4, on the demo view and with the eye inside, both ways;
/// the steal casts the deal's steps; the deal lowers the work-counter imbalance, and the
/// first frame's fetches are reported.
#[test]
fn dynamic_balancing_under_mpi_keeps_the_image() {
    for (name, view) in views() {
        if !matches!(name, "forebody demo" | "forebody eye inside") {
            continue;
        }
        let tag = name.replace(' ', "_");
        let one = scratch(&format!("{tag}-one.npy"));
        render(1, &view, &one, &[]);
        let (none, none_stats) = (scratch(&format!("{tag}-none.npy")), scratch("none.json"));
        render(
            4,
            &view,
            &none,
            &["--repeat", "2", "--stats", none_stats.to_str().unwrap()],
        );
        let json = |p: &Path| -> serde_json::Value {
            serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
        };
        let mut frame_steps = Vec::new();
        for steal in [false, true] {
            let mode = if steal { "steal" } else { "deal" };
            let (dynamic, stats) = (
                scratch(&format!("{tag}-{mode}.npy")),
                scratch(&format!("{mode}.json")),
            );
            let mut extra = vec![
                "--balance",
                "dynamic",
                "--repeat",
                "2",
                "--stats",
                stats.to_str().unwrap(),
            ];
            if steal {
                extra.push("--mpi-steal");
            }
            render(4, &view, &dynamic, &extra);
            assert_eq!(
                std::fs::read(&dynamic).unwrap(),
                std::fs::read(&none).unwrap(),
                "{name} {mode}: dynamic changed the image"
            );
            let d = max_abs(&dynamic, &one);
            assert!(
                d <= 1e-4,
                "{name} {mode}: max abs {d:.2e} against one process"
            );
            let (none_json, dyn_json) = (json(&none_stats), json(&stats));
            assert_eq!(dyn_json["balance"], "dynamic");
            let frames = dyn_json["frames"].as_array().unwrap();
            assert!(
                frames[0]["pilot_tet_steps"].as_f64().unwrap() > 0.0,
                "{frames:?}"
            );
            assert!(
                frames[0]["bytes_moved"].as_f64().unwrap() > 0.0,
                "{frames:?}"
            );
            let last = frames.last().unwrap();
            assert_eq!(last["pilot_tet_steps"], 0.0);
            // Every band cast once, whoever took it: the same steps as the deal alone.
            frame_steps.push(last["tet_steps_total"].as_f64().unwrap());
            let tasks = last["tasks"].as_f64().unwrap();
            if steal {
                assert!(
                    tasks > 4.0,
                    "{name}: the pool hands out pieces ({tasks} tasks)"
                );
            }
            let (i_none, i_dyn) = (
                none_json["imbalance_steps"].as_f64().unwrap(),
                dyn_json["imbalance_steps"].as_f64().unwrap(),
            );
            println!(
                "{name} {mode}: imbalance none {i_none:.3}, dynamic {i_dyn:.3}, max abs {d:.2e}, \
                 {tasks} tasks, {} stolen",
                last["tasks_stolen"]
            );
            if !steal {
                assert!(i_dyn < i_none, "{name}: none {i_none}, dynamic {i_dyn}");
            }
        }
        assert_eq!(
            frame_steps[0], frame_steps[1],
            "{name}: steps deal vs steal"
        );
    }
}

/// `--frames orbit:2,zoom:2` under `mpiexec -n 4` (the sequence's cameras on every rank,
/// the zoom's end found over every rank's part, the eye located each frame): per frame
/// the tet steps of `--partitions 4` in one process, and its last image bit for bit, for
/// one part per rank, the deal and the deal with `--mpi-steal`.
#[test]
fn a_frame_sequence_under_mpi_is_the_one_process_sequence() {
    let view = vec![
        data("forebody.vtu"),
        "--tf".into(),
        data("tf_fb.json"),
        "--camera".into(),
        data("cam_fb.json"),
    ];
    let json = |p: &Path| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
    };
    let steps = |v: &serde_json::Value| -> Vec<f64> {
        let frames = v["frames"].as_array().expect("frames");
        frames
            .iter()
            .map(|f| f["tet_steps_total"].as_f64().unwrap())
            .collect()
    };
    for (balance, steal) in [("none", false), ("dynamic", false), ("dynamic", true)] {
        let tag = format!("seq-{balance}-{steal}");
        let (one, one_stats) = (
            scratch(&format!("{tag}-one.npy")),
            scratch(&format!("{tag}-one.json")),
        );
        let frames = ["--frames", "orbit:2,zoom:2", "--balance", balance];
        let mut extra = vec!["--partitions", "4", "--stats", one_stats.to_str().unwrap()];
        extra.extend(frames);
        render(1, &view, &one, &extra);
        let (mpi, mpi_stats) = (
            scratch(&format!("{tag}-mpi.npy")),
            scratch(&format!("{tag}-mpi.json")),
        );
        let mut extra = vec!["--stats", mpi_stats.to_str().unwrap()];
        extra.extend(frames);
        if steal {
            extra.push("--mpi-steal");
        }
        render(4, &view, &mpi, &extra);
        assert_eq!(
            std::fs::read(&mpi).unwrap(),
            std::fs::read(&one).unwrap(),
            "{tag}: the last frame differs from one process"
        );
        let (a, b) = (json(&one_stats), json(&mpi_stats));
        assert_eq!(steps(&a).len(), 4, "{tag}");
        assert_eq!(steps(&a), steps(&b), "{tag}: tet steps per frame");
        assert_eq!(
            b["imbalance_steps"], b["summary"]["imbalance_steps"],
            "{tag}"
        );
        // Faces tested: each rank's distinct parts' exterior faces, counted alike both
        // ways; one part per rank tests the same faces as one process's 4 parts.
        let faces = |v: &serde_json::Value| -> Vec<f64> {
            let frames = v["frames"].as_array().expect("frames");
            frames
                .iter()
                .map(|f| f["faces_tested"].as_f64().expect("faces_tested"))
                .collect()
        };
        assert!(faces(&b).iter().all(|&f| f > 0.0), "{tag}: {:?}", faces(&b));
        if balance == "none" {
            assert_eq!(faces(&a), faces(&b), "{tag}: faces tested per frame");
        }
        println!(
            "{tag}: imbalance in one process {:.3}, under mpiexec {:.3}",
            a["imbalance_steps"].as_f64().unwrap(),
            b["imbalance_steps"].as_f64().unwrap()
        );
    }
}
