//! `tetcast bench scale`: the balancing issue's simulation past this machine
//! (src/simulate). For the scene's mesh (and, with `--refine`, the mesh refined 1:8),
//! each frame of the camera sequence is traced once by the march's CPU twin; every
//! partition's counters follow from the trace, and every deal is played on them with the
//! renderer's own dealer and pool. The cost model turns each rank's work into time.
//!
//! 1. **Calibration and validation in one process**: `tetcast render --partitions P
//!    --balance … --frames …` for the `--calibrate-*` runs measures cast time against
//!    counters; the cast constants are fitted to the even frames and the prediction is
//!    checked on the odd ones (time), and the simulated imbalance on every frame
//!    against the measured one.
//! 2. **Validation under mpirun** (`--mpi-ranks`): α and β by ping-pong here, then
//!    `mpiexec -n R tetcast render` frames against the shared-node prediction.
//! 3. **Prediction** for `--ranks` up to 4096, on a cluster of ranks with a device each
//!    and a cited InfiniBand network (and this machine's α, β): imbalance, frame time by
//!    phase, speed-up against P = 1, compositing traffic and bytes fetched; a table,
//!    JSON and SVG plots.

use super::bench::load_scene;
use super::bench_balance::render_sequence;
use super::bench_scale_report::{in_process_table, mpi_table, plot, prediction_table, Plotted};
use anyhow::{bail, Context, Result};
use clap::Args;
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::time::Instant;
use tetcast::balance::Balance;
use tetcast::cache::Cache;
use tetcast::camera::sequence::{inside_near, parse_frames, sequence};
use tetcast::mesh::refine::refine;
use tetcast::simulate::cost::{
    CastCost, CastSample, CostModel, FrameTime, Network, Placement, SharedCores,
};
use tetcast::simulate::deal::{Casting, FrameWork};
use tetcast::simulate::sequence::{play_sequence, Deal, MeshPlays, PlaySpec, SimMesh};
use tetcast::topology::Topology;

#[derive(Debug, Args)]
pub struct ScaleArgs {
    /// The scene, MESH:CAMERA:TF.
    #[arg(
        long,
        value_name = "MESH:CAMERA:TF",
        default_value = "data/forebody.vtu:data/cam_fb.json:data/tf_fb.json"
    )]
    pub scene: String,
    /// Also simulate the mesh refined uniformly (every tet split into 8).
    #[arg(long)]
    pub refine: bool,
    /// Rank counts to predict.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "1,2,4,8,16,32,64,128,256,512,1024,2048,4096"
    )]
    pub ranks: Vec<usize>,
    /// Deals to predict: none, static:N, dynamic (the in-frame pool, as in one process)
    /// and dynamic-dealt (cast as dealt, as under mpirun).
    #[arg(long, value_delimiter = ',',
          default_value = "none,static:2,static:4,static:8,dynamic,dynamic-dealt",
          value_parser = |s: &str| s.parse::<Deal>())]
    pub deals: Vec<Deal>,
    /// The pool is played only up to this P (its bookkeeping grows with the tasks).
    #[arg(long, default_value = "256")]
    pub pool_max_ranks: usize,
    /// Image size (square).
    #[arg(long, default_value = "256")]
    pub size: u32,
    /// The camera sequence, as `render --frames` takes it.
    #[arg(long, default_value = "orbit:10,zoom:10")]
    pub frames: String,
    /// In-process runs that calibrate and validate the model: P values (P = 1 is
    /// always run).
    #[arg(long, value_delimiter = ',', default_value = "2,4,8")]
    pub calibrate_ranks: Vec<usize>,
    /// The deals of the calibration runs.
    #[arg(long, value_delimiter = ',', default_value = "none,static:4,dynamic",
          value_parser = |s: &str| s.parse::<Balance>())]
    pub calibrate_deals: Vec<Balance>,
    /// mpirun runs that validate the shared-node model: rank counts (`--mpi-ranks`
    /// alone: none).
    #[arg(long, value_delimiter = ',', default_value = "2,4", num_args = 0..)]
    pub mpi_ranks: Vec<usize>,
    /// Frames of the sequence each mpirun validation renders (indices).
    #[arg(long, value_delimiter = ',', default_value = "0,10,19")]
    pub mpi_frames: Vec<usize>,
    /// Take the model's constants from an earlier run's --json instead of calibrating
    /// (no in-process runs, no in-process validation): to predict other sizes or meshes
    /// with this device's constants.
    #[arg(long, value_name = "FILE", conflicts_with = "measured")]
    pub model: Option<PathBuf>,
    /// Keep the calibration runs' measured frames here: read them back when the file
    /// holds the same scene, size, sequence and runs, else measure and write them.
    #[arg(long, value_name = "FILE")]
    pub measured: Option<PathBuf>,
    /// Write everything as JSON here.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Write PREFIX-speedup.svg and PREFIX-imbalance.svg.
    #[arg(long, value_name = "PREFIX")]
    pub plot: Option<PathBuf>,
}

/// The networks predicted with: cited (the first is the plots'), and measured here when
/// MPI runs.
fn cited_networks() -> Vec<Network> {
    vec![
        Network {
            name: "EDR InfiniBand".into(),
            alpha: 1.0e-6,
            beta: 12.0e9,
            source: "100 Gb/s EDR: ~1 µs MPI half round trip and ~12 GB/s, the usual \
                 osu_latency / osu_bw figures for ConnectX-4/5 (link data rate 12.5 GB/s)"
                .into(),
        },
        Network {
            name: "40 GbE, OS bypass".into(),
            alpha: 1.93e-6,
            beta: 37.23e9 / 8.0,
            source: "NetPIPE 3.7.1 with Open MPI 1.8.1 over Cisco usNIC, 2×40 Gb/s VIC: 1.93 µs \
                 half round trip, 37.23 Gb/s (blogs.cisco.com/performance/mpi-over-40gb-ethernet)"
                .into(),
        },
    ]
}

/// One predicted (mesh, deal, P), averaged over the frames.
#[derive(Debug, Clone, Serialize)]
pub(super) struct Prediction {
    pub(super) mesh: String,
    pub(super) deal: String,
    pub(super) ranks: usize,
    pub(super) parts: usize,
    pub(super) network: String,
    pub(super) imbalance_steps: f64,
    pub(super) tet_steps_total: f64,
    pub(super) starts_total: f64,
    pub(super) time: FrameTime,
    pub(super) speedup: f64,
    /// Bytes of segments sent between ranks, and messages, per frame.
    pub(super) exchange_bytes: f64,
    pub(super) exchange_messages: f64,
    pub(super) bytes_fetched: f64,
    pub(super) frame_imbalance_steps: Vec<f64>,
}

/// One in-process validation run (measured against simulated).
#[derive(Debug, Clone, Serialize)]
pub(super) struct InProcessCheck {
    pub(super) ranks: usize,
    pub(super) deal: String,
    pub(super) measured_imbalance: f64,
    pub(super) simulated_imbalance: f64,
    pub(super) measured_steps: f64,
    pub(super) simulated_steps: f64,
    /// Held-out (odd) frames: measured and predicted cast seconds, summed.
    pub(super) measured_cast_seconds: f64,
    pub(super) predicted_cast_seconds: f64,
}

/// One mpirun validation frame.
#[derive(Debug, Clone, Serialize)]
pub(super) struct MpiCheck {
    pub(super) ranks: usize,
    pub(super) frame: usize,
    pub(super) measured_imbalance: f64,
    pub(super) simulated_imbalance: f64,
    pub(super) measured_seconds: f64,
    pub(super) predicted_seconds: f64,
}

/// Frames each mpirun validation launch renders after its warm-up (their median is
/// compared): a launch's first frame also allocates and compiles, which the in-process
/// frames of the fit mostly do not.
const MPI_REPEAT: usize = 3;

pub fn run(args: &ScaleArgs) -> Result<()> {
    if args.ranks.is_empty() || args.ranks.contains(&0) || args.size == 0 {
        bail!("--ranks and --size must be at least 1");
    }
    let legs = parse_frames(&args.frames).map_err(|e| anyhow::anyhow!(e))?;
    let scene = load_scene(&args.scene)?;
    let cpu = cpu_model();
    println!("cpu: {cpu}");
    let inside = inside_near(&scene.mesh, scene.camera.focal_point);
    let cameras = sequence(&scene.camera, &legs, inside);
    let cache = Cache::default_dir().map(Cache::new);
    let size = args.size;

    let mut meshes = vec![SimMesh {
        name: stem(&scene.mesh_path),
        mesh: scene.mesh.clone(),
        topology: scene.topology.clone(),
        field: scene.field.clone(),
    }];
    if args.refine {
        let start = Instant::now();
        let mesh = refine(&scene.mesh);
        let topology = Topology::build(&mesh);
        let field = mesh
            .default_field()
            .context("the refined mesh has no field")?
            .values
            .clone();
        eprintln!(
            "refined: {} tets in {:.1} s",
            mesh.tets.len(),
            start.elapsed().as_secs_f64()
        );
        meshes.push(SimMesh {
            name: format!("{} ×8", stem(&scene.mesh_path)),
            mesh,
            topology,
            field,
        });
    }

    // 1. Calibration runs in one process, measured.
    let scratch = std::env::temp_dir().join(format!("tetcast-bench-scale-{}", std::process::id()));
    std::fs::create_dir_all(&scratch).with_context(|| format!("creating {}", scratch.display()))?;
    let model_file = match &args.model {
        Some(path) => Some(read_model(path)?),
        None => None,
    };
    let mut calibration_runs = vec![(1, Balance::None)];
    for &p in &args.calibrate_ranks {
        for &b in &args.calibrate_deals {
            if p > 1 {
                calibration_runs.push((p, b));
            }
        }
    }
    if model_file.is_some() {
        calibration_runs.clear();
    }
    let key = serde_json::json!({
        "scene": args.scene,
        "size": size,
        "frames": args.frames,
        "runs": calibration_runs.iter().map(|(p, b)| format!("{p} {b}")).collect::<Vec<_>>(),
        "version": env!("CARGO_PKG_VERSION"),
    });
    let kept = args.measured.as_ref().and_then(|path| {
        let text = std::fs::read_to_string(path).ok()?;
        let kept: serde_json::Value = serde_json::from_str(&text).ok()?;
        (kept["key"] == key)
            .then(|| kept["runs"].as_array().cloned())
            .flatten()
    });
    let mut measured: Vec<(usize, Balance, Vec<serde_json::Value>)> = Vec::new();
    for (i, &(p, balance)) in calibration_runs.iter().enumerate() {
        let frames = match kept.as_ref().and_then(|runs| runs.get(i)) {
            Some(frames) => frames.as_array().cloned().unwrap_or_default(),
            None => render_in_process(args, &scratch, p, balance)?,
        };
        measured.push((p, balance, frames));
    }
    if kept.is_some() {
        eprintln!(
            "calibration runs read back from {}",
            args.measured.as_ref().unwrap().display()
        );
    } else if let Some(path) = &args.measured {
        let runs: Vec<&Vec<serde_json::Value>> = measured.iter().map(|(_, _, f)| f).collect();
        let json = serde_json::json!({ "key": key, "runs": runs });
        std::fs::write(path, serde_json::to_string(&json)?)
            .with_context(|| format!("writing {}", path.display()))?;
    }

    // The deals every mesh plays: the predictions', and (first mesh) the calibration's.
    let sim_start = Instant::now();
    let mut results: Vec<MeshPlays> = Vec::new();
    for (m, sim_mesh) in meshes.iter().enumerate() {
        let mut plays: Vec<PlaySpec> = Vec::new();
        for deal in &args.deals {
            for &p in &args.ranks {
                let pool_too_big = deal.casting == Casting::Pool
                    && deal.balance == Balance::Dynamic
                    && p > args.pool_max_ranks;
                let parts = p * deal.balance.parts_per_rank();
                if !pool_too_big && parts <= sim_mesh.mesh.tets.len() {
                    plays.push(PlaySpec {
                        deal: *deal,
                        ranks: p,
                    });
                }
            }
        }
        if m == 0 {
            for &(p, balance) in &calibration_runs {
                let deal = Deal {
                    balance,
                    casting: Casting::Pool,
                };
                let spec = PlaySpec { deal, ranks: p };
                if !plays.contains(&spec) {
                    plays.push(spec);
                }
            }
        }
        let progress = |line: String| {
            eprintln!("{line} ({:.1} s)", sim_start.elapsed().as_secs_f64());
        };
        let plays = play_sequence(
            sim_mesh,
            &scene.tf,
            &cameras,
            size,
            &plays,
            cache.as_ref(),
            &progress,
        )
        .with_context(|| format!("{}: partitioning", sim_mesh.name))?;
        results.push(plays);
    }
    eprintln!("simulated in {:.1} s", sim_start.elapsed().as_secs_f64());

    // 2. The cast constants: fitted to the even frames' measured times against the
    // same frames' simulated counts (steps and starts are the GPU's own: the checks
    // below; lane steps the GPU does not count).
    let calibrated: Vec<(usize, Balance, &[serde_json::Value], &[FrameWork])> = measured
        .iter()
        .map(|(p, balance, frames)| {
            let deal = Deal {
                balance: *balance,
                casting: Casting::Pool,
            };
            let played = results[0]
                .find(PlaySpec { deal, ranks: *p })
                .context("the calibration's deal was not played")?;
            Ok((*p, *balance, frames.as_slice(), played))
        })
        .collect::<Result<_>>()?;
    let mut fit_samples: Vec<CastSample> = Vec::new();
    for (_, _, frames, played) in &calibrated {
        for (f, frame) in frames.iter().enumerate().step_by(2) {
            let x = played[f].one_device_counts();
            fit_samples.push((x, frame["cast_seconds_total"].as_f64().unwrap_or(0.0)));
        }
    }
    let (cast, per_segment) = match model_file {
        Some(model) => model,
        None => (
            CastCost::fit(&fit_samples).context("no calibration frames to fit")?,
            composite_cost_per_segment(),
        ),
    };
    println!(
        "cast model ({} frames fitted): {:.3} ns/step, {:.3} ns/lane step, {:.3} µs/start, \
         {:.3} µs/face, {:.3} ms/task, {:.3} ms/list build; composite {:.1} ns/segment",
        fit_samples.len(),
        1e9 * cast.per_step,
        1e9 * cast.per_lane_step,
        1e6 * cast.per_start,
        1e6 * cast.per_face,
        1e3 * cast.per_task,
        1e3 * cast.per_list,
        1e9 * per_segment
    );

    // In-process validation: imbalance on every frame, time on the odd ones.
    let mut checks = Vec::new();
    for &(p, balance, frames, played) in &calibrated {
        let mean = |f: &dyn Fn(&serde_json::Value) -> f64| {
            frames.iter().map(f).sum::<f64>() / frames.len().max(1) as f64
        };
        let played_mean =
            |f: &dyn Fn(&FrameWork) -> f64| played.iter().map(f).sum::<f64>() / played.len() as f64;
        let held_out = |f: &dyn Fn(usize) -> f64| (1..frames.len()).step_by(2).map(f).sum::<f64>();
        let value = |k: usize, key: &str| frames[k][key].as_f64().unwrap_or(0.0);
        checks.push(InProcessCheck {
            ranks: p,
            deal: balance.to_string(),
            measured_imbalance: mean(&|f| f["imbalance_steps"].as_f64().unwrap_or(f64::NAN)),
            simulated_imbalance: played_mean(&FrameWork::imbalance_steps),
            measured_steps: mean(&|f| {
                f["tet_steps_total"].as_f64().unwrap_or(0.0)
                    - f["pilot_tet_steps"].as_f64().unwrap_or(0.0)
            }),
            simulated_steps: played_mean(&|f| f.total_steps() as f64),
            measured_cast_seconds: held_out(&|k| value(k, "cast_seconds_total")),
            predicted_cast_seconds: held_out(&|k| cast.seconds_of(&played[k].one_device_counts())),
        });
    }
    print!("{}", in_process_table(&checks));

    // 3. mpirun validation, with α and β measured here.
    let mut networks = cited_networks();
    let mut mpi_checks = Vec::new();
    let mut shared_node = None;
    match (super::bench_mpi::launcher(), args.mpi_ranks.is_empty()) {
        (_, true) => {}
        _ if !cfg!(feature = "mpi") => {
            println!(
                "mpirun validation: this tetcast is built without MPI (--features mpi), skipped"
            )
        }
        (None, false) => println!("mpirun validation: no mpiexec on the PATH, skipped"),
        (Some(mpiexec), false) => {
            let here = ping_pong(&mpiexec)?;
            println!(
                "ping-pong here: α = {:.2} µs, β = {:.2} GB/s",
                1e6 * here.alpha,
                here.beta / 1e9
            );
            let node = shared_cores(
                (&scene.mesh_path, &scene.tf_path),
                &cameras[0],
                size,
                &scratch,
            )?;
            println!(
                "lavapipe here: ×{:.2} on {} threads over one (frame 0, P = 1; median of 3 \
                 alternated runs of 3 frames each)",
                node.thread_speedup, node.cores
            );
            shared_node = Some(node);
            let model = CostModel {
                cast,
                per_segment,
                network: here.clone(),
            };
            for &r in &args.mpi_ranks {
                // One part per rank: both castings deal it alike.
                let whole = |casting| PlaySpec {
                    deal: Deal {
                        balance: Balance::None,
                        casting,
                    },
                    ranks: r,
                };
                let played = results[0]
                    .find(whole(Casting::AsDealt))
                    .or_else(|| results[0].find(whole(Casting::Pool)));
                let Some(played) = played else {
                    println!("mpirun -n {r}: not simulated (add {r} to --ranks)");
                    continue;
                };
                for &k in &args.mpi_frames {
                    let Some(camera) = cameras.get(k) else {
                        continue;
                    };
                    // Warm frames, as the in-process frames the model was fitted
                    // to: the median of MPI_REPEAT after a warm-up.
                    let frame = super::bench_mpi::mpi_frame(
                        &mpiexec,
                        r,
                        1,
                        Some(MPI_REPEAT),
                        (&scene.mesh_path, &scene.tf_path),
                        camera,
                        size,
                        &scratch,
                    )?;
                    let predicted = model.frame_time(&played[k], Placement::SharedNode(node));
                    mpi_checks.push(MpiCheck {
                        ranks: r,
                        frame: k,
                        measured_imbalance: frame.imbalance_steps,
                        simulated_imbalance: played[k].imbalance_steps(),
                        measured_seconds: frame.frame,
                        predicted_seconds: predicted.total,
                    });
                }
            }
            print!("{}", mpi_table(&mpi_checks));
            networks.push(here);
        }
    }

    // 4. Predictions on a cluster.
    let mut predictions = Vec::new();
    for result in &results {
        for network in &networks {
            let model = CostModel {
                cast,
                per_segment,
                network: network.clone(),
            };
            predictions.extend(predictions_of(result, &model, &args.deals));
        }
    }
    print!("{}", prediction_table(&predictions));
    if let Some(path) = &args.json {
        let json = serde_json::json!({
            "cpu": cpu,
            "size": size,
            "frames": args.frames,
            "cast_model": cast,
            "composite_seconds_per_segment": per_segment,
            "networks": networks,
            "in_process_checks": checks,
            "mpi_checks": mpi_checks,
            "shared_node": shared_node,
            "predictions": predictions,
        });
        std::fs::write(path, serde_json::to_string_pretty(&json)?)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    if let Some(prefix) = &args.plot {
        let network = &networks[0].name;
        for (suffix, svg) in [
            ("speedup", plot(&predictions, network, Plotted::Speedup)?),
            (
                "imbalance",
                plot(&predictions, network, Plotted::Imbalance)?,
            ),
        ] {
            let p = PathBuf::from(format!("{}-{suffix}.svg", prefix.display()));
            std::fs::write(&p, svg).with_context(|| format!("writing {}", p.display()))?;
            eprintln!("wrote {}", p.display());
        }
    }
    let _ = std::fs::remove_dir_all(&scratch);
    Ok(())
}

fn stem(path: &str) -> String {
    Path::new(path)
        .file_stem()
        .map_or(path.to_string(), |s| s.to_string_lossy().into_owned())
}

/// The CPU's model name, as /proc/cpuinfo gives it (every figure is this machine's).
fn cpu_model() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|text| {
            text.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split_once(':'))
                .map(|(_, v)| v.trim().to_string())
        })
        .unwrap_or_else(|| "unknown".into())
}

/// Renders the sequence in one process (`bench balance`'s way) and returns its
/// per-frame load stats.
fn render_in_process(
    args: &ScaleArgs,
    scratch: &Path,
    ranks: usize,
    balance: Balance,
) -> Result<Vec<serde_json::Value>> {
    let scene: [&str; 3] = args
        .scene
        .split(':')
        .collect::<Vec<_>>()
        .try_into()
        .map_err(|_| anyhow::anyhow!("--scene: expected MESH:CAMERA:TF"))?;
    let stats = render_sequence(scene, args.size, ranks, balance, &args.frames, scratch)
        .with_context(|| format!("P = {ranks}, --balance {balance}"))?;
    let frames = stats["frames"].as_array().cloned().unwrap_or_default();
    eprintln!(
        "measured P={ranks} {balance}: {} frames, imbalance {:.1} %",
        frames.len(),
        100.0 * stats["imbalance_steps"].as_f64().unwrap_or(f64::NAN)
    );
    Ok(frames)
}

/// The cast constants and composite cost of an earlier run's --json.
fn read_model(path: &Path) -> Result<(CastCost, f64)> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let json: serde_json::Value =
        serde_json::from_str(&text).with_context(|| format!("{}: not JSON", path.display()))?;
    let cast: CastCost = serde_json::from_value(json["cast_model"].clone()).with_context(|| {
        format!(
            "{}: no \"cast_model\" with the five constants",
            path.display()
        )
    })?;
    let per_segment = json["composite_seconds_per_segment"]
        .as_f64()
        .with_context(|| format!("{}: no \"composite_seconds_per_segment\"", path.display()))?;
    Ok((cast, per_segment))
}

/// α and β measured here: `mpiexec -n 2 tetcast bench pingpong`.
fn ping_pong(mpiexec: &Path) -> Result<Network> {
    let exe = std::env::current_exe().context("finding this binary")?;
    let output = std::process::Command::new(mpiexec)
        .args(["-n", "2"])
        .arg(&exe)
        .args(["bench", "pingpong"])
        .output()
        .with_context(|| format!("running {}", mpiexec.display()))?;
    if !output.status.success() {
        bail!(
            "{} -n 2 tetcast bench pingpong failed: {}",
            mpiexec.display(),
            String::from_utf8_lossy(&output.stderr)
        );
    }
    let json: serde_json::Value =
        serde_json::from_slice(&output.stdout).context("tetcast bench pingpong: not JSON")?;
    Ok(Network {
        name: "this machine (MPICH, shared memory)".into(),
        alpha: json["alpha"].as_f64().context("no alpha")?,
        beta: json["beta"].as_f64().context("no beta")?,
        source: "ping-pong here, mpiexec -n 2".into(),
    })
}

/// Seconds per segment to sort by pixel and depth and composite: timed on synthetic
/// segments (1 M over a 256² image, random depths), median of 3.
fn composite_cost_per_segment() -> f64 {
    use tetcast::gpu::renderer::RaySegment;
    let (width, height, count) = (256u32, 256u32, 1usize << 20);
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    let segments: Vec<RaySegment> = (0..count)
        .map(|_| {
            let r = next();
            let t = (r >> 40) as f32 / (1u64 << 24) as f32;
            RaySegment {
                pixel: (r % (width * height) as u64) as u32,
                part: (r >> 20) as u32 % 64,
                t_in: t,
                t_out: t + 0.01,
                rgba: [0.1, 0.1, 0.1, 0.2],
            }
        })
        .collect();
    let mut times: Vec<f64> = (0..3)
        .map(|_| {
            let mut s = segments.clone();
            let start = Instant::now();
            tetcast::composite::sort_segments(&mut s);
            let image = tetcast::composite::composite_sorted_image(width, height, &s);
            std::hint::black_box(image);
            start.elapsed().as_secs_f64()
        })
        .collect();
    times.sort_by(f64::total_cmp);
    times[1] / count as f64
}

/// Each of `deals` at each P, on `model`'s network, speed-up against P = 1 `none`.
fn predictions_of(result: &MeshPlays, model: &CostModel, deals: &[Deal]) -> Vec<Prediction> {
    let mean_time = |frames: &[FrameWork]| {
        FrameTime::mean(
            frames
                .iter()
                .map(|f| model.frame_time(f, Placement::Cluster)),
        )
    };
    // One part on one rank.
    let base = result
        .plays
        .iter()
        .find(|(s, _)| s.ranks == 1 && s.deal.balance == Balance::None)
        .map(|(_, frames)| mean_time(frames).total);
    let mut out = Vec::new();
    for (spec, frames) in &result.plays {
        if !deals.contains(&spec.deal) {
            continue;
        }
        let n = frames.len() as f64;
        let mean = |f: &dyn Fn(&FrameWork) -> f64| frames.iter().map(f).sum::<f64>() / n;
        let time = mean_time(frames);
        out.push(Prediction {
            mesh: result.mesh.clone(),
            deal: spec.deal.name(),
            ranks: spec.ranks,
            parts: frames.first().map_or(0, |f| f.parts),
            network: model.network.name.clone(),
            imbalance_steps: mean(&FrameWork::imbalance_steps),
            tet_steps_total: mean(&|f| f.total_steps() as f64),
            starts_total: mean(&|f| f.ranks.iter().map(|r| r.starts as f64).sum()),
            speedup: base.map_or(f64::NAN, |b| b / time.total),
            time,
            exchange_bytes: mean(&|f| {
                f.ranks
                    .iter()
                    .map(|r| (r.segments_sent * tetcast::simulate::cost::SEGMENT_BYTES) as f64)
                    .sum()
            }),
            exchange_messages: mean(&|f| f.ranks.iter().map(|r| r.messages_sent as f64).sum()),
            bytes_fetched: mean(&|f| f.ranks.iter().map(|r| r.bytes_fetched as f64).sum()),
            frame_imbalance_steps: frames.iter().map(FrameWork::imbalance_steps).collect(),
        });
    }
    out
}

/// This node's cores and lavapipe's speed-up on all of them over one thread: frame 0 at
/// P = 1, one thread and all threads alternated three times, medians compared. The
/// shared-node model of the mpirun validation needs it (src/simulate/cost.rs).
fn shared_cores(
    scene: (&str, &str),
    camera: &tetcast::camera::Camera,
    size: u32,
    scratch: &std::path::Path,
) -> Result<SharedCores> {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    if cores == 1 {
        return Ok(SharedCores {
            cores,
            thread_speedup: 1.0,
        });
    }
    let (mut one, mut all) = (Vec::new(), Vec::new());
    for _ in 0..3 {
        one.push(super::bench_mpi::threaded_frame(
            1, scene, camera, size, 3, scratch,
        )?);
        all.push(super::bench_mpi::threaded_frame(
            cores, scene, camera, size, 3, scratch,
        )?);
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    Ok(SharedCores {
        cores,
        thread_speedup: median(&mut one) / median(&mut all),
    })
}
