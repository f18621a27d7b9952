//! The partitioned GPU frame of `tetcast render` in one process (src/gpu/partitioned.rs):
//! P parts by METIS or RCB (`--partitions P`, or the fewest that fit the device), or the
//! pieces of a `.pvtu` (`--partitions pieces`), then the frames and their stats.

use super::render::{FrameCounts, Partitions, RenderArgs, Rendered};
use anyhow::Result;
use std::time::Instant;
use tetcast::balance::dynamic::Task;
use tetcast::balance::pool::Pool;
use tetcast::balance::{pilot_size, Balance, Dealer, FrameLoad};
use tetcast::cache::cached_partition;
use tetcast::camera::sequence::{inside_near, sequence as camera_sequence};
use tetcast::camera::Camera;
use tetcast::gpu::device::GpuContext;
use tetcast::gpu::partitioned::{parts_fit, PartRows, PartitionedRenderer, PartitionedStats};
use tetcast::gpu::renderer::{GpuFrameStats, GpuRenderOptions, PartGlobals};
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

/// The exterior faces tested when each rank builds the lists of each part it casts
/// once a frame: `part_faces` of every distinct (rank, part) among `tasks`.
pub(crate) fn faces_tested(tasks: &[Task], part_faces: &[u64]) -> u64 {
    let pairs: std::collections::BTreeSet<(usize, usize)> =
        tasks.iter().map(|t| (t.rank, t.part)).collect();
    pairs.iter().map(|&(_, k)| part_faces[k]).sum()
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
        (Balance::Static(_) | Balance::Dynamic, Some(Partitions::Count(p))) => p,
        _ => partition.parts,
    };
    let mut dealer = Dealer::new(args.balance, partition.parts, ranks);
    let owners = dealer.home().to_vec();
    let part_bytes = renderer.part_bytes();
    let part_faces = renderer.part_exterior_faces();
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
        // A deal without history is predicted by a pilot frame at 1/8 of the size
        // (1/64 of the rays): its bands are the same fractions of the image.
        let mut pilot_steps = 0;
        let mut pilot_seconds = 0.0;
        let pilot = if dealer.needs_pilot() {
            let (w, h) = pilot_size(width, height);
            let (_, st) = renderer.render(camera, w, h, &options)?;
            pilot_steps = st.tet_steps();
            pilot_seconds = st.frame_seconds;
            Some((st.parts.iter().map(|p| p.band_steps).collect::<Vec<_>>(), h))
        } else {
            None
        };
        let plan = dealer.plan(pilot.as_ref().map(|(b, h)| (b.as_slice(), *h)));
        let mut stolen = 0;
        let (image, stats, tasks) = if args.balance == Balance::Dynamic {
            // Each rank casts its share and then steals (src/balance/dynamic.rs).
            let mut pool = Pool::new(&plan.tasks, &plan.costs, ranks);
            let mut next = |last: Option<&GpuFrameStats>| {
                let task = pool.next(last.map(|s| s.tet_steps));
                task.map(|t| t.part_rows(height))
            };
            let (image, stats) =
                renderer.render_pool(camera, width, height, &options, &mut next)?;
            stolen = pool.stolen;
            (image, stats, pool.cast)
        } else {
            let rows: Vec<PartRows> = plan.tasks.iter().map(|t| t.part_rows(height)).collect();
            let (image, stats) = renderer.render_tasks(camera, width, height, &options, &rows)?;
            (image, stats, plan.tasks)
        };
        let band_steps: Vec<_> = stats.parts.iter().map(|p| p.band_steps).collect();
        let moved = dealer.finish(&tasks, &band_steps, &part_bytes);
        if sequence.is_some() || cameras.len() == 1 || frame > 0 {
            frame_seconds.push(stats.frame_seconds + pilot_seconds);
        }
        let load = frame_load(&stats, &tasks, ranks);
        loads.push(FrameLoadStats {
            imbalance_steps: load.imbalance_steps(),
            imbalance_time: load.imbalance_time(),
            tet_steps_total: (load.total_steps() + pilot_steps) as f64,
            starts_total: stats.tasks.iter().map(|t| t.starts).sum::<u64>() as f64,
            faces_tested: faces_tested(&tasks, &part_faces) as f64,
            list_builds: stats.tasks.iter().map(|t| t.list_builds).sum::<u64>() as f64,
            cast_seconds_total: load.rank_seconds.iter().sum(),
            parts_moved: moved.parts as f64,
            bytes_moved: moved.bytes as f64,
            tasks: tasks.len() as f64,
            tasks_stolen: stolen as f64,
            pilot_tet_steps: pilot_steps as f64,
        });
        last = Some((image, stats, tasks));
    }
    let (image, stats, tasks) = last.expect("at least one frame");
    let last_load = frame_load(&stats, &tasks, ranks);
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
    // A rank's figures add up its tasks' (its home parts' for the set-up).
    let of_rank = |rank: usize, f: &dyn Fn(usize) -> Option<f64>| -> Option<f64> {
        (0..tasks.len())
            .filter(|&i| tasks[i].rank == rank)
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
                view_indep_prep: (0..owners.len())
                    .filter(|&k| owners[k] == rank)
                    .map(|k| part_setup[k])
                    .sum::<f64>()
                    .into(),
                view_dep_prep: of_rank(rank, &|i| stats.tasks[i].seconds.raster),
                ray_casting: of_rank(rank, &|i| stats.tasks[i].seconds.march),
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
            refine: None,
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
        integrator_choice: None,
    })
}

/// The ranks' loads in a partitioned frame: each task's steps and cast time to its rank.
fn frame_load(stats: &PartitionedStats, tasks: &[Task], ranks: usize) -> FrameLoad {
    let owners: Vec<usize> = tasks.iter().map(|t| t.rank).collect();
    let steps: Vec<u64> = stats.tasks.iter().map(|t| t.tet_steps).collect();
    let seconds: Vec<f64> = stats.tasks.iter().map(|t| t.seconds.frame).collect();
    FrameLoad::of(&owners, ranks, &steps, &seconds)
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
