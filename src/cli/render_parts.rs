//! The partitioned GPU frame of `tetcast render` in one process (src/gpu/partitioned.rs):
//! P parts by METIS or RCB (`--partitions P`, or the fewest that fit the device), or the
//! pieces of a `.pvtu` (`--partitions pieces`), then the frames and their stats.

use super::render::{FrameCounts, RenderArgs, Rendered};
use anyhow::Result;
use std::time::Instant;
use tetcast::cache::cached_partition;
use tetcast::camera::Camera;
use tetcast::gpu::device::GpuContext;
use tetcast::gpu::partitioned::{parts_fit, PartitionedRenderer};
use tetcast::gpu::renderer::{GpuRenderOptions, PartGlobals};
use tetcast::partition::{partition, Partition};
use tetcast::stats::{
    median, AdapterStats, DistributedStats, PartStats, RankSeconds, RankStats, StageSeconds,
};
use tetcast::topology::Topology;

/// The parts of a partitioned frame: a number to partition into, or the file's pieces.
pub(crate) enum Parts {
    Count(usize),
    Pieces(Partition),
}

/// What `render_gpu` hands the partitioned path.
pub(crate) struct PartitionedSetup<'a> {
    pub parts: Parts,
    pub topology: &'a Topology,
    pub prep_seconds: f64,
    pub adapter: AdapterStats,
}

/// `parts` parts on one device (src/gpu/partitioned.rs): partition, split and upload
/// once, then `frames` frames.
#[allow(clippy::too_many_arguments)]
pub(crate) fn render_partitioned(
    args: &RenderArgs,
    ctx: GpuContext,
    mesh: &tetcast::mesh::TetMesh,
    field: &[f64],
    tf: &tetcast::transfer::TransferFunction,
    camera: &Camera,
    options: GpuRenderOptions,
    frames: usize,
    setup: PartitionedSetup,
) -> Result<Rendered> {
    let (width, height) = args.size;
    let start = Instant::now();
    let cache = super::render::cache_of(args);
    let (partition, by, partitioner, cache_use) = match setup.parts {
        Parts::Pieces(partition) => {
            if args.verbose {
                eprintln!("{}", describe_globals(&PartGlobals::of(mesh)));
            }
            let by = format!("{} parts: the file's pieces", partition.parts);
            (partition, by, "pieces".to_string(), None)
        }
        Parts::Count(parts) => {
            let by_method = |p: usize| {
                cached_partition(cache.as_ref(), mesh, p, args.partitioner, || {
                    partition(mesh, setup.topology, p, args.partitioner, None)
                })
            };
            let (mut partition, mut cache_use) = by_method(parts)?;
            // METIS balances within 3 %: past a binding, add parts until each fits.
            while !parts_fit(&partition, &ctx.limits) {
                (partition, cache_use) = by_method(partition.parts + 1 + partition.parts / 8)?;
            }
            let by = format!(
                "{} parts by {} (cache: {})",
                partition.parts,
                args.partitioner,
                cache_use.name()
            );
            (partition, by, args.partitioner.to_string(), Some(cache_use))
        }
    };
    let partition_seconds = start.elapsed().as_secs_f64();
    let mut renderer = PartitionedRenderer::new(ctx, mesh, setup.topology, field, tf, &partition)?;
    renderer.set_skipping(!args.no_skip)?;
    renderer.set_culling(!args.no_cull);
    if let Some(fetch) = args.mesh_fetch.forced() {
        renderer.set_mesh_fetch(fetch)?;
    }
    renderer.prepare(width, height)?;
    let upload_seconds = start.elapsed().as_secs_f64() - partition_seconds;
    if args.verbose {
        eprintln!("{by} in {partition_seconds:.3} s, split and uploaded in {upload_seconds:.3} s");
    }
    let mut frame_seconds = Vec::new();
    let mut last = None;
    for frame in 0..frames {
        let (image, stats) = renderer.render(camera, width, height, &options)?;
        if frames == 1 || frame > 0 {
            frame_seconds.push(stats.frame_seconds);
        }
        last = Some((image, stats));
    }
    let (image, stats) = last.expect("at least one frame");
    if stats.step_cap_hits() > 0 {
        eprintln!(
            "warning: {} rays stopped at the step cap before leaving a part",
            stats.step_cap_hits()
        );
    }
    let counts = partition.counts();
    let sum = |f: fn(&tetcast::gpu::renderer::GpuFrameStats) -> u64| -> u64 {
        stats.parts.iter().map(f).sum()
    };
    let part_setup = renderer.part_setup_seconds().to_vec();
    let ranks = stats
        .parts
        .iter()
        .enumerate()
        .map(|(rank, p)| RankStats {
            rank,
            tet_steps: p.tet_steps,
            segments_sent: 0,
            segments_received: 0,
            bytes_sent: 0,
            // In one process rank 0 sorts and composites every pixel.
            seconds: RankSeconds {
                view_indep_prep: Some(part_setup[rank]),
                view_dep_prep: p.seconds.raster,
                ray_casting: p.seconds.march,
                segment_deliver: Some(0.0),
                segment_deliver_overlapped: None,
                segment_sort: (rank == 0).then_some(stats.sort_seconds),
                segment_merge: (rank == 0).then_some(stats.merge_seconds),
            },
        })
        .collect();
    let parts = stats
        .parts
        .iter()
        .enumerate()
        .map(|(part, p)| PartStats {
            part,
            tets: counts[part],
            rays: p.rays,
            entries: p.entries,
            starts: p.starts,
            tet_steps: p.tet_steps,
            step_cap_hits: p.step_cap_hits,
            culled: p.culled,
            seconds: p.seconds.frame,
        })
        .collect();
    Ok(Rendered {
        image,
        counts: FrameCounts {
            pixels: width as u64 * height as u64,
            rays: stats.rays,
            entries: sum(|p| p.entries),
            tet_steps: stats.tet_steps(),
            step_cap_hits: stats.step_cap_hits(),
            entry_tiles: Some(sum(|p| p.entry_tiles)),
            mesh_fetch: Some(renderer.mesh_fetch().name()),
        },
        seconds: StageSeconds {
            view_indep_prep: Some(setup.prep_seconds + partition_seconds),
            upload: Some(upload_seconds),
            march: Some(stats.cast_seconds),
            frame: median(&frame_seconds),
            ..StageSeconds::default()
        },
        adapter: Some(setup.adapter),
        distributed: Some(DistributedStats {
            partitions: partition.parts,
            partitioner,
            ranks,
            parts,
            imbalance_time: Some(stats.imbalance_time()),
            imbalance_steps: stats.imbalance_steps(),
            segments: stats.segments,
            interleaved_pixels: stats.interleaved_pixels,
            scatter_seconds: None,
            partition_cache: cache_use.map(|c| c.name().to_string()),
        }),
        error_estimate: None,
    })
}

/// The whole mesh's globals, every bit (`-v` with --partitions pieces, in one process
/// and under mpirun alike, so that the two can be compared).
pub(crate) fn describe_globals(g: &PartGlobals) -> String {
    format!(
        "globals: origin {:?}, base_dt {:?}, step_cap {}, radius {:?}",
        g.origin.to_array(),
        g.base_dt,
        g.step_cap,
        g.radius
    )
}
