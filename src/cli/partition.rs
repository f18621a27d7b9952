//! `tetcast partition`: load a mesh, split its tets into P parts (METIS or RCB), print the
//! partition's statistics, and on request write the mesh with a `part` cell field (.vtu,
//! for ParaView), or the parts as the pieces of a .pvtu with one layer of ghost cells (as
//! a solver's ranks write them), and a bar chart of the statistics (.svg).

use anyhow::{bail, Context, Result};
use clap::Args;
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::time::Instant;
use tetcast::mesh::pvtu_writer::write_pvtu;
use tetcast::mesh::vtu_writer::{tet_mesh_to_raw, write_vtu};
use tetcast::mesh::{RawArray, TetMesh};
use tetcast::partition::pieces::is_pvtu;
use tetcast::partition::{self, plot, Partition, PartitionStats, Partitioner};
use tetcast::topology::Topology;

use super::load_with_progress;

/// The name of the cell field `-o` writes the part ids to.
pub const PART_FIELD: &str = "part";

#[derive(Debug, Args)]
pub struct PartitionArgs {
    /// Mesh file: .vtk, .vtu, .pvtu, .msh (Gmsh 4.1) or .off.
    pub mesh: PathBuf,
    /// Number of parts (1 to the number of tets).
    #[arg(short, long)]
    pub parts: usize,
    /// metis (k-way on the tet dual graph, fewest cut faces) or rcb (recursive
    /// coordinate bisection of tet centroids, counts within one of equal).
    #[arg(long, default_value = "metis")]
    pub method: Partitioner,
    /// Write the mesh with the part id as the cell field "part" (.vtu), or the parts as
    /// the pieces of a .pvtu (STEM_K.vtu beside it, one layer of ghost cells each).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Write a bar chart of elements, volume fraction and cut faces per part (.svg).
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Wall-clock seconds of each step.
#[derive(Debug, Serialize)]
struct Seconds {
    load: f64,
    topology: f64,
    partition: f64,
}

#[derive(Debug, Serialize)]
struct Report<'a> {
    mesh: String,
    method: &'static str,
    parts: usize,
    seconds: Seconds,
    stats: &'a PartitionStats,
}

pub fn run(args: &PartitionArgs) -> Result<()> {
    // Refuse bad output names before the work, not after.
    for (path, exts) in [(&args.output, &["vtu", "pvtu"][..]), (&args.plot, &["svg"])] {
        if let Some(path) = path {
            let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
            if !exts.contains(&ext) {
                bail!(
                    "{}: the file name must end in .{}",
                    path.display(),
                    exts.join(" or .")
                );
            }
        }
    }
    let name = args.mesh.display().to_string();
    let (mesh, load) = load_with_progress(&args.mesh)?;
    let start = Instant::now();
    let topology = Topology::build(&mesh);
    let topology_secs = start.elapsed().as_secs_f64();
    let start = Instant::now();
    let partition = partition::partition(&mesh, &topology, args.parts, args.method, None)
        .with_context(|| format!("{name}: partitioning into {} parts", args.parts))?;
    let partition_secs = start.elapsed().as_secs_f64();
    let stats = PartitionStats::gather(&mesh, &topology, &partition);
    let report = Report {
        mesh: name.clone(),
        method: args.method.name(),
        parts: args.parts,
        seconds: Seconds {
            load,
            topology: topology_secs,
            partition: partition_secs,
        },
        stats: &stats,
    };
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&report).context("serialising the report")?
        );
    } else {
        println!(
            "{name}: {} tets in {} parts by {} ({:.3} s; load {:.3} s, topology {:.3} s)",
            stats.tets, stats.parts, args.method, partition_secs, load, topology_secs
        );
        print!("{}", stats.text());
    }
    // With --json, stdout holds only the JSON: the notes go to stderr.
    let note = |line: String| {
        if args.json {
            eprintln!("{line}");
        } else {
            println!("{line}");
        }
    };
    if let Some(path) = args.output.as_ref().filter(|p| is_pvtu(p)) {
        let raw = tet_mesh_to_raw(&mesh);
        let pieces = write_pvtu(path, &raw, &partition.part_of, partition.parts)?;
        note(format!(
            "wrote {} ({} pieces beside it, one layer of ghost cells each)",
            path.display(),
            pieces.len()
        ));
    } else if let Some(path) = &args.output {
        write_parts_vtu(path, &mesh, &partition)?;
        note(format!(
            "wrote {} (cell field \"{PART_FIELD}\")",
            path.display()
        ));
    }
    if let Some(path) = &args.plot {
        let title = format!(
            "{} - {} part{} by {}",
            file_name(&args.mesh),
            args.parts,
            if args.parts == 1 { "" } else { "s" },
            args.method
        );
        plot::write_svg(path, &stats, &title)?;
        note(format!("wrote {}", path.display()));
    }
    Ok(())
}

/// The mesh as tets with its fields as point data and the part id as a cell field.
fn write_parts_vtu(path: &Path, mesh: &TetMesh, partition: &Partition) -> Result<()> {
    let mut raw = tet_mesh_to_raw(mesh);
    raw.cell_arrays.push(RawArray::new(
        PART_FIELD,
        1,
        partition.part_of.iter().map(|&p| f64::from(p)).collect(),
    ));
    write_vtu(path, &raw)?;
    Ok(())
}

fn file_name(path: &Path) -> String {
    path.file_name().map_or_else(
        || path.display().to_string(),
        |n| n.to_string_lossy().into(),
    )
}
