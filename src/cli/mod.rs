//! The subcommands behind `src/main.rs`, each a thin layer over the library.

pub mod bench;
mod bench_accuracy;
mod bench_balance;
mod bench_mpi;
mod bench_scale;
mod bench_scale_report;
mod bench_skip;
mod integrator_flags;
pub mod partition;
mod plot;
pub mod render;
pub mod render_backends;
pub mod render_mpi;
#[cfg(feature = "mpi")]
mod render_mpi_dynamic;
pub mod render_parts;
pub mod stress;
pub mod view;

use anyhow::{Context, Result};
use glam::DVec3;
use indicatif::{ProgressBar, ProgressStyle};
use std::path::Path;
use std::time::{Duration, Instant};
use tetcast::film::compare_files;
use tetcast::info::{MeshInfo, Seconds};
use tetcast::mesh::generate::{generate_raw, GridParams, MeshKind};
use tetcast::mesh::vtu_writer::write_vtu;
use tetcast::mesh::{self, LoadStage, TetMesh};
use tetcast::topology::Topology;
use tetcast::transfer::{preset_names, DEFAULT_PRESET};

/// Loads a mesh with a progress bar on the terminal (hidden when stderr is not one).
pub fn load_with_progress(path: &Path) -> Result<(TetMesh, f64)> {
    let bar = ProgressBar::new(0).with_style(
        ProgressStyle::with_template("{spinner} {msg} [{bar:30}] {bytes}/{total_bytes} {elapsed}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    bar.enable_steady_tick(Duration::from_millis(100));
    let name = path.display().to_string();
    let start = Instant::now();
    let loaded = mesh::load_mesh_reporting(path, &mut |stage| match stage {
        LoadStage::Reading { done, total } => {
            bar.set_length(total);
            bar.set_position(done);
            bar.set_message(format!("reading {name}"));
        }
        LoadStage::Parsing => bar.set_message(format!("parsing {name}")),
        LoadStage::Building => bar.set_message(format!("splitting and checking {name}")),
    });
    bar.finish_and_clear();
    Ok((loaded?, start.elapsed().as_secs_f64()))
}

pub fn info(path: &Path, json: bool) -> Result<()> {
    let (mesh, read_and_build) = load_with_progress(path)?;
    let start = Instant::now();
    let topology = Topology::build(&mesh);
    let seconds = Seconds {
        read_and_build,
        topology: start.elapsed().as_secs_f64(),
    };
    let info = MeshInfo::gather(&path.display().to_string(), &mesh, &topology, seconds);
    if json {
        println!(
            "{}",
            serde_json::to_string_pretty(&info).context("serialising the report")?
        );
    } else {
        print!("{}", info.to_text());
    }
    Ok(())
}

pub fn generate(
    kind: MeshKind,
    cells: [usize; 3],
    bounds: Option<[f64; 6]>,
    output: &Path,
) -> Result<()> {
    let mut params = GridParams::new(kind, cells);
    if let Some(b) = bounds {
        params.bounds = (DVec3::new(b[0], b[1], b[2]), DVec3::new(b[3], b[4], b[5]));
    }
    let raw = generate_raw(&params)?;
    write_vtu(output, &raw)?;
    println!(
        "wrote {}: {} {} cells, {} points",
        output.display(),
        raw.cells.len(),
        if kind == MeshKind::HexGrid {
            "hexahedral"
        } else {
            "tetrahedral"
        },
        raw.points.len()
    );
    Ok(())
}

pub fn parse_resolution(s: &str) -> Result<[usize; 3], String> {
    let parts: Vec<usize> = s
        .split(',')
        .map(|p| {
            p.trim()
                .parse::<usize>()
                .map_err(|e| format!("\"{p}\": {e}"))
        })
        .collect::<Result<_, _>>()?;
    match parts[..] {
        [n] => Ok([n; 3]),
        [x, y, z] => Ok([x, y, z]),
        _ => Err("expected N or NX,NY,NZ".into()),
    }
}

pub fn parse_bounds(s: &str) -> Result<[f64; 6], String> {
    let parts: Vec<f64> = s
        .split(',')
        .map(|p| p.trim().parse::<f64>().map_err(|e| format!("\"{p}\": {e}")))
        .collect::<Result<_, _>>()?;
    parts
        .try_into()
        .map_err(|_| "expected XMIN,YMIN,ZMIN,XMAX,YMAX,ZMAX".to_string())
}

/// `tetcast presets`: the built-in transfer functions.
pub fn presets() {
    for (name, description) in preset_names() {
        let default = if *name == DEFAULT_PRESET {
            "  (default)"
        } else {
            ""
        };
        println!("{name:<14} {description}{default}");
    }
}

/// `tetcast compare A B`: PSNR (premultiplied RGBA, all pixels, peak 1), RMSE and max
/// abs error between two images (.exr, .npy or .png).
pub fn compare(a: &Path, b: &Path, json: bool) -> Result<()> {
    let diff = compare_files(a, b)?;
    if json {
        println!(
            "{}",
            serde_json::to_string_pretty(&diff.to_json()).context("serialising")?
        );
    } else {
        println!(
            "PSNR {:.2} dB, RMSE {:.3e}, max abs {:.3e} at pixel ({}, {}), {} pixels",
            diff.psnr_db,
            diff.rmse,
            diff.max_abs,
            diff.worst_pixel.0,
            diff.worst_pixel.1,
            diff.pixels
        );
    }
    Ok(())
}
