//! Runs the self-asserting MPI program on 2 and 3 ranks (only with the `mpi` feature,
//! which CI enables; MPICH's `mpiexec` must then be installed — its absence is a failure),
//! and on 2 ranks with one rank's copy perturbed, which it must report as a failure.
#![cfg(feature = "mpi")]

use std::process::{Command, Output};

fn mpiexec(ranks: u32, args: &[&str]) -> (Output, String) {
    let out = Command::new("mpiexec")
        .args([
            "-n",
            &ranks.to_string(),
            env!("CARGO_BIN_EXE_tetcast-mpi-check"),
        ])
        .args(args)
        .output()
        .expect("mpiexec must be installed (Debian: mpich)");
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    (out, stdout)
}

fn run_on(ranks: u32) {
    let (out, stdout) = mpiexec(ranks, &[]);
    assert!(
        out.status.success(),
        "mpiexec -n {ranks} failed:\n{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(stdout.matches(": ok").count(), ranks as usize, "{stdout}");
}

#[test]
fn mesh_broadcast_agrees_on_two_ranks() {
    run_on(2);
}

#[test]
fn mesh_broadcast_agrees_on_three_ranks() {
    run_on(3);
}

/// One bit of one coordinate (or tet index, or field value) on one rank: every rank must
/// see the mismatch, name the part, and the run must fail.
#[test]
fn a_one_bit_difference_in_any_part_fails_the_check() {
    for part in ["points", "tets", "fields"] {
        let (out, stdout) = mpiexec(2, &["--perturb", part]);
        assert!(!out.status.success(), "--perturb {part} passed:\n{stdout}");
        assert_eq!(
            stdout.matches(&format!(": MISMATCH ({part})")).count(),
            2,
            "--perturb {part}:\n{stdout}\n{}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert_eq!(stdout.matches(": ok").count(), 0, "{stdout}");
    }
}
