//! `tetcast bench distributed`: the paper's Tables 1–3 (Ma 1996, §4) for tetcast, in one
//! process. For each mesh and each P, the mesh is partitioned (METIS) and rendered over
//! the 10-frame orbit (src/camera `orbit_frames`) with P parts on one device; per stage
//! the mean over the frames of the slowest part (the time P ranks would take) and of
//! the parts' mean, the load imbalance 1 − avg / max from tet steps (noise-free) and from
//! time, and the ray-casting overhead k_o (tet steps and starts relative to P = 1).
//!
//! The parts run one after another on one device, so the stage times are each part's
//! own (its submits waited on), not concurrent ranks'; delivery is 0 in one process.
//! The same tables follow for `mpiexec -n R tetcast render … --stats` where it fits
//! (`--mpi-ranks`; src/cli/bench_mpi.rs), each frame a launch: its stages are the ranks'
//! own, run concurrently, and delivery is the segments' all-to-all.

use super::bench_mpi::{launcher, mpi_frame, MpiFrame};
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
    /// Each way of skipping work on and off: ms per frame, tet steps, PSNR against the
    /// reference (empty-space skipping, early ray termination).
    Skip(super::bench_skip::SkipArgs),
    /// Run time against error: each integrator over its knob, against the f64
    /// reference (table, JSON, log-log SVG), with VTK's points from benches/peers.
    Accuracy(super::bench_accuracy::AccuracyArgs),
    /// Load balancing over P ranks in one process: one part per rank, the paper's
    /// static n·p deal and dynamic balancing, over an orbit and a zoom (imbalance, work
    /// against P = 1, the fit of k_o and k_l, and plots like the paper's Figures 8–9).
    Balance(super::bench_balance::BalanceArgs),
    /// Past this machine by simulation: traces the sequence once, plays every deal for
    /// P up to 4096 on the counters, fits the time model to measured in-process frames,
    /// validates it (in process and under mpirun) and predicts time, imbalance and
    /// compositing traffic on a cluster (table, JSON, SVG).
    Scale(super::bench_scale::ScaleArgs),
    /// MPI ping-pong between ranks 0 and 1 (run under `mpiexec -n 2`): prints the
    /// latency α and bandwidth β as JSON. `bench scale` runs it.
    #[command(hide = true)]
    Pingpong,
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
    /// MPI rows: `auto` (the P of --parts from 2 to twice the cores, when an MPI
    /// launcher is found and the binary has the `mpi` feature), `none`, or rank counts.
    #[arg(long, default_value = "auto")]
    pub mpi_ranks: String,
    /// MPI rows: `render --send-chunks` values, one row each (1 = every segment sent
    /// after casting; more = sent band by band while casting goes on). Each orbit frame
    /// runs every value in turn, so that they share the machine's drift.
    #[arg(long, value_delimiter = ',', default_value = "1", value_parser = clap::value_parser!(u32).range(1..=4096))]
    pub send_chunks: Vec<u32>,
    /// Write the results as JSON here.
    #[arg(long)]
    pub json: Option<PathBuf>,
}

/// The rank counts of the MPI rows (`spec`: none, auto — the `candidates` from 2 to
/// twice the cores — or a list) and the launcher, or why there are none.
pub(super) fn mpi_plan(spec: &str, candidates: &[usize]) -> Result<(Vec<usize>, Option<PathBuf>)> {
    let ranks: Vec<usize> = match spec {
        "none" => return Ok((Vec::new(), None)),
        "auto" => {
            let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
            let fits = |p: &&usize| (2..=2 * cores).contains(*p);
            let ranks: Vec<usize> = candidates.iter().filter(fits).copied().collect();
            if !cfg!(feature = "mpi") || launcher().is_none() {
                println!("MPI rows: none (no mpiexec found, or built without the mpi feature)");
                return Ok((Vec::new(), None));
            }
            ranks
        }
        list => list
            .split(',')
            .map(|r| match r.trim().parse::<usize>() {
                Ok(n) if n >= 2 => Ok(n),
                _ => bail!("--mpi-ranks: \"{r}\" is not a rank count of 2 or more"),
            })
            .collect::<Result<_>>()?,
    };
    if !ranks.is_empty() && !cfg!(feature = "mpi") {
        bail!("--mpi-ranks: this tetcast was built without the mpi feature");
    }
    let mpiexec = launcher();
    if !ranks.is_empty() && mpiexec.is_none() {
        bail!("--mpi-ranks: no mpiexec on the PATH (Debian: apt install mpich)");
    }
    Ok((ranks, mpiexec))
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
        BenchCommand::Skip(args) => super::bench_skip::run(args),
        BenchCommand::Accuracy(args) => super::bench_accuracy::run(args),
        BenchCommand::Balance(args) => super::bench_balance::run(args),
        BenchCommand::Scale(args) => super::bench_scale::run(args),
        BenchCommand::Pingpong => ping_pong(),
    }
}

/// One row of the tables: a mesh, a P, an image size, averaged over the orbit.
#[derive(Debug, Clone, Serialize)]
struct Row {
    mesh: String,
    /// "in-process" (P parts on one device) or "mpi" (P ranks under mpiexec).
    mode: &'static str,
    parts: usize,
    size: u32,
    /// Where the segments were composited ("gpu", or "cpu" for any frame on the host).
    composite: &'static str,
    /// MPI rows: the chunks each rank's segments were sent in (`render --send-chunks`).
    send_chunks: Option<u32>,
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

/// A bench scene: the mesh with its default field, topology, TF and camera.
pub(super) struct Scene {
    pub mesh_path: String,
    pub tf_path: String,
    pub mesh: tetcast::mesh::TetMesh,
    pub topology: Topology,
    pub field: Vec<f64>,
    pub tf: tetcast::transfer::TransferFunction,
    pub camera: Camera,
}

/// Loads `MESH:CAMERA:TF` (the TF in the field's units, d0 = 1).
pub(super) fn load_scene(scene: &str) -> Result<Scene> {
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
    Ok(Scene {
        mesh_path: mesh_path.to_string(),
        tf_path: tf_path.to_string(),
        field: field.values.clone(),
        mesh,
        topology,
        tf,
        camera,
    })
}

/// `scenes`, or the shipped cube and forebody when none is given.
pub(super) fn scenes_or_default(scenes: &[String]) -> Vec<String> {
    if scenes.is_empty() {
        vec![
            "data/cube.vtu:data/cam_cube.json:data/tf_cube.json".into(),
            "data/forebody.vtu:data/cam_fb.json:data/tf_fb.json".into(),
        ]
    } else {
        scenes.to_vec()
    }
}

/// The device a bench runs on (named on stdout, so that every table says where it came
/// from).
pub(super) fn bench_context() -> Result<GpuContext> {
    ensure_runtime_dir();
    let ctx = GpuContext::new(None).context("no usable Vulkan adapter")?;
    println!("adapter: {}", ctx.describe());
    Ok(ctx)
}

fn distributed(args: &DistributedArgs) -> Result<()> {
    if args.parts.is_empty() || args.sizes.is_empty() || args.frames == 0 {
        bail!("--parts, --sizes and --frames need at least one value each");
    }
    let (mpi_ranks, mpiexec) = mpi_plan(&args.mpi_ranks, &args.parts)?;
    let ctx = bench_context()?;
    let scenes = scenes_or_default(&args.scenes);
    let mut rows = Vec::new();
    for scene in &scenes {
        let Scene {
            mesh_path,
            tf_path,
            mesh,
            topology,
            field,
            tf,
            camera,
        } = load_scene(scene)?;
        let (mesh_path, tf_path) = (mesh_path.as_str(), tf_path.as_str());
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
            let mut renderer =
                PartitionedRenderer::new(ctx.clone(), &mesh, &topology, &field, &tf, &parts)?;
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
                        mode: "in-process",
                        parts: p,
                        size,
                        composite: if s.gpu_composite { "gpu" } else { "cpu" },
                        send_chunks: None,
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
        if let Some(mpiexec) = &mpiexec {
            for &ranks in &mpi_ranks {
                let size = args.sizes[0];
                let scene = MpiScene {
                    mpiexec,
                    mesh: mesh_path,
                    tf: tf_path,
                    size,
                };
                for row in mpi_rows(&scene, ranks, &args.send_chunks, &cameras, base)? {
                    eprintln!(
                        "{mesh_path} mpiexec -n {ranks} {size}², {} send chunks: frame \
                         {:.3} s, cast max {:.3} s, imbalance {:.1} % (steps)",
                        row.send_chunks.unwrap_or(1),
                        row.frame,
                        row.ray_casting_max,
                        100.0 * row.imbalance_steps
                    );
                    rows.push(row);
                }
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

/// What every MPI frame of one scene shares.
struct MpiScene<'a> {
    mpiexec: &'a std::path::Path,
    mesh: &'a str,
    tf: &'a str,
    size: u32,
}

/// The means over the orbit of `mpiexec -n ranks` frames, one row per send-chunks
/// value; overheads against the in-process P = 1 (`base`: tet steps, starts,
/// view-dependent prep + casting).
fn mpi_rows(
    scene: &MpiScene,
    ranks: usize,
    send_chunks: &[u32],
    cameras: &[Camera],
    base: Option<(f64, f64, f64)>,
) -> Result<Vec<Row>> {
    let scratch = std::env::temp_dir().join(format!("tetcast-bench-mpi-{}", std::process::id()));
    std::fs::create_dir_all(&scratch).with_context(|| format!("making {}", scratch.display()))?;
    // frames[k][c]: chunk value k, camera c; the values take turns on each camera.
    let mut frames: Vec<Vec<MpiFrame>> = vec![Vec::new(); send_chunks.len()];
    for camera in cameras {
        for (k, &chunks) in send_chunks.iter().enumerate() {
            let frame = mpi_frame(
                scene.mpiexec,
                ranks,
                chunks,
                None,
                (scene.mesh, scene.tf),
                camera,
                scene.size,
                &scratch,
            )?;
            frames[k].push(frame);
        }
    }
    let _ = std::fs::remove_dir_all(&scratch);
    let rows = frames
        .iter()
        .zip(send_chunks)
        .map(|(frames, &chunks)| {
            let avg = |f: fn(&MpiFrame) -> f64| mean(&frames.iter().map(f).collect::<Vec<_>>());
            let mut row = Row {
                mesh: scene.mesh.to_string(),
                mode: "mpi",
                parts: ranks,
                size: scene.size,
                composite: "cpu",
                send_chunks: Some(chunks),
                view_indep_prep: avg(|f| f.view_indep_prep),
                view_dep_prep_max: avg(|f| f.view_dep_prep_max),
                view_dep_prep_mean: avg(|f| f.view_dep_prep_mean),
                ray_casting_max: avg(|f| f.ray_casting_max),
                ray_casting_mean: avg(|f| f.ray_casting_mean),
                segment_deliver: avg(|f| f.segment_deliver),
                segment_sort: avg(|f| f.segment_sort),
                segment_merge: avg(|f| f.segment_merge),
                frame: avg(|f| f.frame),
                imbalance_steps: avg(|f| f.imbalance_steps),
                imbalance_time: avg(|f| f.imbalance_time),
                tet_steps: avg(|f| f.tet_steps),
                starts: avg(|f| f.starts),
                segments: avg(|f| f.segments),
                overhead_steps: None,
                overhead_starts: None,
                overhead_time: None,
            };
            if let Some((steps, starts, time)) = base {
                row.overhead_steps = Some(row.tet_steps / steps - 1.0);
                row.overhead_starts = Some(row.starts / starts - 1.0);
                let work = ranks as f64 * (row.view_dep_prep_mean + row.ray_casting_mean);
                row.overhead_time = Some(work / time - 1.0);
            }
            row
        })
        .collect();
    Ok(rows)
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
    let lines: [TableLine; 14] = [
        ("frame", |r| format!("{:.3}", r.frame)),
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
        let mpi: Vec<&Row> = rows
            .iter()
            .filter(|r| r.mesh == mesh && r.mode == "mpi")
            .collect();
        if !mpi.is_empty() {
            println!("\n{mesh} under mpiexec, {first_size}² image, seconds per frame");
            print!("{:<22}", "ranks");
            for r in &mpi {
                print!("{:>10}", r.parts);
            }
            println!();
            print!("{:<22}", "send chunks");
            for r in &mpi {
                print!("{:>10}", r.send_chunks.unwrap_or(1));
            }
            println!();
            for (name, f) in &lines {
                print!("{name:<22}");
                for r in &mpi {
                    print!("{:>10}", f(r));
                }
                println!();
            }
        }
        let table: Vec<&Row> = rows
            .iter()
            .filter(|r| r.mesh == mesh && r.size == first_size && r.mode == "in-process")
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
            .filter(|r| r.mesh == mesh && r.mode == "in-process")
            .map(|r| r.parts)
            .max()
            .unwrap_or(1);
        let by_size: Vec<&Row> = rows
            .iter()
            .filter(|r| r.mesh == mesh && r.parts == largest && r.mode == "in-process")
            .collect();
        if by_size.len() > 1 {
            println!("\n{mesh}, {largest} parts, by image size");
            print!("{:<22}", "size");
            for r in &by_size {
                print!("{:>10}", format!("{}²", r.size));
            }
            println!();
            for (name, f) in lines.iter().take(10) {
                print!("{name:<22}");
                for r in &by_size {
                    print!("{:>10}", f(r));
                }
                println!();
            }
        }
    }
}

/// `bench pingpong`: rank 0 prints the fit as JSON.
#[cfg(feature = "mpi")]
fn ping_pong() -> Result<()> {
    use mpi::traits::Communicator;
    let universe = mpi::initialize().context("MPI was initialised twice")?;
    let world = universe.world();
    if world.size() < 2 {
        bail!("bench pingpong needs two ranks: mpiexec -n 2 tetcast bench pingpong");
    }
    if let Some(fit) = tetcast::dist::pingpong::ping_pong(&world, 1000) {
        println!("{}", serde_json::to_string(&fit)?);
    }
    Ok(())
}

#[cfg(not(feature = "mpi"))]
fn ping_pong() -> Result<()> {
    bail!("bench pingpong needs MPI: build with --features mpi")
}
