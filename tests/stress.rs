//! The stress suite's CI subset on the f64 reference, the CPU twin and the GPU, every
//! property asserted (`tetcast::stress`); the catalogue's size and determinism; the
//! `tetcast stress` command; GPU output bit-identical under LP_NUM_THREADS=1 and 2.

mod support;

use std::path::{Path, PathBuf};
use std::time::Instant;
use support::tetcast_with_env as tetcast;
use tetcast::stress::{catalogue, run_case, Backend, CaseResult, Session, Status};

/// Runs the CI subset on `backend`, prints the table, and asserts that every case
/// passes, or fails as its `known_failure` says (a known failure that passes is a
/// failure here: the catalogue must be told).
fn run_ci_subset(backend: Backend) {
    let start = Instant::now();
    let mut session = Session::new();
    let mut bad = Vec::new();
    println!("{}", CaseResult::header());
    for case in catalogue().into_iter().filter(|c| c.ci) {
        let result = run_case(&case, backend, &mut session)
            .unwrap_or_else(|e| panic!("{} on {}: {e}", case.name, backend.name()));
        println!("{}", result.row());
        match result.status {
            Status::Pass | Status::Known => {}
            Status::Fail | Status::Fixed => bad.push(format!(
                "{} ({}): {}",
                result.case,
                result.status,
                result
                    .checks
                    .iter()
                    .filter(|c| !c.passed)
                    .map(|c| format!("{}: {}", c.property.name(), c.measured))
                    .collect::<Vec<_>>()
                    .join("; ")
            )),
        }
    }
    println!(
        "{}: ci subset in {:.1} s",
        backend.name(),
        start.elapsed().as_secs_f64()
    );
    assert!(bad.is_empty(), "{}:\n{}", backend.name(), bad.join("\n"));
}

#[test]
fn ci_subset_holds_on_the_reference() {
    run_ci_subset(Backend::Cpu);
}

#[test]
fn ci_subset_holds_on_the_twin() {
    run_ci_subset(Backend::Twin);
}

#[test]
fn ci_subset_holds_on_the_gpu() {
    run_ci_subset(Backend::Gpu);
}

/// The partitioned path: cut faces are entry faces too, and must be as watertight.
#[test]
fn ci_subset_holds_on_the_gpu_in_2_parts() {
    run_ci_subset(Backend::GpuParts2);
}

#[test]
fn ci_subset_holds_on_the_gpu_in_4_parts() {
    run_ci_subset(Backend::GpuParts4);
}

#[test]
fn the_catalogue_has_40_uniquely_named_cases_and_is_deterministic() {
    let a = catalogue();
    assert!(a.len() >= 40, "{} cases", a.len());
    let mut names: Vec<&str> = a.iter().map(|c| c.name.as_str()).collect();
    names.sort_unstable();
    names.dedup();
    assert_eq!(names.len(), a.len(), "case names repeat");
    assert_eq!(a, catalogue(), "two builds differ");
    let ci = a.iter().filter(|c| c.ci).count();
    assert!(ci >= 20 && ci < a.len(), "{ci} ci cases");
    // Every case with its own bounds says why.
    for c in &a {
        assert_eq!(
            c.bounds != tetcast::stress::Bounds::DEFAULT,
            c.bound_note.is_some(),
            "{}: bounds and bound_note go together",
            c.name
        );
    }
}

fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("stress");
    std::fs::create_dir_all(&dir).expect("scratch folder");
    dir.join(name)
}

#[test]
fn stress_lists_the_catalogue_and_writes_a_cases_diff_image() {
    let (ok, out, err) = tetcast(&["stress", "--list"], &[]);
    assert!(ok, "{err}");
    let cases = catalogue();
    for c in &cases {
        assert!(out.contains(&c.name), "--list lacks {}", c.name);
    }
    assert!(out.contains("kuhn8-axis-z-ortho") && out.contains("chord"));

    let diff = scratch("one-tet-diff.png");
    let json = scratch("one-tet.json");
    let (ok, out, err) = tetcast(
        &[
            "stress",
            "--case",
            "one-tet",
            "--backend",
            "gpu",
            "--diff",
            diff.to_str().unwrap(),
            "--json",
            json.to_str().unwrap(),
        ],
        &[],
    );
    assert!(ok, "{out}\n{err}");
    assert!(out.contains("one-tet") && out.contains("pass"), "{out}");
    let (image, _) = tetcast::film::read_image(&diff).expect("the diff image");
    assert_eq!((image.width, image.height), (48, 48));
    let results: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(results[0]["case"], "one-tet");
    assert_eq!(results[0]["status"], "pass");

    let (ok, _, err) = tetcast(&["stress", "--case", "no-such-case"], &[]);
    assert!(!ok);
    assert!(err.contains("no case named"), "{err}");
}

/// lavapipe's thread count must not change a bit of the GPU's output.
#[test]
fn gpu_output_is_bit_identical_with_1_and_2_lavapipe_threads() {
    let mesh = scratch("kuhn6.vtu");
    let (ok, _, err) = tetcast(
        &[
            "generate",
            "kuhn",
            "--cells",
            "6",
            "-o",
            mesh.to_str().unwrap(),
        ],
        &[],
    );
    assert!(ok, "{err}");
    let mut outputs = Vec::new();
    for threads in ["1", "2", "1", "2"] {
        let out = scratch(&format!("lp{threads}-{}.npy", outputs.len()));
        let (ok, _, err) = tetcast(
            &[
                "render",
                mesh.to_str().unwrap(),
                "--orbit",
                "37,23",
                "--size",
                "61x47",
                "--termination",
                "1",
                "-o",
                out.to_str().unwrap(),
            ],
            &[("LP_NUM_THREADS", threads)],
        );
        assert!(ok, "LP_NUM_THREADS={threads}: {err}");
        outputs.push(std::fs::read(&out).expect("the image"));
    }
    assert!(outputs[0].len() > 61 * 47 * 16);
    for (k, o) in outputs.iter().enumerate() {
        assert!(*o == outputs[0], "run {k} differs from the first");
    }
}
