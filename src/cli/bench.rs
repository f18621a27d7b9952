//! `tetcast bench distributed`: the paper's Tables 1–3 (Ma 1996, §4) for tetcast, in one
//! process. For each mesh and each P, the mesh is partitioned (METIS) and rendered over
//! the 10-frame orbit (src/camera `orbit_frames`) with P parts on one device; per stage
//! the mean over the frames of the slowest part (the time P ranks would take) and of
//! the parts' mean, the load imbalance 1 − avg / max from tet steps (noise-free) and from
//! time, and the ray-casting overhead k_o (tet steps and starts relative to P = 1).
//!
//! The parts run one after another on one device, so the stage times are each part's
//! own (its submits waited on), not concurrent ranks'; delivery is 0 in one process.
//! `mpiexec -n P tetcast render … --stats` gives the same keys across ranks.

use super::load_with_progress;
use anyhow::{bail, Context, Result};
use clap::{Args, Subcommand};
use serde::Serialize;
use std::path::PathBuf;
use std::time::Instant;
use tetcast::camera::{orbit_frames, Camera};
use tetcast::gpu::device::{ensure_runtime_dir, GpuContext};
use tetcast::gpu::partitioned::{imbalance, PartitionedRenderer};
use tetcast::gpu::renderer::GpuRenderOptions;
use tetcast::gpu::twin::Integrator;
use tetcast::partition::{partition, Partitioner};
use tetcast::topology::Topology;
use tetcast::transfer::{load_transfer_function, TfContext};

#[derive(Debug, Subcommand)]
pub enum BenchCommand {
    /// The paper's Tables 1–3: stage times, load imbalance and overhead over P parts.
    Distributed(DistributedArgs),
}

#[derive(Debug, Args)]
pub struct DistributedArgs {
    /// Scenes as MESH:CAMERA:TF (default: the shipped cube and forebody in data/).
    #[arg(long = "scene", value_name = "MESH:CAMERA:TF")]
    pub scenes: Vec<String>,
    /// Part counts.
    #[arg(long, value_delimiter = ',', default_value = "1,2,4,8,16,32,64")]
    pub parts: Vec<usize>,
    /// Image sizes (square), the first for Tables 1–2, all for Table 3 at the largest P.
    #[arg(long, value_delimiter = ',', default_value = "256")]
    pub sizes: Vec<u32>,
    /// Frames of the orbit (36° of azimuth apart about the camera's focal point).
    #[arg(long, default_value = "10")]
    pub frames: usize,
    #[arg(long, default_value = "metis", value_parser = |s: &str| s.parse::<Partitioner>())]
    pub partitioner: Partitioner,
    /// Where segments are sorted and composited: the renderer's choice (the device on a
    /// GPU, the host on a CPU adapter), the device, or the host (its CPU twin).
    #[arg(long, value_enum, default_value = "auto")]
    pub composite: CompositeOn,
    /// Write the results as JSON here.
    #[arg(long)]
    pub json: Option<PathBuf>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum CompositeOn {
    Auto,
    Gpu,
    Cpu,
}

pub fn run(command: &BenchCommand) -> Result<()> {
    match command {
        BenchCommand::Distributed(args) => distributed(args),
    }
}

/// One row of the tables: a mesh, a P, an image size, averaged over the orbit.
#[derive(Debug, Clone, Serialize)]
struct Row {
    mesh: String,
    parts: usize,
    size: u32,
    /// Where the segments were composited ("gpu", or "cpu" for any frame on the host).
    composite: &'static str,
    /// Partition + split + upload, once (seconds).
    view_indep_prep: f64,
    /// Per frame, the slowest part's and the parts' mean (seconds).
    view_dep_prep_max: f64,
    view_dep_prep_mean: f64,
    ray_casting_max: f64,
    ray_casting_mean: f64,
    segment_deliver: f64,
    segment_sort: f64,
    segment_merge: f64,
    /// The whole frame, parts one after another (seconds).
    frame: f64,
    /// 1 − avg / max of the parts' tet steps and ray-casting times, mean over frames.
    imbalance_steps: f64,
    imbalance_time: f64,
    /// Tet steps, starts and segments per frame (all parts).
    tet_steps: f64,
    starts: f64,
    segments: f64,
    /// Tet steps and starts relative to P = 1, minus 1 (the paper's k_o).
    overhead_steps: Option<f64>,
    overhead_starts: Option<f64>,
    /// All parts' view-dependent prep and ray casting relative to P = 1's, minus 1.
    overhead_time: Option<f64>,
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

fn default_scenes() -> Vec<String> {
    vec![
        "data/cube.vtu:data/cam_cube.json:data/tf_cube.json".into(),
        "data/forebody.vtu:data/cam_fb.json:data/tf_fb.json".into(),
    ]
}

fn distributed(args: &DistributedArgs) -> Result<()> {
    if args.parts.is_empty() || args.sizes.is_empty() || args.frames == 0 {
        bail!("--parts, --sizes and --frames need at least one value each");
    }
    ensure_runtime_dir();
    let ctx = GpuContext::new(None).context("no usable Vulkan adapter")?;
    println!("adapter: {}", ctx.describe());
    let scenes = if args.scenes.is_empty() {
        default_scenes()
    } else {
        args.scenes.clone()
    };
    let mut rows = Vec::new();
    for scene in &scenes {
        let [mesh_path, camera_path, tf_path]: [&str; 3] = scene
            .split(':')
            .collect::<Vec<_>>()
            .try_into()
            .map_err(|_| anyhow::anyhow!("--scene {scene}: expected MESH:CAMERA:TF"))?;
        let (mesh, _) = load_with_progress(mesh_path.as_ref())?;
        let topology = Topology::build(&mesh);
        let field = mesh
            .default_field()
            .with_context(|| format!("{mesh_path}: no field"))?;
        let tf = load_transfer_function(
            tf_path.as_ref(),
            &TfContext {
                field_range: mesh.field_range(field),
                range: None,
                unit_distance: 1.0,
            },
        )?
        .tf;
        let (camera, _) = Camera::from_json_file(camera_path)?;
        let cameras = orbit_frames(&camera, args.frames);
        let options = GpuRenderOptions {
            integrator: Integrator::Exact,
            termination: 1.0,
        };
        let largest = *args.parts.iter().max().expect("non-empty");
        let mut base: Option<(f64, f64, f64)> = None;
        for &p in &args.parts {
            let sizes: &[u32] = if p == largest {
                &args.sizes
            } else {
                &args.sizes[..1]
            };
            let start = Instant::now();
            let parts = partition(&mesh, &topology, p, args.partitioner, None)?;
            let mut renderer = PartitionedRenderer::new(
                ctx.clone(),
                &mesh,
                &topology,
                &field.values,
                &tf,
                &parts,
            )?;
            match args.composite {
                CompositeOn::Auto => {}
                on => renderer.set_gpu_composite(on == CompositeOn::Gpu),
            }
            let view_indep_prep = start.elapsed().as_secs_f64();
            for &size in sizes {
                // One untimed frame compiles the march pipelines and sizes the buffers.
                renderer.render(&cameras[0], size, size, &options)?;
                let mut per_frame: Vec<Row> = Vec::new();
                for cam in &cameras {
                    let (_, s) = renderer.render(cam, size, size, &options)?;
                    let view_dep: Vec<f64> = s
                        .parts
                        .iter()
                        .map(|q| q.seconds.raster.unwrap_or(0.0))
                        .collect();
                    let casting: Vec<f64> = s
                        .parts
                        .iter()
                        .map(|q| q.seconds.march.unwrap_or(0.0))
                        .collect();
                    per_frame.push(Row {
                        mesh: mesh_path.to_string(),
                        parts: p,
                        size,
                        composite: if s.gpu_composite { "gpu" } else { "cpu" },
                        view_indep_prep,
                        view_dep_prep_max: view_dep.iter().copied().fold(0.0, f64::max),
                        view_dep_prep_mean: mean(&view_dep),
                        ray_casting_max: casting.iter().copied().fold(0.0, f64::max),
                        ray_casting_mean: mean(&casting),
                        segment_deliver: 0.0,
                        segment_sort: s.sort_seconds,
                        segment_merge: s.merge_seconds,
                        frame: s.frame_seconds,
                        imbalance_steps: s.imbalance_steps(),
                        imbalance_time: imbalance(casting.iter().copied()),
                        tet_steps: s.tet_steps() as f64,
                        starts: s.parts.iter().map(|q| q.starts).sum::<u64>() as f64,
                        segments: s.segments as f64,
                        overhead_steps: None,
                        overhead_starts: None,
                        overhead_time: None,
                    });
                }
                let avg = |f: fn(&Row) -> f64| mean(&per_frame.iter().map(f).collect::<Vec<_>>());
                let mut row = per_frame[0].clone();
                if per_frame.iter().any(|r| r.composite == "cpu") {
                    row.composite = "cpu";
                }
                row.view_dep_prep_max = avg(|r| r.view_dep_prep_max);
                row.view_dep_prep_mean = avg(|r| r.view_dep_prep_mean);
                row.ray_casting_max = avg(|r| r.ray_casting_max);
                row.ray_casting_mean = avg(|r| r.ray_casting_mean);
                row.segment_sort = avg(|r| r.segment_sort);
                row.segment_merge = avg(|r| r.segment_merge);
                row.frame = avg(|r| r.frame);
                row.imbalance_steps = avg(|r| r.imbalance_steps);
                row.imbalance_time = avg(|r| r.imbalance_time);
                row.tet_steps = avg(|r| r.tet_steps);
                row.starts = avg(|r| r.starts);
                row.segments = avg(|r| r.segments);
                let work = p as f64 * (row.view_dep_prep_mean + row.ray_casting_mean);
                if size == args.sizes[0] {
                    if p == 1 {
                        base = Some((row.tet_steps, row.starts, work));
                    }
                    if let Some((steps, starts, time)) = base {
                        row.overhead_steps = Some(row.tet_steps / steps - 1.0);
                        row.overhead_starts = Some(row.starts / starts - 1.0);
                        row.overhead_time = Some(work / time - 1.0);
                    }
                }
                eprintln!(
                    "{mesh_path} P={p} {size}²: cast max {:.3} s, imbalance {:.1} % (steps)",
                    row.ray_casting_max,
                    100.0 * row.imbalance_steps
                );
                rows.push(row);
            }
        }
    }
    print_tables(&rows, args.sizes[0]);
    if let Some(path) = &args.json {
        std::fs::write(path, serde_json::to_string_pretty(&rows)?)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(())
}

/// A table line: its name and how a row shows in it.
type TableLine = (&'static str, fn(&Row) -> String);

/// The paper's layout: one column per P (Tables 1–2) or per size (Table 3).
fn print_tables(rows: &[Row], first_size: u32) {
    let meshes: Vec<&str> = {
        let mut m: Vec<&str> = rows.iter().map(|r| r.mesh.as_str()).collect();
        m.dedup();
        m
    };
    let lines: [TableLine; 13] = [
        ("view indep prep", |r| format!("{:.3}", r.view_indep_prep)),
        ("view dep prep (max)", |r| {
            format!("{:.4}", r.view_dep_prep_max)
        }),
        ("ray casting (max)", |r| format!("{:.3}", r.ray_casting_max)),
        ("ray casting (mean)", |r| {
            format!("{:.3}", r.ray_casting_mean)
        }),
        ("ray-seg deliver", |r| format!("{:.3}", r.segment_deliver)),
        ("ray-seg sort", |r| format!("{:.4}", r.segment_sort)),
        ("ray-seg merge", |r| format!("{:.4}", r.segment_merge)),
        ("load imb (steps)", |r| {
            format!("{:.1}%", 100.0 * r.imbalance_steps)
        }),
        ("load imb (time)", |r| {
            format!("{:.1}%", 100.0 * r.imbalance_time)
        }),
        ("k_o (tet steps)", |r| {
            r.overhead_steps
                .map_or("-".into(), |k| format!("{:.1}%", 100.0 * k))
        }),
        ("k_o (starts)", |r| {
            r.overhead_starts
                .map_or("-".into(), |k| format!("{:.1}%", 100.0 * k))
        }),
        ("k_o (time)", |r| {
            r.overhead_time
                .map_or("-".into(), |k| format!("{:.1}%", 100.0 * k))
        }),
        ("segments", |r| format!("{:.0}", r.segments)),
    ];
    for mesh in meshes {
        let table: Vec<&Row> = rows
            .iter()
            .filter(|r| r.mesh == mesh && r.size == first_size)
            .collect();
        println!("\n{mesh}, {first_size}² image, seconds per frame (mean of the orbit)");
        print!("{:<22}", "parts");
        for r in &table {
            print!("{:>10}", r.parts);
        }
        println!();
        for (name, f) in &lines {
            print!("{name:<22}");
            for r in &table {
                print!("{:>10}", f(r));
            }
            println!();
        }
        let largest = rows
            .iter()
            .filter(|r| r.mesh == mesh)
            .map(|r| r.parts)
            .max()
            .unwrap_or(1);
        let by_size: Vec<&Row> = rows
            .iter()
            .filter(|r| r.mesh == mesh && r.parts == largest)
            .collect();
        if by_size.len() > 1 {
            println!("\n{mesh}, {largest} parts, by image size");
            print!("{:<22}", "size");
            for r in &by_size {
                print!("{:>10}", format!("{}²", r.size));
            }
            println!();
            for (name, f) in lines.iter().take(9) {
                print!("{name:<22}");
                for r in &by_size {
                    print!("{:>10}", f(r));
                }
                println!();
            }
        }
    }
}
