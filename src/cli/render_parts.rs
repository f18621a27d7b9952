//! The partitioned GPU frame of `tetcast render` in one process (src/gpu/partitioned.rs):
//! P parts by METIS or RCB (`--partitions P`, or the fewest that fit the device), or the
//! pieces of a `.pvtu` (`--partitions pieces`), then the frames and their stats.

use super::render::{FrameCounts, Partitions, RenderArgs, Rendered};
use anyhow::Result;
use std::time::Instant;
use tetcast::balance::{round_robin, Balance, FrameLoad};
use tetcast::cache::cached_partition;
use tetcast::camera::sequence::sequence as camera_sequence;
use tetcast::camera::Camera;
use tetcast::gpu::device::GpuContext;
use tetcast::gpu::partitioned::{parts_fit, PartitionedRenderer, PartitionedStats};
use tetcast::gpu::renderer::{GpuRenderOptions, PartGlobals};
use tetcast::partition::{partition, Partition};
use tetcast::stats::{
    median, AdapterStats, DistributedStats, FrameLoadStats, PartStats, RankSeconds, RankStats,
    StageSeconds,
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
        Parts::Count(ranks) => {
            // static:N deals N parts to each rank.
            let parts = ranks * args.balance.parts_per_rank();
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
    // Ranks: P with a balance (each holding its dealt parts), else every part its own.
    let ranks = match (args.balance, args.partitions) {
        (Balance::Static(_), Some(Partitions::Count(p))) => p,
        _ => partition.parts,
    };
    let owners = round_robin(partition.parts, ranks);
    let sequence = args.frames.as_ref().map(|legs| legs.0.as_slice());
    let cameras = match sequence {
        Some(legs) => camera_sequence(camera, legs, inside_near(mesh, camera.focal_point)),
        None => vec![camera.clone(); frames],
    };
    if sequence.is_some() {
        // Warm-up (pipelines, buffers): the sequence's frames are all timed.
        renderer.render(&cameras[0], width, height, &options)?;
    }
    let mut frame_seconds = Vec::new();
    let mut loads = Vec::new();
    let mut last = None;
    for (frame, camera) in cameras.iter().enumerate() {
        let (image, stats) = renderer.render(camera, width, height, &options)?;
        if sequence.is_some() || cameras.len() == 1 || frame > 0 {
            frame_seconds.push(stats.frame_seconds);
        }
        let load = frame_load(&stats, &owners, ranks);
        loads.push(FrameLoadStats {
            imbalance_steps: load.imbalance_steps(),
            imbalance_time: load.imbalance_time(),
            tet_steps_total: load.total_steps() as f64,
            parts_moved: 0.0,
        });
        last = Some((image, stats));
    }
    let (image, stats) = last.expect("at least one frame");
    let last_load = frame_load(&stats, &owners, ranks);
    let summary = FrameLoadStats::mean(&loads).expect("at least one frame");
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
    // A rank's figures add up its parts'.
    let of_rank = |rank: usize, f: &dyn Fn(usize) -> Option<f64>| -> Option<f64> {
        (0..owners.len())
            .filter(|&k| owners[k] == rank)
            .map(f)
            .try_fold(0.0, |sum, v| v.map(|v| sum + v))
    };
    let rank_stats = (0..ranks)
        .map(|rank| RankStats {
            rank,
            tet_steps: last_load.rank_steps[rank],
            segments_sent: 0,
            segments_received: 0,
            bytes_sent: 0,
            // In one process rank 0 sorts and composites every pixel.
            seconds: RankSeconds {
                view_indep_prep: of_rank(rank, &|k| Some(part_setup[k])),
                view_dep_prep: of_rank(rank, &|k| stats.parts[k].seconds.raster),
                ray_casting: of_rank(rank, &|k| stats.parts[k].seconds.march),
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
            rank: owners[part],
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
            ranks: rank_stats,
            parts,
            // Over the sequence with --frames, else this frame's, between ranks.
            imbalance_time: Some(match sequence {
                Some(_) => summary.imbalance_time,
                None => last_load.imbalance_time(),
            }),
            imbalance_steps: match sequence {
                Some(_) => summary.imbalance_steps,
                None => last_load.imbalance_steps(),
            },
            segments: stats.segments,
            interleaved_pixels: stats.interleaved_pixels,
            scatter_seconds: None,
            partition_cache: cache_use.map(|c| c.name().to_string()),
            balance: args.balance.to_string(),
            frames: sequence.map(|_| loads.clone()),
            summary: sequence.map(|_| summary.clone()),
        }),
        error_estimate: None,
    })
}

/// The ranks' loads in a partitioned frame: each part's steps and cast time to its owner.
fn frame_load(stats: &PartitionedStats, owners: &[usize], ranks: usize) -> FrameLoad {
    let steps: Vec<u64> = stats.parts.iter().map(|p| p.tet_steps).collect();
    let seconds: Vec<f64> = stats.parts.iter().map(|p| p.seconds.frame).collect();
    FrameLoad::of(owners, ranks, &steps, &seconds)
}

/// A point inside the mesh near `point`: the centroid of the tet whose centroid is
/// nearest (a zoom ends there, inside a tet).
fn inside_near(mesh: &tetcast::mesh::TetMesh, point: glam::DVec3) -> glam::DVec3 {
    mesh.tets
        .iter()
        .map(|t| {
            t.iter()
                .map(|&v| mesh.points[v as usize])
                .sum::<glam::DVec3>()
                / 4.0
        })
        .min_by(|a, b| {
            a.distance_squared(point)
                .total_cmp(&b.distance_squared(point))
        })
        .unwrap_or(point)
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
