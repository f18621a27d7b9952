//! The `tetcast` command line: parses arguments, calls the library, prints.

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use glam::DVec3;
use indicatif::{ProgressBar, ProgressStyle};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use tetcast::info::{MeshInfo, Seconds};
use tetcast::mesh::generate::{generate_raw, GridParams, MeshKind};
use tetcast::mesh::vtu_writer::write_vtu;
use tetcast::mesh::{self, LoadStage, TetMesh};
use tetcast::topology::Topology;

#[derive(Parser)]
#[command(
    name = "tetcast",
    version,
    about = "GPU-compute direct volume rendering of unstructured tetrahedral meshes"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Counts, bounds, fields, cell types, mesh checks and the GPU memory a mesh will take.
    Info {
        /// Mesh file: .vtk, .vtu, .pvtu, .msh (Gmsh 4.1) or .off.
        mesh: PathBuf,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Writes a deterministic test mesh as .vtu, with point fields "radial" and "linear".
    Generate {
        /// kuhn (Kuhn / Freudenthal grid, 6 tets per cube), cavity (box with an enclosed
        /// box-shaped hole), tunnel (box with a hole through it along z) or hexgrid
        /// (hexahedra, split conformingly when read).
        kind: MeshKind,
        /// Cells per axis: N or NX,NY,NZ.
        #[arg(long, default_value = "10", value_parser = parse_resolution)]
        cells: [usize; 3],
        /// Box bounds XMIN,YMIN,ZMIN,XMAX,YMAX,ZMAX (default the unit cube).
        #[arg(long, value_parser = parse_bounds)]
        bounds: Option<[f64; 6]>,
        /// Output .vtu file.
        #[arg(short, long, default_value = "mesh.vtu")]
        output: PathBuf,
    },
}

fn main() -> Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Command::Info { mesh, json } => info(&mesh, json),
        Command::Generate {
            kind,
            cells,
            bounds,
            output,
        } => generate(kind, cells, bounds, &output),
    }
}

/// Loads a mesh with a progress bar on the terminal (hidden when stderr is not one).
fn load_with_progress(path: &Path) -> Result<(TetMesh, f64)> {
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

fn info(path: &Path, json: bool) -> Result<()> {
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

fn generate(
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

fn parse_resolution(s: &str) -> Result<[usize; 3], String> {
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

fn parse_bounds(s: &str) -> Result<[f64; 6], String> {
    let parts: Vec<f64> = s
        .split(',')
        .map(|p| p.trim().parse::<f64>().map_err(|e| format!("\"{p}\": {e}")))
        .collect::<Result<_, _>>()?;
    parts
        .try_into()
        .map_err(|_| "expected XMIN,YMIN,ZMIN,XMAX,YMAX,ZMAX".to_string())
}
