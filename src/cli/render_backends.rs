//! `tetcast render`'s two backends for one frame (and its repeats): the exact f64
//! reference on the CPU, and the GPU path — one renderer for the whole mesh, or the
//! distributed algorithm's parts in one process (src/cli/render_parts.rs).

use anyhow::{bail, Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};
use tetcast::balance::Balance;
use tetcast::camera::Camera;
use tetcast::gpu::device::{ensure_runtime_dir, GpuContext};
use tetcast::gpu::partitioned::{
    apply_binding_limit_var, binding_bytes, oversized_part, parts_needed,
};
use tetcast::gpu::renderer::{GpuRenderOptions, GpuRenderer};
use tetcast::gpu::twin::Integrator;
use tetcast::partition::Partition;
use tetcast::reference::{RenderOptions, Scene};
use tetcast::stats::{median, AdapterStats, StageSeconds};
use tetcast::topology::Topology;

use super::render::{FrameCounts, Partitions, RenderArgs, Rendered};
use super::render_parts::{render_partitioned, PartitionedSetup, Parts};

/// The f64 reference: topology and scene once, then `frames` frames (the first a
/// warm-up when there are several).
pub(crate) fn render_cpu(
    mesh: &tetcast::mesh::TetMesh,
    field: &[f64],
    tf: &tetcast::transfer::TransferFunction,
    camera: &Camera,
    (width, height): (u32, u32),
    termination: f64,
    frames: usize,
) -> Result<Rendered> {
    // View-independent preprocessing, once: topology and the renderer's scene.
    let start = Instant::now();
    let topology = Topology::build(mesh);
    let scene = Scene::new(mesh, &topology, field, tf);
    let prep_seconds = start.elapsed().as_secs_f64();

    let options = RenderOptions {
        width,
        height,
        termination: (termination < 1.0).then_some(termination),
    };
    let rows_done = AtomicU64::new(0);
    let bar = ProgressBar::new(height as u64 * frames as u64).with_style(
        ProgressStyle::with_template("{spinner} rendering [{bar:30}] {percent}% {elapsed}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    bar.enable_steady_tick(Duration::from_millis(100));
    let mut frame_seconds = Vec::new();
    let mut march_seconds = Vec::new();
    let mut last = None;
    for frame in 0..frames {
        let start = Instant::now();
        let (image, stats) = scene.render(camera, &options, &|| {
            let done = rows_done.fetch_add(1, Ordering::Relaxed) + 1;
            bar.set_position(done);
        });
        let seconds = start.elapsed().as_secs_f64();
        // With --repeat, the first frame is a warm-up and is not timed.
        if frames == 1 || frame > 0 {
            frame_seconds.push(seconds);
            march_seconds.push(stats.march_seconds);
        }
        last = Some((image, stats));
    }
    bar.finish_and_clear();
    let (image, stats) = last.expect("at least one frame");
    Ok(Rendered {
        image,
        counts: FrameCounts {
            pixels: stats.pixels,
            rays: stats.rays,
            entries: stats.entries,
            tet_steps: stats.tet_steps,
            step_cap_hits: stats.step_cap_hits,
            entry_tiles: None,
            mesh_fetch: None,
            refine: None,
        },
        seconds: StageSeconds {
            view_indep_prep: Some(prep_seconds),
            march: median(&march_seconds),
            frame: median(&frame_seconds),
            ..StageSeconds::default()
        },
        adapter: None,
        distributed: None,
        error_estimate: None,
        integrator_choice: None,
    })
}

/// Loop trips llvmpipe allows one shader invocation, all loops together (Mesa gallivm's
/// LP_MAX_TGSI_LOOP_ITERATIONS); past them every loop exits.
const LLVMPIPE_LOOP_TRIPS: u32 = 65_535;

/// The GPU: device, topology, upload once; `frames` plain frames (the first a warm-up
/// when there are several) give `frame`; as many instrumented frames give the stages.
/// `pieces`: the partition by the file's pieces (--partitions pieces).
#[allow(clippy::too_many_arguments)]
pub(crate) fn render_gpu(
    args: &RenderArgs,
    mesh: &tetcast::mesh::TetMesh,
    field: &[f64],
    tf: &tetcast::transfer::TransferFunction,
    camera: &Camera,
    options: GpuRenderOptions,
    frames: usize,
    pieces: Option<Partition>,
) -> Result<Rendered> {
    let (width, height) = args.size;
    ensure_runtime_dir();
    let mut ctx = GpuContext::new(args.adapter.as_deref()).context(
        "no usable Vulkan adapter (install Mesa's lavapipe: apt-get install mesa-vulkan-drivers; \
         or render on the CPU with --backend cpu)",
    )?;
    apply_binding_limit_var(&mut ctx.limits).map_err(anyhow::Error::msg)?;
    if args.verbose {
        eprintln!("adapter: {}", ctx.describe());
    }
    let adapter = AdapterStats {
        name: ctx.info.name.clone(),
        backend: format!("{:?}", ctx.info.backend),
    };
    let start = Instant::now();
    let topology = Topology::build(mesh);
    let prep_seconds = start.elapsed().as_secs_f64();
    if let Some(partition) = pieces {
        if let Some((k, n)) = oversized_part(&partition, &ctx.limits) {
            bail!(
                "{}: piece {k} has {n} tets, more than fit the adapter's {} bytes per \
                 storage binding: give --partitions P to partition the mesh instead",
                args.mesh.display(),
                binding_bytes(&ctx.limits)
            );
        }
        let setup = PartitionedSetup {
            parts: Parts::Pieces(partition),
            topology: &topology,
            prep_seconds,
            adapter,
        };
        return render_partitioned(args, ctx, mesh, field, tf, camera, options, frames, setup);
    }
    let needed = parts_needed(mesh.tets.len(), &ctx.limits);
    let parts = match args.partitions.map(|p| match p {
        Partitions::Count(p) => p,
        Partitions::Pieces => unreachable!("pieces come with their partition"),
    }) {
        Some(0) => bail!("--partitions 0: at least one part"),
        Some(p) if p < needed => bail!(
            "--partitions {p}: {} tets need at least {needed} parts to fit the adapter's \
             {} bytes per storage binding",
            mesh.tets.len(),
            binding_bytes(&ctx.limits)
        ),
        Some(p) => p,
        None => needed,
    };
    // A sequence or a deal renders through the parts path, also with one part.
    if parts > 1 || args.frames.is_some() || args.balance != Balance::None {
        if args.partitions.is_none() && args.verbose {
            eprintln!(
                "the mesh does not fit one storage binding ({} bytes): rendering it in \
                 {parts} parts",
                binding_bytes(&ctx.limits)
            );
        }
        let setup = PartitionedSetup {
            parts: Parts::Count(parts),
            topology: &topology,
            prep_seconds,
            adapter,
        };
        return render_partitioned(args, ctx, mesh, field, tf, camera, options, frames, setup);
    }
    let start = Instant::now();
    let cpu_adapter = ctx.info.device_type == wgpu::DeviceType::Cpu;
    let mut renderer = GpuRenderer::new(ctx, mesh, &topology, field, tf)?;
    renderer.set_skipping(!args.no_skip)?;
    renderer.set_refinement((!args.no_refine).then_some(super::render::refine_error(args)));
    if let Some(fetch) = args.mesh_fetch.forced() {
        renderer.set_mesh_fetch(fetch)?;
    }
    if let (true, Some(active)) = (args.verbose, renderer.active_tet_count()) {
        let tets = mesh.tets.len();
        eprintln!(
            "empty-space skipping: {active} of {tets} tets active ({:.1} %) under this TF",
            100.0 * active as f64 / tets.max(1) as f64
        );
    }
    renderer.prepare(width, height)?;
    let upload_seconds = start.elapsed().as_secs_f64();
    if let (true, Integrator::Fixed { dt_scale }) = (cpu_adapter, options.integrator) {
        // llvmpipe ends every loop of an invocation after 65,535 trips in all; the fixed
        // march takes one per lattice point (the rest of the march a few per tet).
        let (lo, hi) = mesh.bounds();
        let samples = (hi - lo).length() / (renderer.base_dt() * dt_scale) as f64;
        if samples > LLVMPIPE_LOOP_TRIPS as f64 / 2.0 {
            eprintln!(
                "warning: --dt-scale {dt_scale} puts up to {samples:.0} samples on a ray; \
                 lavapipe stops a ray's loops after {LLVMPIPE_LOOP_TRIPS} trips, so long \
                 rays may stop early (counted as step-cap hits); use a larger --dt-scale \
                 or --integrator exact"
            );
        }
    }

    let mut frame_seconds = Vec::new();
    let mut last = None;
    for frame in 0..frames {
        let (image, stats) = renderer.render(camera, width, height, &options)?;
        if frames == 1 || frame > 0 {
            frame_seconds.push(stats.seconds.frame);
        }
        last = Some((image, stats));
    }
    let (image, stats) = last.expect("at least one frame");
    if stats.step_cap_hits > 0 {
        eprintln!(
            "warning: {} rays stopped at the step cap before leaving the mesh (a folded \
             or inconsistent mesh{}); their pixels miss what lies beyond",
            stats.step_cap_hits,
            if cpu_adapter {
                ", or lavapipe's limit of 65,535 loop trips per ray"
            } else {
                ""
            }
        );
    }
    // The stages, from frames that wait after each (only when someone reads them).
    let mut stages: [Vec<f64>; 4] = Default::default();
    if args.stats.is_some() {
        for _ in 0..frames.saturating_sub(1).max(1) {
            let (_, s) = renderer.render_instrumented(camera, width, height, &options)?;
            let s = s.seconds;
            for (list, v) in stages
                .iter_mut()
                .zip([s.visible_faces, s.raster, s.march, s.readback])
            {
                list.extend(v);
            }
        }
    }
    Ok(Rendered {
        image,
        counts: FrameCounts {
            pixels: stats.pixels,
            rays: stats.rays,
            entries: stats.entries,
            tet_steps: stats.tet_steps,
            step_cap_hits: stats.step_cap_hits,
            entry_tiles: Some(stats.entry_tiles),
            mesh_fetch: Some(renderer.mesh_fetch().name()),
            refine: stats.refine,
        },
        seconds: StageSeconds {
            view_indep_prep: Some(prep_seconds),
            upload: Some(upload_seconds),
            visible_faces: median(&stages[0]),
            raster: median(&stages[1]),
            march: median(&stages[2]),
            readback: median(&stages[3]),
            frame: median(&frame_seconds),
            ..StageSeconds::default()
        },
        adapter: Some(adapter),
        distributed: None,
        error_estimate: None,
        integrator_choice: None,
    })
}
