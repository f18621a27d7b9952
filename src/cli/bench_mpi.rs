//! The MPI rows of `tetcast bench distributed`: each orbit frame rendered by
//! `mpiexec -n R tetcast render … --stats` (this binary, one part per rank: rank 0 reads,
//! partitions and scatters, segments go to their pixels' owners), its per-rank stats
//! read back. Every launch pays MPI start-up, the read and the scatter again; those land
//! in `view_indep_prep`, the frame's stages are the ranks' own.

use anyhow::{bail, Context, Result};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;
use tetcast::camera::Camera;

/// The MPI launcher: MPICH's by name where Debian installs it beside another MPI (the
/// binary links MPICH), else `mpiexec` on the PATH; `None` without either.
pub fn launcher() -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    for name in ["mpiexec.mpich", "mpiexec"] {
        for dir in std::env::split_paths(&path) {
            let candidate = dir.join(name);
            if candidate.is_file() {
                return Some(candidate);
            }
        }
    }
    None
}

/// What one MPI frame's stats give the bench: per stage the slowest rank's and the
/// ranks' mean seconds, rank 0's frame, the imbalance and the work counters.
#[derive(Debug, Clone, Default)]
pub struct MpiFrame {
    pub view_indep_prep: f64,
    pub view_dep_prep_max: f64,
    pub view_dep_prep_mean: f64,
    pub ray_casting_max: f64,
    pub ray_casting_mean: f64,
    pub segment_deliver: f64,
    pub segment_sort: f64,
    pub segment_merge: f64,
    pub frame: f64,
    pub imbalance_steps: f64,
    pub imbalance_time: f64,
    pub tet_steps: f64,
    pub starts: f64,
    pub segments: f64,
}

/// Renders `camera` under `mpiexec -n ranks` with this binary (segments sent in
/// `send_chunks` chunks; with `repeat`, that many frames after a warm-up, the median
/// frame reported) and reads its stats.
#[allow(clippy::too_many_arguments)]
pub fn mpi_frame(
    mpiexec: &Path,
    ranks: usize,
    send_chunks: u32,
    repeat: Option<usize>,
    (mesh, tf): (&str, &str),
    camera: &Camera,
    size: u32,
    scratch: &Path,
) -> Result<MpiFrame> {
    let exe = std::env::current_exe().context("finding this binary")?;
    let camera_path = write_camera(scratch, "camera.json", camera)?;
    let stats_path = scratch.join("stats.json");
    let image_path = scratch.join("frame.png");
    let size_arg = format!("{size}x{size}");
    let mut command = Command::new(mpiexec);
    command
        .args(["-n", &ranks.to_string()])
        .arg(&exe)
        .args(["render", mesh, "--tf", tf, "--size", &size_arg])
        .args(["--send-chunks", &send_chunks.to_string()])
        .args(["--termination", "1", "--camera"])
        .args([&camera_path, Path::new("--stats"), &stats_path])
        .args([Path::new("-o"), &image_path]);
    if let Some(n) = repeat {
        command.args(["--repeat", &n.to_string()]);
    }
    let what = format!("{} -n {ranks} tetcast render {mesh}", mpiexec.display());
    let stats = stats_of(command, &what, &stats_path)?;
    parse(&stats).with_context(|| format!("{}: missing keys", stats_path.display()))
}

/// The median frame seconds of `camera` rendered by this binary in one process, one
/// part, with lavapipe on `threads` threads (`LP_NUM_THREADS`): `repeat` frames after a
/// warm-up, termination off. `bench scale` compares thread counts with it.
pub fn threaded_frame(
    threads: usize,
    (mesh, tf): (&str, &str),
    camera: &Camera,
    size: u32,
    repeat: usize,
    scratch: &Path,
) -> Result<f64> {
    let exe = std::env::current_exe().context("finding this binary")?;
    let camera_path = write_camera(scratch, "threads-camera.json", camera)?;
    let stats_path = scratch.join("threads-stats.json");
    let size_arg = format!("{size}x{size}");
    let mut command = Command::new(&exe);
    command
        .env("LP_NUM_THREADS", threads.to_string())
        .args(["render", mesh, "--tf", tf, "--size", &size_arg])
        .args(["--termination", "1", "--repeat", &repeat.to_string()])
        .args([Path::new("--camera"), &camera_path])
        .args([Path::new("--stats"), &stats_path])
        .arg("-o")
        .arg(scratch.join("threads-frame.png"));
    let what = format!("tetcast render {mesh} on {threads} lavapipe threads");
    let stats = stats_of(command, &what, &stats_path)?;
    stats["seconds"]["frame"]
        .as_f64()
        .with_context(|| format!("{}: no seconds.frame", stats_path.display()))
}

/// Renders the camera sequence `frames` of scene `[mesh, camera, tf]` under `mpiexec -n
/// ranks` with this binary (`--balance balance`, with `--mpi-steal` when `steal`;
/// termination off) and returns its stats (`bench balance`'s mpirun rows).
#[allow(clippy::too_many_arguments)]
pub fn mpi_sequence(
    mpiexec: &Path,
    ranks: usize,
    [mesh, camera, tf]: [&str; 3],
    size: u32,
    (balance, steal): (&str, bool),
    frames: &str,
    scratch: &Path,
) -> Result<Value> {
    let exe = std::env::current_exe().context("finding this binary")?;
    let stats_path = scratch.join("mpi-stats.json");
    let image_path = scratch.join("mpi-last.exr");
    let size_arg = format!("{size}x{size}");
    let mut command = Command::new(mpiexec);
    command
        .args(["-n", &ranks.to_string()])
        .arg(&exe)
        .args([
            "render", mesh, "--camera", camera, "--tf", tf, "--size", &size_arg,
        ])
        .args([
            "--balance",
            balance,
            "--frames",
            frames,
            "--termination",
            "1",
        ])
        .args([
            Path::new("--stats"),
            &stats_path,
            Path::new("-o"),
            &image_path,
        ]);
    if steal {
        command.arg("--mpi-steal");
    }
    let what = format!(
        "{} -n {ranks} tetcast render {mesh} --balance {balance}",
        mpiexec.display()
    );
    stats_of(command, &what, &stats_path)
}

/// `camera` as the JSON `render --camera` reads, written to `scratch/name`.
fn write_camera(scratch: &Path, name: &str, camera: &Camera) -> Result<PathBuf> {
    let path = scratch.join(name);
    std::fs::write(&path, serde_json::to_string(&camera.to_json())?)
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(path)
}

/// Runs `command`, a `tetcast render … --stats stats_path` (`what` names it in errors,
/// with the first lines of its stderr), and reads the stats it wrote.
fn stats_of(mut command: Command, what: &str, stats_path: &Path) -> Result<Value> {
    let output = command
        .output()
        .with_context(|| format!("running {what}"))?;
    if !output.status.success() {
        bail!(
            "{what} failed: {}",
            String::from_utf8_lossy(&output.stderr)
                .lines()
                .take(5)
                .collect::<Vec<_>>()
                .join(" / ")
        );
    }
    let text = std::fs::read_to_string(stats_path)
        .with_context(|| format!("reading {}", stats_path.display()))?;
    serde_json::from_str(&text).with_context(|| format!("{}: not JSON", stats_path.display()))
}

fn parse(stats: &Value) -> Option<MpiFrame> {
    let ranks = stats["ranks"].as_array()?;
    let stage = |key: &str| -> Option<Vec<f64>> {
        ranks
            .iter()
            .map(|r| Some(r["seconds"][key].as_f64().unwrap_or(0.0)))
            .collect()
    };
    let max = |v: &[f64]| v.iter().copied().fold(0.0, f64::max);
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
    let (prep, view_dep, cast) = (
        stage("view_indep_prep")?,
        stage("view_dep_prep")?,
        stage("ray_casting")?,
    );
    let (deliver, sort, merge) = (
        stage("segment_deliver")?,
        stage("segment_sort")?,
        stage("segment_merge")?,
    );
    let starts = stats["parts"]
        .as_array()?
        .iter()
        .map(|p| p["starts"].as_f64().unwrap_or(0.0))
        .sum();
    Some(MpiFrame {
        view_indep_prep: max(&prep),
        view_dep_prep_max: max(&view_dep),
        view_dep_prep_mean: mean(&view_dep),
        ray_casting_max: max(&cast),
        ray_casting_mean: mean(&cast),
        segment_deliver: max(&deliver),
        segment_sort: max(&sort),
        segment_merge: max(&merge),
        frame: stats["seconds"]["frame"].as_f64()?,
        imbalance_steps: stats["imbalance_steps"].as_f64()?,
        imbalance_time: stats["imbalance_time"].as_f64().unwrap_or(f64::NAN),
        tet_steps: stats["tet_steps"].as_f64()?,
        starts,
        segments: stats["segments"].as_f64()?,
    })
}
