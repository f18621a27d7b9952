//! The `tetcast` command line: parses arguments and hands each subcommand to `cli`.

mod cli;

use anyhow::Result;
use clap::{Parser, Subcommand};
use std::path::PathBuf;
use tetcast::mesh::generate::MeshKind;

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
    /// Renders a mesh to an image (.png, .exr or .npy).
    Render(Box<cli::render::RenderArgs>),
    /// Splits a mesh's tets into parts (METIS or RCB) and prints the partition's
    /// statistics; writes the parts as a .vtu cell field and a bar chart on request.
    Partition(cli::partition::PartitionArgs),
    /// The numerical stress suite: lists its catalogue, runs cases on the reference, the
    /// CPU twin and the GPU, prints a table of worst errors; fails if any case fails.
    Stress(cli::stress::StressArgs),
    /// Benchmarks: `distributed` gives the paper's Tables 1–3 (stage times, load
    /// imbalance, overhead) over P parts on the 10-frame orbit.
    #[command(subcommand)]
    Bench(cli::bench::BenchCommand),
    /// Opens the interactive viewer (the `tetcast-viewer` binary next to this one) on a
    /// mesh; the arguments go to it (`tetcast view --help` lists them).
    #[command(disable_help_flag = true)]
    View {
        #[arg(trailing_var_arg = true, allow_hyphen_values = true)]
        args: Vec<std::ffi::OsString>,
    },
    /// Lists the built-in transfer-function presets.
    Presets,
    /// PSNR, RMSE and max abs error between two images (.exr, .npy, .png).
    Compare {
        a: PathBuf,
        b: PathBuf,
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
        #[arg(long, default_value = "10", value_parser = cli::parse_resolution)]
        cells: [usize; 3],
        /// Box bounds XMIN,YMIN,ZMIN,XMAX,YMAX,ZMAX (default the unit cube).
        #[arg(long, value_parser = cli::parse_bounds)]
        bounds: Option<[f64; 6]>,
        /// Output .vtu file.
        #[arg(short, long, default_value = "mesh.vtu")]
        output: PathBuf,
    },
}

fn main() -> Result<()> {
    // Rust ignores SIGPIPE, so a closed pipe (`tetcast stress --list | head`) made
    // println! panic; like other Unix tools, end quietly instead.
    #[cfg(unix)]
    // SAFETY: restores a signal's default disposition before any thread starts.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    match Cli::parse().command {
        Command::Info { mesh, json } => cli::info(&mesh, json),
        Command::Render(args) => cli::render::run(&args),
        Command::Partition(args) => cli::partition::run(&args),
        Command::Stress(args) => cli::stress::run(&args),
        Command::Bench(command) => cli::bench::run(&command),
        Command::View { args } => cli::view::run(&args),
        Command::Presets => {
            cli::presets();
            Ok(())
        }
        Command::Compare { a, b, json } => cli::compare(&a, &b, json),
        Command::Generate {
            kind,
            cells,
            bounds,
            output,
        } => cli::generate(kind, cells, bounds, &output),
    }
}
