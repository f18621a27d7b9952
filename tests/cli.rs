//! The `tetcast` binary end to end: `generate` then `info --json`, errors on bad input,
//! and `info` on every shipped mesh and its twins in the other formats against the counts
//! its generator recorded.

#[allow(dead_code)]
#[path = "data/twins.rs"]
mod twins;

mod support;

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;
use support::tetcast;

fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("cli");
    std::fs::create_dir_all(&dir).expect("scratch folder");
    dir.join(name)
}

/// `tetcast generate KIND --cells CELLS` into the scratch folder as NAME.
fn generated(kind: &str, cells: &str, name: &str) -> PathBuf {
    let path = scratch(name);
    let (ok, _, err) = tetcast(&[
        "generate",
        kind,
        "--cells",
        cells,
        "-o",
        path.to_str().unwrap(),
    ]);
    assert!(ok, "generate {kind}: {err}");
    path
}

fn info_json(path: &Path) -> Value {
    let (ok, out, err) = tetcast(&["info", "--json", path.to_str().expect("utf-8 path")]);
    assert!(ok, "info {} failed: {err}", path.display());
    serde_json::from_str(&out).expect("info --json prints JSON")
}

#[test]
fn generated_meshes_report_their_counts_and_boundary_shape() {
    // (kind, cells, expected tets, boundary Euler characteristic)
    let cases = [
        ("kuhn", "4,3,2", 6 * 24, 2),
        ("cavity", "3", 6 * 26, 4),
        ("tunnel", "3", 6 * 24, 0),
        ("hexgrid", "3,2,2", 6 * 12, 2),
    ];
    for (kind, cells, tets, euler) in cases {
        let path = generated(kind, cells, &format!("{kind}.vtu"));
        let info = info_json(&path);
        assert_eq!(info["tets"], tets, "{kind}");
        assert_eq!(
            info["topology"]["boundary_euler_characteristic"], euler,
            "{kind}"
        );
        assert_eq!(info["topology"]["non_manifold_faces"], 0, "{kind}");
        assert_eq!(info["report"]["inverted_reoriented"], 0, "{kind}");
        assert_eq!(info["default_field"], "radial", "{kind}");
        let volume = info["total_volume"].as_f64().unwrap();
        let removed = match kind {
            "cavity" => 1.0 / 27.0,
            "tunnel" => 1.0 / 9.0,
            _ => 0.0,
        };
        assert!(
            (volume - (1.0 - removed)).abs() < 1e-12,
            "{kind}: volume {volume}"
        );
    }
    let hex = info_json(&scratch("hexgrid.vtu"));
    assert_eq!(hex["cell_types"]["hexahedron"]["cells"], 12);
    assert_eq!(hex["cell_types"]["hexahedron"]["action"], "split");
}

#[test]
fn text_report_names_fields_and_checks() {
    let path = generated("kuhn", "2", "kuhn-text.vtu");
    let (ok, out, err) = tetcast(&["info", path.to_str().unwrap()]);
    assert!(ok, "{err}");
    for needle in [
        "tets        48",
        "radial",
        "linear",
        "(default)",
        "GPU memory",
        "non-manifold faces",
    ] {
        assert!(out.contains(needle), "missing {needle:?} in:\n{out}");
    }
}

#[test]
fn bad_input_fails_with_the_file_name_and_no_panic() {
    let missing = scratch("does-not-exist.vtu");
    let (ok, _, err) = tetcast(&["info", missing.to_str().unwrap()]);
    assert!(!ok);
    assert!(err.contains("does-not-exist.vtu"), "{err}");
    let unknown = scratch("mesh.stl");
    std::fs::write(&unknown, "solid x\nendsolid x\n").unwrap();
    let (ok, _, err) = tetcast(&["info", unknown.to_str().unwrap()]);
    assert!(!ok);
    assert!(
        err.contains("mesh.stl") && err.contains("unknown mesh format"),
        "{err}"
    );
    let garbage = scratch("garbage.vtk");
    std::fs::write(&garbage, "this is not a VTK file\n").unwrap();
    let (ok, _, err) = tetcast(&["info", garbage.to_str().unwrap()]);
    assert!(!ok);
    assert!(
        err.contains("garbage.vtk") && !err.contains("panicked"),
        "{err}"
    );
}

/// Every shipped mesh (data/*.vtu) and every twin of it (written by tests/data/twins.rs)
/// must report the counts, bounds, scalar range and volume its generator recorded in
/// data/NAME.json: bounds and range as float32, as the shipped files store them.
#[test]
fn shipped_meshes_and_twins_match_their_recorded_facts() {
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("data");
    let dir = twins::scratch_dir("cli");
    for (name, euler) in [("cube", 2), ("forebody", 4)] {
        let (mesh, facts) = twins::shipped(name);
        let scalar = mesh
            .field(twins::scalar_name(&facts))
            .expect("the recorded scalar");
        let mut files = vec![data.join(format!("{name}.vtu"))];
        files.push(dir.join(format!("{name}.bin.vtk")));
        twins::write_vtk_binary(files.last().unwrap(), &mesh, name);
        files.push(dir.join(format!("{name}.msh")));
        twins::write_msh(files.last().unwrap(), &mesh);
        if name == "cube" {
            files.push(dir.join(format!("{name}.off")));
            twins::write_off(files.last().unwrap(), &mesh, scalar);
        }
        for file in &files {
            let what = file.display();
            let info = info_json(file);
            assert_eq!(info["tets"], facts["tets"], "{what}");
            assert_eq!(info["points"], facts["points"], "{what}");
            assert_eq!(
                info["report"]["inverted_reoriented"], facts["tets_flipped_to_positive"],
                "{what}"
            );
            assert_eq!(
                info["topology"]["boundary_euler_characteristic"], euler,
                "{what}"
            );
            assert_eq!(info["topology"]["non_manifold_faces"], 0, "{what}");
            let number = |v: &Value| v.as_f64().unwrap_or_else(|| panic!("{what}: {v}"));
            for axis in 0..3 {
                for end in 0..2 {
                    assert_eq!(
                        number(&info["bounds"][end][axis]),
                        twins::to_f32(twins::fact_at(&facts, "bounds", 2 * axis + end)),
                        "{what}: axis {axis}"
                    );
                }
            }
            let field = &info["fields"][0];
            for (key, end) in [("min", 0), ("max", 1)] {
                assert_eq!(
                    number(&field[key]),
                    twins::to_f32(twins::fact_at(&facts, "scalar_range", end)),
                    "{what}: field {key}"
                );
            }
            let volume = number(&info["total_volume"]);
            let expected = twins::fact(&facts, "total_volume");
            assert!(
                (volume - expected).abs() < 1e-6 * expected,
                "{what}: volume {volume} vs {expected}"
            );
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn render_writes_png_exr_and_stats_that_reproduce_the_frame() {
    let mesh = generated("kuhn", "4", "render-kuhn.vtu");
    let png = scratch("render.png");
    let exr = scratch("render.exr");
    let stats = scratch("render-stats.json");
    let common = [
        "render",
        mesh.to_str().unwrap(),
        "--preset",
        "viridis",
        "--orbit",
        "40,25",
        "--size",
        "48x32",
        "--backend",
        "cpu",
    ];
    let (ok, out, err) = tetcast(&[&common[..], &["-o", png.to_str().unwrap()]].concat());
    assert!(ok, "{err}");
    assert!(out.contains("frame"), "render prints its time: {out}");
    let (image, meta) = tetcast::film::read_png(&png).expect("PNG written");
    assert_eq!((image.width, image.height), (48, 32));
    for key in [
        "tetcast.version",
        "tetcast.camera",
        "tetcast.tf",
        "tetcast.integrator",
    ] {
        assert!(meta.iter().any(|(k, _)| k == key), "PNG lacks {key}");
    }
    assert!(
        image.rgba.iter().any(|p| p[0] + p[1] + p[2] > 0.0),
        "something is visible"
    );

    let args = [
        &common[..],
        &[
            "-o",
            exr.to_str().unwrap(),
            "--repeat",
            "2",
            "--stats",
            stats.to_str().unwrap(),
        ],
    ]
    .concat();
    let (ok, _, err) = tetcast(&args);
    assert!(ok, "{err}");
    let s: Value = serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
    assert_eq!(s["backend"], "cpu");
    assert_eq!(s["pixels"], 48 * 32);
    assert_eq!(s["repeat"], 2);
    assert_eq!(s["step_cap_hits"], 0);
    assert!(s["adapter"].is_null() && s["seconds"]["upload"].is_null());
    assert!(s["seconds"]["frame"].as_f64().unwrap() > 0.0);
    assert!(s["rays"].as_u64().unwrap() > 0 && s["entries"].as_u64() >= s["rays"].as_u64());

    // The same frame again, from the EXR's own metadata camera: identical pixels.
    let (_, meta) = tetcast::film::read_exr(&exr).unwrap();
    let camera_json = &meta.iter().find(|(k, _)| k == "tetcast.camera").unwrap().1;
    let camera = scratch("render-camera.json");
    std::fs::write(&camera, camera_json).unwrap();
    let again = scratch("render-again.exr");
    let (ok, _, err) = tetcast(&[
        "render",
        mesh.to_str().unwrap(),
        "--preset",
        "viridis",
        "--camera",
        camera.to_str().unwrap(),
        "--backend",
        "cpu",
        "--size",
        "48x32",
        "-o",
        again.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let (ok, out, err) = tetcast(&[
        "compare",
        "--json",
        exr.to_str().unwrap(),
        again.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let diff: Value = serde_json::from_str(&out).unwrap();
    assert_eq!(diff["max_abs"], 0.0, "{out}");
}

#[test]
fn render_refuses_bad_arguments_with_clear_errors() {
    let mesh = generated("kuhn", "2", "render-bad.vtu");
    let m = mesh.to_str().unwrap();
    let (ok, _, err) = tetcast(&[
        "render",
        m,
        "--field",
        "nope",
        "-o",
        scratch("x.png").to_str().unwrap(),
    ]);
    assert!(
        !ok && err.contains("no field \"nope\"") && err.contains("radial"),
        "{err}"
    );
    let camera = scratch("bad-camera.json");
    std::fs::write(
        &camera,
        r#"{"position": [0, 0, 5], "focal_point": [0, 0, 0]}"#,
    )
    .unwrap();
    let (ok, _, err) = tetcast(&["render", m, "--camera", camera.to_str().unwrap()]);
    assert!(
        !ok && err.contains("bad-camera.json") && err.contains("up"),
        "{err}"
    );
    let tf = scratch("bad-tf.json");
    std::fs::write(
        &tf,
        r#"{"color": [[0, 1, 1, 1]], "opacity": [[0.5, 1], [0.2, 1]]}"#,
    )
    .unwrap();
    let (ok, _, err) = tetcast(&["render", m, "--tf", tf.to_str().unwrap()]);
    assert!(
        !ok && err.contains("bad-tf.json") && err.contains("opacity"),
        "{err}"
    );
    let (ok, _, err) = tetcast(&["render", m, "-o", scratch("x.bmp").to_str().unwrap()]);
    assert!(!ok && err.contains("unknown image format"), "{err}");
    let (ok, _, err) = tetcast(&["render", m, "--size", "0x10"]);
    assert!(!ok && err.contains("size"), "{err}");
    let (ok, _, err) = tetcast(&["render", m, "--backend", "cpu", "--no-cull"]);
    assert!(!ok && err.contains("--backend gpu"), "{err}");
    let (ok, _, err) = tetcast(&["render", m, "--backend", "cpu", "--mesh-fetch", "texture"]);
    assert!(
        !ok && err.contains("--mesh-fetch applies to --backend gpu"),
        "{err}"
    );
    let (ok, _, err) = tetcast(&["render", m, "--dt-scale", "2"]);
    assert!(
        !ok && err.contains("--dt-scale applies to --integrator fixed and adaptive"),
        "{err}"
    );
    let (ok, _, err) = tetcast(&["render", m, "--integrator", "adaptive", "--dt-scale=0"]);
    assert!(!ok && err.contains("must be positive"), "{err}");
    let (ok, _, err) = tetcast(&["render", m, "--table-size", "64"]);
    assert!(
        !ok && err.contains("--table-size applies to --integrator preintegrated, not exact"),
        "{err}"
    );
    let (ok, _, err) = tetcast(&[
        "render",
        m,
        "--integrator",
        "preintegrated",
        "--dt-scale",
        "2",
    ]);
    assert!(
        !ok && err
            .contains("--dt-scale applies to --integrator fixed and adaptive, not preintegrated"),
        "{err}"
    );
    let (ok, _, err) = tetcast(&[
        "render",
        m,
        "--integrator",
        "preintegrated",
        "--table-size",
        "20",
    ]);
    assert!(!ok && err.contains("multiple of 16"), "{err}");
    let (ok, _, err) = tetcast(&[
        "render",
        m,
        "--size",
        "33x32",
        "--image-sample-distance",
        "2",
    ]);
    assert!(!ok && err.contains("divisible by 2"), "{err}");
    let (ok, _, err) = tetcast(&["render", m, "--send-chunks", "0"]);
    assert!(!ok && err.contains("--send-chunks"), "{err}");
    let (ok, _, err) = tetcast(&["render", m, "--send-chunks", "8"]);
    assert!(!ok && err.contains("applies under mpirun"), "{err}");
    let (ok, _, err) = tetcast(&["render", m, "--preset", "no-such-preset"]);
    assert!(
        !ok && err.contains("cool-warm"),
        "unknown preset lists the known ones: {err}"
    );
}

#[test]
fn image_sample_distance_casts_a_ray_per_block_and_interpolates_the_rest() {
    let mesh = generated("kuhn", "4", "render-isd.vtu");
    let m = mesh.to_str().unwrap();
    let render = |k: &str| {
        let (exr, stats) = (
            scratch(&format!("isd-{k}.exr")),
            scratch(&format!("isd-{k}.json")),
        );
        let (ok, _, err) = tetcast(&[
            "render",
            m,
            "--size",
            "64x48",
            "--image-sample-distance",
            k,
            "-o",
            exr.to_str().unwrap(),
            "--stats",
            stats.to_str().unwrap(),
        ]);
        assert!(ok, "{err}");
        let stats: Value = serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
        (tetcast::film::read_exr(&exr).unwrap().0, stats)
    };
    let (full, full_stats) = render("1");
    let (coarse, stats) = render("2");
    assert_eq!((coarse.width, coarse.height), (64, 48));
    assert_eq!(
        (
            stats["image_sample_distance"].as_u64(),
            stats["pixels"].as_u64()
        ),
        (Some(2), Some(64 * 48))
    );
    assert!(
        stats["seconds"]["upsample"].as_f64().unwrap() > 0.0,
        "{stats}"
    );
    // A ray per 2 × 2 pixels: a quarter of the rays.
    let (rays, full_rays) = (
        stats["rays"].as_u64().unwrap(),
        full_stats["rays"].as_u64().unwrap(),
    );
    assert!(
        4 * rays <= full_rays + 64 && 4 * rays + 200 >= full_rays,
        "{rays} vs {full_rays}"
    );
    let diff = tetcast::film::compare(&coarse, &full).unwrap();
    assert!(diff.psnr_db > 30.0 && diff.psnr_db < 100.0, "{diff}");
}

#[test]
fn presets_lists_the_default() {
    let (ok, out, err) = tetcast(&["presets"]);
    assert!(ok, "{err}");
    assert!(
        out.lines()
            .any(|l| l.starts_with("cool-warm") && l.contains("(default)")),
        "{out}"
    );
}

#[test]
fn gpu_is_the_default_backend_with_termination_on() {
    let mesh = generated("cavity", "3", "default-backend.vtu");
    let stats = scratch("default-backend.json");
    let out = scratch("default-backend.exr");
    let (ok, _, err) = tetcast(&[
        "render",
        mesh.to_str().unwrap(),
        "--size",
        "24x16",
        "-o",
        out.to_str().unwrap(),
        "--stats",
        stats.to_str().unwrap(),
        "-v",
    ]);
    assert!(ok, "{err}");
    let s: Value = serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
    assert_eq!(s["backend"], "gpu");
    // -v names the adapter and the frame's counts, the stats' own.
    let name = s["adapter"]["name"].as_str().unwrap_or_default();
    assert!(err.contains(&format!("adapter: {name}")), "{err}");
    let counts = format!(
        "frame: 384 pixels, {} rays, {} entries, {} tet steps, 0 step-cap hits",
        s["rays"], s["entries"], s["tet_steps"]
    );
    assert!(err.contains(&counts), "{err}\nwanted {counts}");
    assert_eq!(s["entry_tiles"], 1, "{s}");
    // Texel fetches on lavapipe (src/gpu/mesh_textures.rs), buffer loads elsewhere.
    let lavapipe = name.contains("llvmpipe");
    let fetch = if lavapipe { "texture" } else { "buffer" };
    assert_eq!(s["mesh_fetch"], fetch, "{s}");
    // The GPU holds the threshold in f32.
    assert!(
        (s["termination"].as_f64().unwrap() - 0.999).abs() < 1e-6,
        "{s}"
    );
    assert!(s["adapter"]["name"].is_string(), "{s}");
}

#[test]
fn a_non_finite_field_is_reported_and_refused_by_both_backends() {
    use tetcast::mesh::generate::{generate, GridParams, MeshKind};
    use tetcast::mesh::vtu_writer::write_tet_mesh_vtu;
    let mut mesh = generate(&GridParams::new(MeshKind::Kuhn, [3, 3, 3])).expect("grid");
    mesh.fields[0].values[17] = f64::NAN;
    mesh.fields[0].values[20] = f64::INFINITY;
    let path = scratch("nan-field.vtu");
    write_tet_mesh_vtu(&path, &mesh).expect("write");
    let name = mesh.fields[0].name.clone();
    let info = info_json(&path);
    let field = info["fields"]
        .as_array()
        .unwrap()
        .iter()
        .find(|f| f["name"] == name.as_str())
        .expect("the field is listed");
    assert_eq!(field["non_finite"], 2, "{field}");
    for backend in ["gpu", "cpu"] {
        let out = scratch(&format!("nan-field-{backend}.png"));
        let (ok, _, err) = tetcast(&[
            "render",
            path.to_str().unwrap(),
            "--field",
            &name,
            "--backend",
            backend,
            "--size",
            "16x16",
            "-o",
            out.to_str().unwrap(),
        ]);
        assert!(!ok, "{backend}: rendered a NaN field");
        assert!(
            err.contains("nan-field.vtu")
                && err.contains(&format!("\"{name}\""))
                && err.contains("2 non-finite value(s) (the first at point 17: NaN)"),
            "{backend}: {err}"
        );
        assert!(!err.contains("panicked"), "{err}");
    }
}

/// Started by an MPI launcher as one of several ranks, a `tetcast` without MPI refuses
/// before it reads or writes anything, and names `--partitions P` (src/cli/render_mpi.rs;
/// `TETCAST_REFUSE_MPI` makes this MPI build take that path; PMI_SIZE is what MPICH's
/// launcher sets, OMPI_COMM_WORLD_SIZE Open MPI's).
#[test]
fn a_tetcast_without_mpi_under_a_launcher_refuses_and_writes_nothing() {
    let mesh = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/cube.vtu");
    for (var, ranks) in [("PMI_SIZE", "3"), ("OMPI_COMM_WORLD_SIZE", "2")] {
        let out_path = scratch(&format!("refused-{var}.png"));
        let _ = std::fs::remove_file(&out_path);
        let out = Command::new(env!("CARGO_BIN_EXE_tetcast"))
            .args(["render", mesh.to_str().unwrap(), "--size", "16x16", "-o"])
            .arg(&out_path)
            .env("TETCAST_REFUSE_MPI", "1")
            .env(var, ranks)
            .output()
            .expect("tetcast runs");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{var}={ranks}: ran ({err})");
        assert!(
            err.contains("built without MPI")
                && err.contains(&format!("one of {ranks} ranks"))
                && err.contains(&format!("--partitions {ranks}")),
            "{err}"
        );
        assert!(!out_path.exists(), "{var}: wrote {}", out_path.display());
    }
    // One rank (a launcher with -n 1) is a plain run.
    let out_path = scratch("one-rank.png");
    let out = Command::new(env!("CARGO_BIN_EXE_tetcast"))
        .args(["render", mesh.to_str().unwrap(), "--size", "16x16", "-o"])
        .arg(&out_path)
        .env("TETCAST_REFUSE_MPI", "1")
        .env("PMI_SIZE", "1")
        .output()
        .expect("tetcast runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out_path.exists());
}

/// A reader that closes the pipe (`tetcast stress --list | head -0`) ends tetcast by
/// SIGPIPE, quietly, not by a panic in println! (the read end is closed before tetcast
/// writes, so its first line meets a closed pipe).
#[cfg(unix)]
#[test]
fn a_closed_pipe_ends_the_listing_without_a_panic() {
    use std::os::unix::process::ExitStatusExt;
    let mut child = Command::new(env!("CARGO_BIN_EXE_tetcast"))
        .args(["stress", "--list"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("tetcast runs");
    drop(child.stdout.take());
    let out = child.wait_with_output().expect("ends");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("panicked"), "{err}");
    // SIGPIPE is signal 13 on Linux.
    assert_eq!(out.status.signal(), Some(13), "{:?}: {err}", out.status);
}

#[test]
fn view_without_the_viewer_binary_names_the_command_that_builds_it() {
    // A copy of tetcast alone in a folder: no tetcast-viewer beside it.
    let dir = std::env::temp_dir().join(format!("tetcast-view-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp folder");
    let exe = dir.join("tetcast");
    std::fs::copy(env!("CARGO_BIN_EXE_tetcast"), &exe).expect("copy tetcast");
    let out = Command::new(&exe)
        .args(["view", "data/forebody.vtu"])
        .output()
        .expect("run tetcast view");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        stderr.contains("tetcast-viewer not found")
            && stderr.contains("cargo build --release -p tetcast-viewer"),
        "{stderr}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
