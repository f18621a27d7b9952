//! Runs the self-asserting MPI program on 2 and 3 ranks (only with the `mpi` feature,
//! which CI enables; MPICH's `mpiexec` must then be installed — its absence is a failure).
#![cfg(feature = "mpi")]

use std::process::Command;

fn run_on(ranks: u32) {
    let out = Command::new("mpiexec")
        .args([
            "-n",
            &ranks.to_string(),
            env!("CARGO_BIN_EXE_tetcast-mpi-check"),
        ])
        .output()
        .expect("mpiexec must be installed (Debian: mpich)");
    let stdout = String::from_utf8_lossy(&out.stdout);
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
