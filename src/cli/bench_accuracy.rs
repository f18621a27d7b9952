//! `tetcast bench accuracy`: run time against error. For each scene and size, every GPU
//! integrator over a sweep of its knob — `exact` (no knob), `fixed` over `--dt-scales`
//! `adaptive` over `--adaptive-scales` and `preintegrated` over `--table-sizes` — in ms
//! per frame and error against the f64 reference (RMSE, max abs, PSNR), as a
//! table, JSON, and a log-log SVG plot of time against RMSE. With `--peers DIR`, VTK's
//! points from `benches/peers/run.sh` (its `DIR/<mesh>-<W>x<H>/summary.json`) join the
//! table and the plot, so that both frontiers are drawn from one run's files.
//!
//! Frames: default settings (termination 0.999), the integrators taking turns frame by
//! frame after a warm-up each, the median reported. The reference integrates to the end.

use super::bench::{load_scene, Scene};
use super::plot::{draw_error, draw_legend, line_with_points};
use anyhow::{bail, Context, Result};
use clap::Args;
use plotters::prelude::*;
use serde::Serialize;
use std::path::{Path, PathBuf};
use tetcast::film::compare;
use tetcast::gpu::device::GpuContext;
use tetcast::gpu::renderer::{GpuRenderOptions, GpuRenderer};
use tetcast::gpu::twin::Integrator;
use tetcast::reference::RenderOptions;
use tetcast::stats::median;

#[derive(Debug, Args)]
pub struct AccuracyArgs {
    /// Scenes as MESH:CAMERA:TF (default: the shipped cube and forebody in data/).
    #[arg(long = "scene", value_name = "MESH:CAMERA:TF")]
    pub scenes: Vec<String>,
    /// Image sizes (square).
    #[arg(long, value_delimiter = ',', default_value = "256,512")]
    pub sizes: Vec<u32>,
    /// Timed frames per configuration (after one warm-up each); the median is reported.
    #[arg(long, default_value = "3")]
    pub frames: usize,
    /// The `fixed` integrator's knob: multiples of the paper's Δt (below about 0.25 it
    /// stops aliasing the forebody's TF and converges).
    #[arg(long, value_delimiter = ',', default_value = "0.1,0.25,0.5,1,2,4")]
    pub dt_scales: Vec<f32>,
    /// The `adaptive` integrator's knob (`--dt-scale`): multiples of its error bound per
    /// step.
    #[arg(long, value_delimiter = ',', default_value = "0.1,0.3,1,3,10,30")]
    pub adaptive_scales: Vec<f32>,
    /// The `preintegrated` integrator's knob (`--table-size`): samples per scalar axis
    /// of its table.
    #[arg(long, value_delimiter = ',', default_value = "32,64,128,256")]
    pub table_sizes: Vec<u32>,
    /// `exact` also at these image sample distances K (`render
    /// --image-sample-distance`: a ray per K × K pixels, interpolated), where they
    /// divide the size.
    #[arg(long, value_delimiter = ',', default_value = "2,4,8")]
    pub image_sample_distances: Vec<u32>,
    /// VTK's points: the output folder of benches/peers/run.sh (default target/peers when
    /// it holds the scene's summary).
    #[arg(long, value_name = "DIR")]
    pub peers: Option<PathBuf>,
    /// Write the rows as JSON here.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Write the log-log plot of time against RMSE here (.svg).
    #[arg(long)]
    pub plot: Option<PathBuf>,
}

/// One point of the frontier.
#[derive(Debug, Clone, Serialize)]
struct AccuracyRow {
    mesh: String,
    size: u32,
    /// "tetcast exact", "tetcast fixed", "tetcast adaptive", "tetcast preintegrated", or
    /// "VTK <mapper> (<integrator>)".
    method: String,
    /// `fixed`'s and `adaptive`'s dt-scale, `preintegrated`'s table size, the image
    /// sample distance of "a ray per K² pixels"; `null` for a method without a knob.
    knob: Option<f64>,
    ms_per_frame: f64,
    rmse: f64,
    max_abs: f64,
    psnr_db: f64,
    /// Rays that stopped at the step cap (tetcast; `null` for VTK).
    step_cap_hits: Option<u64>,
}

pub fn run(args: &AccuracyArgs) -> Result<()> {
    if args.frames == 0 || args.sizes.is_empty() || args.sizes.contains(&0) {
        bail!("--frames and --sizes must be at least 1");
    }
    for (flag, knobs) in [
        ("--dt-scales", &args.dt_scales),
        ("--adaptive-scales", &args.adaptive_scales),
    ] {
        if let Some(k) = knobs.iter().find(|k| !(**k > 0.0 && k.is_finite())) {
            bail!("{flag}: {k} is not a positive number");
        }
    }
    for &n in &args.table_sizes {
        super::integrator_flags::integrator_of(
            super::integrator_flags::IntegratorArg::Preintegrated,
            None,
            Some(n),
        )
        .context("--table-sizes")?;
    }
    if let Some(path) = &args.plot {
        if path.extension().and_then(|e| e.to_str()) != Some("svg") {
            bail!(
                "--plot {}: the plot is SVG, so the name must end in .svg",
                path.display()
            );
        }
    }
    let ctx = super::bench::bench_context()?;
    let scenes = super::bench::scenes_or_default(&args.scenes);
    let mut rows = Vec::new();
    for scene in &scenes {
        let s = load_scene(scene)?;
        let mesh_name = scene.split(':').next().unwrap_or(scene).to_string();
        for &size in &args.sizes {
            rows.extend(bench_size(&ctx, &mesh_name, &s, size, args)?);
            let peers = args
                .peers
                .clone()
                .unwrap_or_else(|| PathBuf::from("target/peers"));
            let summary = peer_summary(&peers, &mesh_name, size);
            if summary.exists() || args.peers.is_some() {
                rows.extend(peer_rows(&summary, &mesh_name, size)?);
            }
        }
    }
    print_table(&rows);
    if let Some(path) = &args.json {
        std::fs::write(path, serde_json::to_string_pretty(&rows)?)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    if let Some(path) = &args.plot {
        let svg = plot(&rows)?;
        std::fs::write(path, svg).with_context(|| format!("writing {}", path.display()))?;
        println!("wrote {}", path.display());
    }
    Ok(())
}

/// Every integrator and knob of one scene at one size.
fn bench_size(
    ctx: &GpuContext,
    mesh_name: &str,
    s: &Scene,
    size: u32,
    args: &AccuracyArgs,
) -> Result<Vec<AccuracyRow>> {
    eprintln!("{mesh_name}: the f64 reference at {size}²");
    let (reference, _) = tetcast::reference::render(
        &s.mesh,
        &s.topology,
        &s.field,
        &s.tf,
        &s.camera,
        &RenderOptions::new(size, size),
    );
    let mut renderer = GpuRenderer::new(ctx.clone(), &s.mesh, &s.topology, &s.field, &s.tf)?;
    // (method, knob, integrator, image sample distance)
    let mut configs = vec![("tetcast exact", None, Integrator::Exact, 1)];
    for &k in &args.image_sample_distances {
        if k > 1 && size % k == 0 {
            configs.push((
                "tetcast exact, a ray per K² pixels",
                Some(k as f32),
                Integrator::Exact,
                k,
            ));
        }
    }
    for &k in &args.dt_scales {
        configs.push((
            "tetcast fixed",
            Some(k),
            Integrator::Fixed { dt_scale: k },
            1,
        ));
    }
    for &k in &args.adaptive_scales {
        configs.push((
            "tetcast adaptive",
            Some(k),
            Integrator::Adaptive { dt_scale: k },
            1,
        ));
    }
    for &n in &args.table_sizes {
        configs.push((
            "tetcast preintegrated",
            Some(n as f32),
            Integrator::Preintegrated { size: n },
            1,
        ));
    }
    let mut seconds = vec![Vec::new(); configs.len()];
    let mut last = vec![None; configs.len()];
    // The configurations take turns frame by frame, but each table size of
    // `preintegrated` runs its frames together: its table is built once (in the
    // warm-up), as a TF change builds it, and not again for every frame.
    let mut groups: Vec<Vec<usize>> = vec![Vec::new()];
    for (k, &(_, _, integrator, _)) in configs.iter().enumerate() {
        match integrator {
            Integrator::Preintegrated { .. } => groups.push(vec![k]),
            _ => groups[0].push(k),
        }
    }
    for group in &groups {
        for round in 0..=args.frames {
            for &k in group {
                let options = GpuRenderOptions {
                    integrator: configs[k].2,
                    ..GpuRenderOptions::default()
                };
                let isd = configs[k].3;
                let (image, stats) =
                    renderer.render(&s.camera, size / isd, size / isd, &options)?;
                // A ray per isd² pixels: interpolated to every pixel, inside the frame.
                let start = std::time::Instant::now();
                let image = tetcast::film::upsample(&image, isd);
                let frame = stats.seconds.frame + start.elapsed().as_secs_f64();
                if round > 0 {
                    seconds[k].push(frame);
                }
                last[k] = Some((image, stats.step_cap_hits));
            }
        }
    }
    let last: Vec<_> = last.into_iter().map(|l| l.expect("rendered")).collect();
    Ok(configs
        .iter()
        .zip(&seconds)
        .zip(&last)
        .map(|((&(method, knob, _, _), secs), (image, cap_hits))| {
            let diff = compare(image, &reference).expect("same size");
            AccuracyRow {
                mesh: mesh_name.to_string(),
                size,
                method: method.to_string(),
                knob: knob.map(f64::from),
                ms_per_frame: 1e3 * median(secs).unwrap_or(f64::NAN),
                rmse: diff.rmse,
                max_abs: diff.max_abs,
                psnr_db: diff.psnr_db,
                step_cap_hits: Some(*cap_hits),
            }
        })
        .collect())
}

/// benches/peers/run.sh's summary of `mesh` (its file stem names the folder) at `size`².
fn peer_summary(dir: &Path, mesh: &str, size: u32) -> PathBuf {
    let stem = Path::new(mesh)
        .file_stem()
        .map_or_else(|| mesh.to_string(), |s| s.to_string_lossy().to_string());
    dir.join(format!("{stem}-{size}x{size}"))
        .join("summary.json")
}

/// VTK's rows from a peers summary: each mapper's median frame and its comparison with
/// tetcast's reference (the script's own, made in its run).
fn peer_rows(path: &Path, mesh: &str, size: u32) -> Result<Vec<AccuracyRow>> {
    let text = std::fs::read_to_string(path).with_context(|| {
        format!(
            "{}: no peers summary (run benches/peers/run.sh)",
            path.display()
        )
    })?;
    let summary: serde_json::Value =
        serde_json::from_str(&text).with_context(|| format!("{}: not JSON", path.display()))?;
    let mappers = summary["vtk"]
        .as_array()
        .with_context(|| format!("{}: no \"vtk\" list", path.display()))?;
    let number = |v: &serde_json::Value, what: &str| {
        v.as_f64()
            .with_context(|| format!("{}: \"{what}\" is not a number", path.display()))
    };
    mappers
        .iter()
        .map(|m| {
            Ok(AccuracyRow {
                mesh: mesh.to_string(),
                size,
                method: format!(
                    "VTK {} ({})",
                    m["mapper"].as_str().unwrap_or("?"),
                    m["integrator"].as_str().unwrap_or("?")
                ),
                knob: None,
                ms_per_frame: 1e3 * number(&m["median_s"], "median_s")?,
                rmse: number(&m["compare"]["rmse"], "compare.rmse")?,
                max_abs: number(&m["compare"]["max_abs"], "compare.max_abs")?,
                psnr_db: m["compare"]["psnr_db"].as_f64().unwrap_or(f64::INFINITY),
                step_cap_hits: None,
            })
        })
        .collect()
}

fn print_table(rows: &[AccuracyRow]) {
    println!(
        "\n{:<20} {:>5} {:<36} {:>6} {:>10} {:>10} {:>9} {:>8}",
        "mesh", "size", "method", "knob", "ms/frame", "RMSE", "max abs", "PSNR dB"
    );
    for r in rows {
        println!(
            "{:<20} {:>5} {:<36} {:>6} {:>10.1} {:>10.2e} {:>9.1e} {:>8.2}",
            r.mesh,
            r.size,
            r.method,
            r.knob.map_or("-".to_string(), |k| format!("{k}")),
            r.ms_per_frame,
            r.rmse,
            r.max_abs,
            r.psnr_db
        );
    }
}

/// One log-log panel (ms per frame against RMSE) per scene and size, a series per method.
fn plot(rows: &[AccuracyRow]) -> Result<String> {
    let mut panels: Vec<(String, u32)> = Vec::new();
    for r in rows {
        if !panels.contains(&(r.mesh.clone(), r.size)) {
            panels.push((r.mesh.clone(), r.size));
        }
    }
    let mut out = String::new();
    {
        let height = 360 * panels.len().max(1) as u32;
        let root = SVGBackend::with_string(&mut out, (720, height)).into_drawing_area();
        root.fill(&WHITE).map_err(draw_error)?;
        for (area, (mesh, size)) in root
            .split_evenly((panels.len().max(1), 1))
            .iter()
            .zip(&panels)
        {
            let points: Vec<&AccuracyRow> = rows
                .iter()
                .filter(|r| &r.mesh == mesh && r.size == *size && r.rmse > 0.0)
                .collect();
            let span = |values: Vec<f64>| {
                let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
                let hi = values.iter().copied().fold(0.0, f64::max);
                (lo / 2.0)..(hi * 2.0)
            };
            let x = span(points.iter().map(|r| r.ms_per_frame).collect());
            let y = span(points.iter().map(|r| r.rmse).collect());
            let mut chart = ChartBuilder::on(area)
                .caption(
                    format!("{mesh}, {size}²: time against error"),
                    ("sans-serif", 16),
                )
                .margin(12)
                .x_label_area_size(36)
                .y_label_area_size(60)
                .build_cartesian_2d(x.log_scale(), y.log_scale())
                .map_err(draw_error)?;
            chart
                .configure_mesh()
                .x_desc("ms per frame")
                .y_desc("RMSE against the f64 reference")
                .draw()
                .map_err(draw_error)?;
            let mut methods: Vec<&str> = Vec::new();
            for r in &points {
                if !methods.contains(&r.method.as_str()) {
                    methods.push(&r.method);
                }
            }
            for (k, method) in methods.iter().enumerate() {
                let colour = Palette99::pick(k).to_rgba();
                let series: Vec<(f64, f64)> = points
                    .iter()
                    .filter(|r| r.method == *method)
                    .map(|r| (r.ms_per_frame, r.rmse))
                    .collect();
                line_with_points(&mut chart, &series, colour, method)?;
            }
            draw_legend(&mut chart)?;
        }
        root.present().map_err(draw_error)?;
    }
    Ok(out)
}
