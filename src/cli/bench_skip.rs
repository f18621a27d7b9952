//! `tetcast bench skip`: each way of skipping work, on and off, in one run — ms per
//! frame, tet steps and the error against the f64 reference — for the shipped cube and
//! forebody (or the scenes given), so that every default rests on a measurement.
//!
//! Mechanisms (the `render` flags that turn them off): empty-space skipping
//! (`--no-skip`, src/gpu/skip.rs), early ray termination at A = 0.999
//! (`--termination 1`) and adaptive image-space refinement (`--no-refine`,
//! src/gpu/refine.rs). Two renderers share the device, one with skipping and one
//! without, so that no frame pays for rebuilding buffers; the configurations take turns
//! frame by frame so that they share the machine's drift, and the median is reported.
//! Each scene runs with three TFs: its own, one that hides 90 % of the tets (τ = 0 on
//! their field range) and its own with τ × 20 (rays then reach A = 0.999, so that
//! termination has something to stop).
//! Culling (`--no-cull`) works on parts: a second table renders each scene zoomed in
//! (a fifth of the view angle) in `--parts` METIS parts with culling on and off.
//! The cost of a tet step (`--mesh-fetch`, src/gpu/mesh_textures.rs): a third table
//! marches each scene's own TF, skipping on and off, reading the mesh by buffer loads
//! and by texel fetches, in instrumented frames: march ms, tet steps per second and ns
//! per step.

use super::bench::{load_scene, Scene};
use anyhow::{bail, Context, Result};
use clap::Args;
use serde::Serialize;
use std::path::PathBuf;
use tetcast::camera::Camera;
use tetcast::film::compare;
use tetcast::gpu::device::GpuContext;
use tetcast::gpu::mesh_textures::MeshFetch;
use tetcast::gpu::partitioned::PartitionedRenderer;
use tetcast::gpu::refine::DEFAULT_REFINE_ERROR;
use tetcast::gpu::renderer::{GpuRenderOptions, GpuRenderer};
use tetcast::gpu::twin::skip::tf_hiding;
use tetcast::gpu::twin::{Integrator, DEFAULT_TERMINATION};
use tetcast::partition::{partition, Partitioner};
use tetcast::reference::RenderOptions;
use tetcast::stats::median;
use tetcast::transfer::TransferFunction;

#[derive(Debug, Args)]
pub struct SkipArgs {
    /// Scenes as MESH:CAMERA:TF (default: the shipped cube and forebody in data/).
    #[arg(long = "scene", value_name = "MESH:CAMERA:TF")]
    pub scenes: Vec<String>,
    /// Image size (square).
    #[arg(long, default_value = "512")]
    pub size: u32,
    /// Timed frames per configuration (after one warm-up each); the median is reported.
    #[arg(long, default_value = "3")]
    pub frames: usize,
    /// Parts of the culling table (0: no culling table).
    #[arg(long, default_value = "32")]
    pub parts: usize,
    /// Write the results as JSON here.
    #[arg(long)]
    pub json: Option<PathBuf>,
}

/// Culling on and off for one scene in parts.
#[derive(Debug, Clone, Serialize)]
struct CullRow {
    mesh: String,
    size: u32,
    parts: usize,
    view_angle: f64,
    ms_culling: f64,
    ms_no_culling: f64,
    parts_culled: usize,
    /// Largest |Δ| between the two images (0: the same image).
    max_abs: f64,
}

/// One way of reading the mesh for one scene, skipping on or off.
#[derive(Debug, Clone, Serialize)]
struct StepRow {
    mesh: String,
    size: u32,
    skip: bool,
    /// "buffer" or "texture".
    mesh_fetch: &'static str,
    ms_per_frame: f64,
    ms_march: f64,
    tet_steps: u64,
    /// Tet steps per second of the march (all cores).
    m_steps_per_s: f64,
    /// The march's wall time per tet step (all cores together).
    ns_per_step: f64,
    /// March ms by buffer loads over this row's.
    march_speedup: f64,
    /// Largest |Δ| against the buffer-load image (0: the same image).
    max_abs: f64,
}

/// The tables of a run.
#[derive(Debug, Clone, Serialize)]
struct SkipBench {
    mechanisms: Vec<SkipRow>,
    culling: Vec<CullRow>,
    steps: Vec<StepRow>,
}

/// One configuration of one scene.
#[derive(Debug, Clone, Serialize)]
struct SkipRow {
    mesh: String,
    /// The TF: the scene's ("shipped"), "hide 90 %" (τ = 0 on the lower 90 % of the
    /// tets), or "dense ×20" (the scene's τ times 20, where termination matters).
    tf: &'static str,
    size: u32,
    /// The render flags of this configuration ("" = the defaults).
    flags: &'static str,
    skip: bool,
    termination: f64,
    /// Adaptive refinement at its default bound (src/gpu/refine.rs).
    refine: bool,
    /// Pixels marched (all of them without refinement).
    pixels_marched: u64,
    ms_per_frame: f64,
    tet_steps: u64,
    entries: u64,
    psnr_db: f64,
    max_abs: f64,
    /// ms per frame of everything off over this row's.
    speedup: f64,
}

/// (flags, skipping, termination, refinement) of each configuration; the last is
/// everything off.
const CONFIGS: [(&str, bool, f32, bool); 5] = [
    ("", true, DEFAULT_TERMINATION, true),
    ("--no-refine", true, DEFAULT_TERMINATION, false),
    ("--no-skip", false, DEFAULT_TERMINATION, true),
    ("--termination 1", true, 1.0, true),
    ("--no-skip --termination 1 --no-refine", false, 1.0, false),
];

pub fn run(args: &SkipArgs) -> Result<()> {
    if args.frames == 0 || args.size == 0 {
        bail!("--frames and --size must be at least 1");
    }
    let ctx = super::bench::bench_context()?;
    let scenes = super::bench::scenes_or_default(&args.scenes);
    let mut rows = Vec::new();
    let mut culling = Vec::new();
    let mut steps = Vec::new();
    for scene in &scenes {
        let s = load_scene(scene)?;
        let dense = TransferFunction {
            color: s.tf.color.clone(),
            tau: s.tf.tau.iter().map(|&(x, t)| (x, 20.0 * t)).collect(),
        };
        let variants = [
            ("shipped", s.tf.clone()),
            ("hide 90 %", tf_hiding(&s.mesh.tets, &s.field, &s.tf, 0.9)),
            ("dense ×20", dense),
        ];
        for (tf_name, tf) in &variants {
            rows.extend(bench_scene(&ctx, scene, &s, (tf_name, tf), args)?);
        }
        if args.parts > 0 {
            culling.push(bench_culling(&ctx, scene, &s, args)?);
        }
        for skip in [true, false] {
            steps.extend(bench_steps(&ctx, scene, &s, skip, args)?);
        }
    }
    print_table(&rows);
    print_culling(&culling);
    print_steps(&steps);
    if let Some(path) = &args.json {
        let all = SkipBench {
            mechanisms: rows,
            culling,
            steps,
        };
        std::fs::write(path, serde_json::to_string_pretty(&all)?)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(())
}

fn bench_scene(
    ctx: &GpuContext,
    name: &str,
    s: &Scene,
    (tf_name, tf): (&'static str, &TransferFunction),
    args: &SkipArgs,
) -> Result<Vec<SkipRow>> {
    let size = args.size;
    let mesh_name = name.split(':').next().unwrap_or(name).to_string();
    eprintln!("{mesh_name}, TF {tf_name}: the f64 reference at {size}²");
    let (reference, _) = tetcast::reference::render(
        &s.mesh,
        &s.topology,
        &s.field,
        tf,
        &s.camera,
        &RenderOptions::new(size, size),
    );
    let new_renderer = |skip: bool| -> Result<GpuRenderer> {
        let mut r = GpuRenderer::new(ctx.clone(), &s.mesh, &s.topology, &s.field, tf)?;
        r.set_skipping(skip)?;
        Ok(r)
    };
    let mut with_skip = new_renderer(true)?;
    let mut without = new_renderer(false)?;
    let options = |termination: f32| GpuRenderOptions {
        integrator: Integrator::Exact,
        termination,
    };
    let mut seconds = vec![Vec::new(); CONFIGS.len()];
    let mut last = Vec::new();
    // Frame 0 is the warm-up (pipelines, buffers); the configurations take turns.
    for frame in 0..=args.frames {
        last.clear();
        for (k, &(_, skip, termination, refine)) in CONFIGS.iter().enumerate() {
            let renderer = if skip { &mut with_skip } else { &mut without };
            renderer.set_refinement(refine.then_some(DEFAULT_REFINE_ERROR));
            let (image, stats) = renderer.render(&s.camera, size, size, &options(termination))?;
            if frame > 0 {
                seconds[k].push(stats.seconds.frame);
            }
            last.push((image, stats));
        }
    }
    let off = median(&seconds[CONFIGS.len() - 1]).unwrap_or(f64::NAN);
    let rows = CONFIGS
        .iter()
        .zip(&seconds)
        .zip(&last)
        .map(
            |((&(flags, skip, termination, refine), secs), (image, stats))| {
                let diff = compare(image, &reference).expect("same size");
                let frame = median(secs).unwrap_or(f64::NAN);
                SkipRow {
                    mesh: mesh_name.clone(),
                    tf: tf_name,
                    size,
                    flags,
                    skip,
                    termination: termination as f64,
                    refine,
                    pixels_marched: stats.refine.map_or(stats.pixels, |r| r.anchors + r.listed),
                    ms_per_frame: 1e3 * frame,
                    tet_steps: stats.tet_steps,
                    entries: stats.entries,
                    psnr_db: diff.psnr_db,
                    max_abs: diff.max_abs,
                    speedup: off / frame,
                }
            },
        )
        .collect();
    Ok(rows)
}

fn bench_culling(ctx: &GpuContext, name: &str, s: &Scene, args: &SkipArgs) -> Result<CullRow> {
    let size = args.size;
    let mesh_name = name.split(':').next().unwrap_or(name).to_string();
    let parts = partition(&s.mesh, &s.topology, args.parts, Partitioner::Metis, None)?;
    let mut renderer =
        PartitionedRenderer::new(ctx.clone(), &s.mesh, &s.topology, &s.field, &s.tf, &parts)?;
    let zoom = Camera {
        view_angle: s.camera.view_angle / 5.0,
        ..s.camera.clone()
    };
    let options = GpuRenderOptions::default();
    let (mut on, mut off) = (Vec::new(), Vec::new());
    let mut last = None;
    for frame in 0..=args.frames {
        renderer.set_culling(true);
        let (culled, stats) = renderer.render(&zoom, size, size, &options)?;
        renderer.set_culling(false);
        let (all, all_stats) = renderer.render(&zoom, size, size, &options)?;
        if frame > 0 {
            on.push(stats.frame_seconds);
            off.push(all_stats.frame_seconds);
        }
        last = Some((culled, all, stats));
    }
    let (culled, all, stats) = last.expect("frames");
    Ok(CullRow {
        mesh: mesh_name,
        size,
        parts: args.parts,
        view_angle: zoom.view_angle,
        ms_culling: 1e3 * median(&on).unwrap_or(f64::NAN),
        ms_no_culling: 1e3 * median(&off).unwrap_or(f64::NAN),
        parts_culled: stats.parts.iter().filter(|p| p.culled).count(),
        max_abs: compare(&culled, &all).expect("same size").max_abs,
    })
}

/// Buffer loads against texel fetches, one renderer each on the device, taking turns
/// frame by frame.
fn bench_steps(
    ctx: &GpuContext,
    name: &str,
    s: &Scene,
    skip: bool,
    args: &SkipArgs,
) -> Result<Vec<StepRow>> {
    let size = args.size;
    let mesh_name = name.split(':').next().unwrap_or(name).to_string();
    let fetches = [MeshFetch::Buffer, MeshFetch::Texture];
    let mut renderers = Vec::new();
    for fetch in fetches {
        let mut r = GpuRenderer::new(ctx.clone(), &s.mesh, &s.topology, &s.field, &s.tf)?;
        r.set_skipping(skip)?;
        r.set_mesh_fetch(fetch)?;
        renderers.push(r);
    }
    let options = GpuRenderOptions::default();
    let (mut frame, mut march) = (vec![Vec::new(); 2], vec![Vec::new(); 2]);
    let mut last = Vec::new();
    for round in 0..=args.frames {
        last.clear();
        for (k, r) in renderers.iter_mut().enumerate() {
            let (image, stats) = r.render_instrumented(&s.camera, size, size, &options)?;
            if round > 0 {
                frame[k].push(stats.seconds.frame);
                march[k].push(stats.seconds.march.unwrap_or(f64::NAN));
            }
            last.push((image, stats));
        }
    }
    let ms = |v: &[f64]| 1e3 * median(v).unwrap_or(f64::NAN);
    let buffer_march = ms(&march[0]);
    let rows = fetches
        .iter()
        .enumerate()
        .map(|(k, fetch)| {
            let (image, stats) = &last[k];
            let ms_march = ms(&march[k]);
            StepRow {
                mesh: mesh_name.clone(),
                size,
                skip,
                mesh_fetch: fetch.name(),
                ms_per_frame: ms(&frame[k]),
                ms_march,
                tet_steps: stats.tet_steps,
                m_steps_per_s: stats.tet_steps as f64 / ms_march / 1e3,
                ns_per_step: 1e6 * ms_march / stats.tet_steps.max(1) as f64,
                march_speedup: buffer_march / ms_march,
                max_abs: compare(image, &last[0].0).expect("same size").max_abs,
            }
        })
        .collect();
    Ok(rows)
}

fn print_steps(rows: &[StepRow]) {
    println!(
        "
the tet step: buffer loads against texel fetches (--mesh-fetch), shipped TF, \
         instrumented frames\n{:<22} {:<6} {:<8} {:>9} {:>9} {:>11} {:>9} {:>8} {:>9} {:>8}",
        "mesh",
        "skip",
        "fetch",
        "ms/frame",
        "ms march",
        "tet steps",
        "M st/s",
        "ns/step",
        "speed-up",
        "max |Δ|"
    );
    for r in rows {
        println!(
            "{:<22} {:<6} {:<8} {:>9.1} {:>9.1} {:>11} {:>9.1} {:>8.1} {:>8.2}× {:>8.1e}",
            r.mesh,
            r.skip,
            r.mesh_fetch,
            r.ms_per_frame,
            r.ms_march,
            r.tet_steps,
            r.m_steps_per_s,
            r.ns_per_step,
            r.march_speedup,
            r.max_abs
        );
    }
}

fn print_culling(rows: &[CullRow]) {
    if rows.is_empty() {
        return;
    }
    println!(
        "\nculling, zoomed in (a fifth of the view angle), default settings\n{:<22} {:>6} {:>8} {:>12} {:>12} {:>9} {:>9}",
        "mesh", "parts", "culled", "ms culling", "ms --no-cull", "speed-up", "max |Δ|"
    );
    for r in rows {
        println!(
            "{:<22} {:>6} {:>8} {:>12.1} {:>12.1} {:>8.2}× {:>9.1e}",
            r.mesh,
            r.parts,
            r.parts_culled,
            r.ms_culling,
            r.ms_no_culling,
            r.ms_no_culling / r.ms_culling,
            r.max_abs
        );
    }
}

fn print_table(rows: &[SkipRow]) {
    println!(
        "\n{:<20} {:<10} {:<38} {:>10} {:>9} {:>12} {:>10} {:>9} {:>9}",
        "mesh", "TF", "flags", "ms/frame", "marched", "tet steps", "PSNR dB", "max abs", "speed-up"
    );
    for r in rows {
        let flags = if r.flags.is_empty() {
            "(defaults: all on)"
        } else {
            r.flags
        };
        println!(
            "{:<20} {:<10} {:<38} {:>10.1} {:>8.1}% {:>12} {:>10.2} {:>9.1e} {:>8.2}×",
            r.mesh,
            r.tf,
            flags,
            r.ms_per_frame,
            100.0 * r.pixels_marched as f64 / (r.size as f64 * r.size as f64),
            r.tet_steps,
            r.psnr_db,
            r.max_abs,
            r.speedup
        );
    }
}
