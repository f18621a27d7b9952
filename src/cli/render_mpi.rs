//! `tetcast render` under `mpirun -n P`: one part per rank (src/dist/render.rs). Rank 0
//! reads the mesh, partitions it and scatters the parts — or, with `--partitions
//! pieces`, each rank reads its own piece of a `.pvtu` (src/dist/pieces.rs); every rank
//! casts its part and delivers its segments to their pixels' owners; rank 0 gathers the
//! image and writes the output and the stats. A binary built without the `mpi` feature
//! refuses to run under a launcher with more than one rank, so that P ranks never race
//! to write one file.

use anyhow::Result;

/// Environment variables by which MPI launchers tell a process the number of ranks
/// (MPICH / Hydra, Open MPI, PMIx).
const SIZE_VARS: [&str; 3] = ["PMI_SIZE", "OMPI_COMM_WORLD_SIZE", "PMIX_SIZE"];

/// The number of ranks a launcher started this process among (1 without one).
pub(crate) fn launcher_ranks() -> usize {
    SIZE_VARS
        .iter()
        .find_map(|v| std::env::var(v).ok()?.parse::<usize>().ok())
        .unwrap_or(1)
}

/// An MPI launch with more than one rank.
pub(crate) struct Launch {
    #[cfg(feature = "mpi")]
    universe: mpi::environment::Universe,
}

/// Set (to anything), an MPI build takes the refusal path of a build without MPI, so that
/// the tests can run that path (tests/cli.rs) in a binary that has MPI.
const REFUSE_MPI_VAR: &str = "TETCAST_REFUSE_MPI";

/// `Some` when this process is one of several MPI ranks (MPI is then initialised).
pub(crate) fn launched() -> Result<Option<Launch>> {
    let ranks = launcher_ranks();
    if ranks <= 1 {
        return Ok(None);
    }
    if !cfg!(feature = "mpi") || std::env::var_os(REFUSE_MPI_VAR).is_some() {
        anyhow::bail!(
            "this tetcast was built without MPI, but an MPI launcher started it as one of \
             {ranks} ranks: each would render the whole mesh and write the same output. \
             Build it with `cargo build --release --features mpi` (scripts/demo.sh does), \
             or run it without mpirun: `--partitions {ranks}` renders the same parts in \
             one process"
        );
    }
    #[cfg(not(feature = "mpi"))]
    unreachable!("refused above");
    #[cfg(feature = "mpi")]
    {
        let universe =
            mpi::initialize().ok_or_else(|| anyhow::anyhow!("MPI was initialised twice"))?;
        Ok(Some(Launch { universe }))
    }
}

#[cfg(not(feature = "mpi"))]
pub(crate) fn run(_args: &super::render::RenderArgs, _launch: Launch) -> Result<()> {
    unreachable!("launched() refuses MPI launches without the mpi feature")
}

#[cfg(feature = "mpi")]
pub(crate) use with_mpi::run;

#[cfg(feature = "mpi")]
mod with_mpi {
    use super::super::load_with_progress;
    use super::super::render::{
        check_pieces, finish, select_field, settings, tf_and_camera, Backend, FrameCounts,
        Partitions, RenderArgs, Rendered, SceneSummary,
    };
    use super::super::render_parts::describe_globals;
    use super::Launch;
    use anyhow::{anyhow, bail, Context, Result};
    use glam::DVec3;
    use mpi::topology::SimpleCommunicator;
    use mpi::traits::*;
    use std::time::Instant;
    use tetcast::cache::{cached_partition, CacheUse};
    use tetcast::composite::add_eye_offsets;
    use tetcast::dist::pieces::{all_ok, first_eye, reduce_globals, reduce_range, slowest};
    use tetcast::dist::render::{
        broadcast_eye, composite_owned, exchange_segments, gather_image, gather_reports,
        inside_near_all, scatter_parts, LocalPart,
    };
    use tetcast::dist::stream::deliver_while_casting;
    use tetcast::gpu::device::{ensure_runtime_dir, GpuContext};
    use tetcast::gpu::layout::CameraUniform;
    use tetcast::gpu::mesh_buffers::MeshArrays;
    use tetcast::gpu::partitioned::{imbalance, PartEye};
    use tetcast::gpu::renderer::{
        GpuRenderOptions, GpuRenderer, PartGlobals, RaySegment, SegmentStream,
    };
    use tetcast::mesh::{FieldSource, TetMesh};
    use tetcast::partition::partition;
    use tetcast::partition::pieces::{self, Extent};
    use tetcast::partition::subdomain::split;
    use tetcast::stats::{
        median, AdapterStats, DistributedStats, PartStats, RankSeconds, RankStats, StageSeconds,
    };
    use tetcast::topology::Topology;

    use super::super::render_mpi_dynamic::DynamicRank;
    use tetcast::balance::dynamic::Moved;
    use tetcast::balance::Balance;
    use tetcast::camera::sequence::sequence as camera_sequence;
    use tetcast::camera::Camera;
    use tetcast::stats::FrameLoadStats;

    const ROOT: i32 = 0;

    /// Counts the segments a streamed cast produces on their way to the delivery.
    struct Counted<'s> {
        inner: &'s mut dyn SegmentStream,
        segments: u64,
    }

    impl SegmentStream for Counted<'_> {
        fn window(&mut self, segments: Vec<RaySegment>, pixels_done: u32) {
            self.segments += segments.len() as u64;
            self.inner.window(segments, pixels_done);
        }
        fn idle(&mut self) {
            self.inner.idle();
        }
    }

    /// A rank's cast, once every rank has said whether its own succeeded: a failed cast
    /// stops all ranks (its rank says why), not just one while the rest wait for it.
    fn agreed<T, E: Into<anyhow::Error>>(
        world: &SimpleCommunicator,
        rank: i32,
        cast: std::result::Result<T, E>,
    ) -> Result<T> {
        if all_ok(world, cast.is_ok()) {
            return cast.map_err(Into::into);
        }
        match cast {
            Err(e) => Err(e.into()),
            Ok(_) => {
                bail!("rank {rank}: stopped: another rank's cast failed (its message says why)")
            }
        }
    }

    /// What rank 0 prepares from the whole mesh before anything is scattered.
    struct RootScene {
        summary: SceneSummary,
        parts: Vec<(tetcast::partition::subdomain::Subdomain, Vec<f64>)>,
        globals: PartGlobals,
        /// Where the eye is located, in the whole mesh.
        eye: PartEye,
        load_seconds: f64,
        partition_seconds: f64,
        partition_cache: CacheUse,
        /// `--estimate-error`: the whole mesh, its topology and field, kept for the
        /// reference's sample.
        whole: Option<WholeMesh>,
    }

    /// What rank 0 keeps of the whole mesh to estimate the gathered image's error.
    struct WholeMesh {
        mesh: TetMesh,
        topology: Topology,
        field: Vec<f64>,
    }

    fn prepare_root(args: &RenderArgs, ranks: usize) -> Result<RootScene> {
        let (mesh, load_seconds) = load_with_progress(&args.mesh)?;
        let field = select_field(args, &mesh)?;
        let summary = SceneSummary::of(&mesh, field);
        let start = Instant::now();
        let topology = Topology::build(&mesh);
        let cache = super::super::render::cache_of(args);
        let (partition, cache_use) =
            cached_partition(cache.as_ref(), &mesh, ranks, args.partitioner, || {
                partition(&mesh, &topology, ranks, args.partitioner, None)
            })?;
        let subdomains = split(&mesh, &topology, &partition);
        let partition_seconds = start.elapsed().as_secs_f64();
        let globals = PartGlobals::of(&mesh);
        let whole = MeshArrays::new_at(&mesh, &topology, &field.values, globals.origin)?;
        let mut local_of = vec![0u32; mesh.tets.len()];
        let parts = subdomains
            .into_iter()
            .map(|sub| {
                for (local, &g) in sub.global_tet.iter().enumerate() {
                    local_of[g as usize] = local as u32;
                }
                let values = sub
                    .global_point
                    .iter()
                    .map(|&g| field.values[g as usize])
                    .collect();
                (sub, values)
            })
            .collect();
        let field_values = field.values.clone();
        Ok(RootScene {
            summary,
            parts,
            globals,
            eye: PartEye::new(whole, &partition, local_of),
            load_seconds,
            partition_seconds,
            partition_cache: cache_use,
            whole: args.estimate_error.then_some(WholeMesh {
                mesh,
                topology,
                field: field_values,
            }),
        })
    }

    /// A rank's part and what every rank knows of the whole mesh, however they came.
    struct Start {
        local: LocalPart,
        summary: SceneSummary,
        /// Rank 0's eye locator in the whole mesh; `None` on other ranks and with pieces,
        /// where each rank locates the eye in its own part.
        root_eye: Option<PartEye>,
        /// Rank 0's read (pieces: the slowest rank's), its partition, and the scatter.
        load_seconds: f64,
        partition_seconds: f64,
        scatter_seconds: f64,
        /// Rank 0's partition cache use (`None`: other ranks, and pieces).
        partition_cache: Option<CacheUse>,
        /// Rank 0's whole mesh for `--estimate-error` (`None` elsewhere).
        whole: Option<WholeMesh>,
    }

    /// Rank 0 reads and partitions the mesh and scatters the parts.
    fn scattered(args: &RenderArgs, world: &SimpleCommunicator, ranks: usize) -> Result<Start> {
        let rank = world.rank();
        let root_scene = if rank == ROOT {
            match prepare_root(args, ranks) {
                Ok(scene) => Some(scene),
                Err(e) => {
                    agree(world, false);
                    return Err(e);
                }
            }
        } else {
            None
        };
        if !agree(world, true) {
            bail!("rank {rank}: rank 0 could not prepare the frame (its message says why)");
        }
        let summary = broadcast_summary(world, root_scene.as_ref().map(|s| &s.summary));
        // Scatter (the paper leaves this step out of its timings; we report it).
        let scatter_start = Instant::now();
        let (root_eye, parts, load_seconds, partition_seconds, partition_cache, whole) =
            match root_scene {
                Some(s) => (
                    Some(s.eye),
                    Some((s.parts, s.globals)),
                    s.load_seconds,
                    s.partition_seconds,
                    Some(s.partition_cache),
                    s.whole,
                ),
                None => (None, None, 0.0, 0.0, None, None),
            };
        let local = scatter_parts(world, ROOT, parts, &summary.field_name);
        Ok(Start {
            local,
            summary,
            root_eye,
            load_seconds,
            partition_seconds,
            scatter_seconds: scatter_start.elapsed().as_secs_f64(),
            partition_cache,
            whole,
        })
    }

    /// This rank's piece of the .pvtu, as its part, and the rendered field on it.
    fn read_own_piece(args: &RenderArgs, rank: usize, ranks: usize) -> Result<(TetMesh, usize)> {
        check_pieces(args)?;
        let n = pieces::piece_count(&args.mesh)?;
        if n != ranks {
            if rank as i32 != ROOT {
                bail!("rank {rank}: stopped: the pieces and the ranks differ (rank 0 says how)");
            }
            bail!(
                "{}: {n} pieces for {ranks} ranks: --partitions pieces renders one piece per \
                 rank (mpirun -n {n}), or give --partitions {ranks} to partition the mesh",
                args.mesh.display()
            );
        }
        let (mesh, _) = pieces::load_piece(&args.mesh, rank)?;
        let field = select_field(args, &mesh)?;
        let at = mesh.fields.iter().position(|f| std::ptr::eq(f, field));
        Ok((mesh, at.expect("the field is the mesh's")))
    }

    /// Every rank reads its own piece: no rank reads, partitions or sends the whole mesh.
    /// The whole mesh's box, tet count and field range are reduced over the pieces.
    fn own_pieces(args: &RenderArgs, world: &SimpleCommunicator, ranks: usize) -> Result<Start> {
        let rank = world.rank() as usize;
        let start = Instant::now();
        let read = read_own_piece(args, rank, ranks);
        if !all_ok(world, read.is_ok()) {
            return Err(match read {
                Err(e) => e,
                Ok(_) => anyhow!(
                    "rank {rank}: stopped: another rank could not read its piece (its \
                     message says why)"
                ),
            });
        }
        let (mut mesh, at) = read?;
        let load_seconds = slowest(world, start.elapsed().as_secs_f64());
        let (whole, globals) = reduce_globals(world, Extent::of(&mesh));
        let field = mesh.fields.swap_remove(at);
        if rank as i32 == ROOT && field.source == FieldSource::CellAveraged {
            // Ghost cells are dropped before the average: a shared point sees one side.
            eprintln!(
                "warning: cell field \"{}\" is averaged to points within each piece: at \
                 the points pieces share it differs from the merged mesh's average (which \
                 --partitions pieces in one process uses)",
                field.name
            );
        }
        let summary = SceneSummary {
            lo: whole.lo,
            hi: whole.hi,
            field_range: reduce_range(world, mesh.field_range(&field)),
            field_name: field.name.clone(),
            tets: whole.tets as usize,
        };
        mesh.fields = vec![field];
        Ok(Start {
            local: LocalPart {
                part: rank as u32,
                field: mesh.fields[0].values.clone(),
                mesh,
                globals,
                scatter_bytes: 0,
            },
            summary,
            root_eye: None,
            load_seconds,
            partition_seconds: 0.0,
            scatter_seconds: 0.0,
            partition_cache: None,
            whole: None,
        })
    }

    /// Rank 0's verdict to every rank: go on, or stop (rank 0 reports why).
    fn agree(world: &SimpleCommunicator, ok: bool) -> bool {
        let mut flag = u8::from(ok);
        world.process_at_rank(ROOT).broadcast_into(&mut flag);
        flag == 1
    }

    fn broadcast_summary(
        world: &SimpleCommunicator,
        summary: Option<&SceneSummary>,
    ) -> SceneSummary {
        let root = world.process_at_rank(ROOT);
        let mut numbers = summary.map_or([0.0; 9], |s| {
            [
                s.lo.x,
                s.lo.y,
                s.lo.z,
                s.hi.x,
                s.hi.y,
                s.hi.z,
                s.field_range.0,
                s.field_range.1,
                s.tets as f64,
            ]
        });
        root.broadcast_into(&mut numbers[..]);
        let mut len = summary.map_or(0u64, |s| s.field_name.len() as u64);
        root.broadcast_into(&mut len);
        let mut name = summary.map_or_else(
            || vec![0u8; len as usize],
            |s| s.field_name.clone().into_bytes(),
        );
        root.broadcast_into(&mut name[..]);
        SceneSummary {
            lo: DVec3::new(numbers[0], numbers[1], numbers[2]),
            hi: DVec3::new(numbers[3], numbers[4], numbers[5]),
            field_name: String::from_utf8_lossy(&name).into_owned(),
            field_range: (numbers[6], numbers[7]),
            tets: numbers[8] as usize,
        }
    }

    /// The rank's index among the ranks of its node (MPICH, Open MPI), else its rank.
    fn local_rank(rank: usize) -> usize {
        ["MPI_LOCALRANKID", "OMPI_COMM_WORLD_LOCAL_RANK"]
            .iter()
            .find_map(|v| std::env::var(v).ok()?.parse().ok())
            .unwrap_or(rank)
    }

    /// Per-rank report, gathered on rank 0 (indices below).
    const R_STEPS: usize = 0;
    const R_RAYS: usize = 1;
    const R_ENTRIES: usize = 2;
    const R_STARTS: usize = 3;
    const R_CAP: usize = 4;
    const R_SENT: usize = 5;
    const R_RECEIVED: usize = 6;
    const R_BYTES: usize = 7;
    const R_PREP: usize = 8;
    const R_CAST: usize = 9;
    const R_DELIVER: usize = 10;
    const R_SORT: usize = 11;
    const R_MERGE: usize = 12;
    const R_SCATTER_BYTES: usize = 13;
    const R_TILES: usize = 14;
    const R_VIEW_DEP: usize = 15;
    const R_INTERLEAVED: usize = 16;
    const R_TETS: usize = 17;
    const R_SEGMENTS: usize = 18;
    const R_OVERLAP: usize = 19;
    const R_CULLED: usize = 20;
    const REPORT: usize = 21;

    pub(crate) fn run(args: &RenderArgs, launch: Launch) -> Result<()> {
        let world = launch.universe.world();
        let (rank, ranks) = (world.rank(), world.size() as usize);
        if args.backend != Backend::Gpu {
            bail!("under mpirun tetcast renders with --backend gpu (the f64 reference runs in one process)");
        }
        let dynamic = args.balance == tetcast::balance::Balance::Dynamic;
        if !matches!(args.balance, Balance::None | Balance::Dynamic) {
            bail!(
                "--balance static:N runs in one process for now (--partitions P without \
                 mpirun); under mpirun --balance takes none or dynamic"
            );
        }
        if args.frames.is_some() && args.send_chunks > 1 {
            bail!("--frames under mpirun delivers each frame's segments at once: without --send-chunks");
        }
        if dynamic && (args.send_chunks > 1 || args.partitions == Some(Partitions::Pieces)) {
            bail!("--balance dynamic under mpirun deals rank 0's partition: without --send-chunks or --partitions pieces");
        }
        if args.estimate_error && args.partitions == Some(Partitions::Pieces) {
            bail!(
                "--estimate-error traces a sample of the image in the whole mesh, which no \
                 rank holds with --partitions pieces; render without mpirun, or let rank 0 \
                 partition the mesh"
            );
        }
        let pieces = args.partitions == Some(Partitions::Pieces);
        if matches!(args.partitions, Some(Partitions::Count(p)) if p != ranks) {
            bail!("--partitions under mpirun is the number of ranks ({ranks}), or pieces");
        }
        // Ranks share the cores: lavapipe's threads per rank, unless the user set them.
        if std::env::var_os("LP_NUM_THREADS").is_none() {
            let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
            std::env::set_var("LP_NUM_THREADS", (cores / ranks).max(1).to_string());
        }
        let settings = settings(args)?;
        let frame_start = Instant::now();
        let start = if pieces {
            own_pieces(args, &world, ranks)?
        } else {
            scattered(args, &world, ranks)?
        };
        let Start {
            local,
            summary,
            mut root_eye,
            ..
        } = start;
        let (loaded_tf, camera) = tf_and_camera(args, &summary)?;
        if rank == ROOT {
            for w in &loaded_tf.warnings {
                eprintln!("warning: {w}");
            }
            if args.verbose && pieces {
                eprintln!("{}", describe_globals(&local.globals));
            }
        }
        // View-independent preprocessing of the part, on its rank.
        let prep_start = Instant::now();
        ensure_runtime_dir();
        let topology = Topology::build(&local.mesh);
        let ctx = GpuContext::new_nth(args.adapter.as_deref(), local_rank(rank as usize))
            .with_context(|| format!("rank {rank}: no usable Vulkan adapter"))?;
        let adapter = AdapterStats {
            name: ctx.info.name.clone(),
            backend: format!("{:?}", ctx.info.backend),
        };
        if args.verbose {
            eprintln!(
                "rank {rank}: {} tets, adapter {}",
                local.mesh.tets.len(),
                ctx.describe()
            );
        }
        let mut renderer = GpuRenderer::new_part(
            ctx,
            &local.mesh,
            &topology,
            &local.field,
            &loaded_tf.tf,
            local.globals,
        )?;
        renderer.set_skipping(!args.no_skip)?;
        renderer.set_culling(!args.no_cull);
        if let Some(fetch) = args.mesh_fetch.forced() {
            renderer.set_mesh_fetch(fetch)?;
        }
        let mesh_fetch = renderer.mesh_fetch().name();
        renderer.prepare(args.size.0, args.size.1)?;
        let prep_seconds = prep_start.elapsed().as_secs_f64();
        // The frames' cameras: --frames' sequence from the camera (its zoom ends at the
        // tet centre nearest the focal point, over every rank's part), else the camera
        // --repeat times.
        let cameras = match &args.frames {
            Some(legs) => {
                let inside = inside_near_all(&world, &local.mesh, camera.focal_point);
                camera_sequence(&camera, &legs.0, inside)
            }
            None => vec![camera.clone(); settings.frames],
        };
        // Each frame's eye, located in the whole mesh by rank 0, or by each rank in its
        // piece.
        let mut locate_eye = |renderer: &mut GpuRenderer, camera: &Camera| {
            let eye = if pieces {
                first_eye(
                    &world,
                    renderer.locate_eye(camera, args.size.0, args.size.1),
                )
            } else {
                let eye = root_eye
                    .as_mut()
                    .and_then(|e| e.locate(camera, args.size.0, args.size.1));
                broadcast_eye(&world, ROOT, eye)
            };
            let mine = eye.filter(|(p, _)| *p == local.part).map(|(_, e)| e);
            (eye, mine)
        };
        let options = GpuRenderOptions {
            integrator: settings.integrator,
            termination: settings.termination as f32,
        };
        let setup_seconds = frame_start.elapsed().as_secs_f64();
        let mut balancer = dynamic.then(|| {
            DynamicRank::new(
                &world,
                &local,
                &summary.field_name,
                &loaded_tf.tf,
                args.mpi_steal,
            )
        });
        let mut loads = Vec::new();

        let mut frame_seconds = Vec::new();
        let mut last = None;
        let sequence = args.frames.is_some();
        for (frame, camera) in cameras.iter().enumerate() {
            let (eye, my_eye) = locate_eye(&mut renderer, camera);
            world.barrier();
            let mut dynamic_frame = None;
            let start = Instant::now();
            let (width, height) = args.size;
            let (stats, owned, delivery, deliver, produced, overlapped) = if args.send_chunks > 1 {
                let (cast, owned, streamed) = deliver_while_casting(
                    &world,
                    args.ownership,
                    args.size,
                    args.send_chunks as usize,
                    |stream| {
                        let mut counted = Counted {
                            inner: stream,
                            segments: 0,
                        };
                        let r = renderer.render_segments_streamed(
                            camera,
                            width,
                            height,
                            &options,
                            my_eye,
                            local.part,
                            None,
                            &mut counted,
                        );
                        r.map(|stats| (stats, counted.segments))
                    },
                );
                let (stats, produced) = agreed(&world, rank, cast)?;
                let streamed_seconds = (streamed.exposed_seconds, streamed.overlapped_seconds);
                (
                    stats,
                    owned,
                    streamed.delivery,
                    streamed_seconds.0,
                    produced,
                    Some(streamed_seconds.1),
                )
            } else {
                let cast = match &mut balancer {
                    Some(b) => {
                        let frame = b.cast(&world, &mut renderer, camera, args.size, &options, eye);
                        frame.map(|f| {
                            dynamic_frame =
                                Some((f.moved, f.pilot_steps, f.tasks, f.stolen, f.faces_tested));
                            (f.segments, f.stats)
                        })
                    }
                    None => renderer
                        .render_segments(camera, width, height, &options, my_eye, local.part, None)
                        .map_err(anyhow::Error::from),
                };
                // A failed cast still takes part in the exchange (with nothing), as a
                // streamed one does, so that delivery times mean the same in both.
                let segments = cast.as_ref().map_or(&[][..], |(s, _)| &s[..]);
                let deliver_start = Instant::now();
                let (owned, delivery) =
                    exchange_segments(&world, segments, args.ownership, args.size);
                let deliver = deliver_start.elapsed().as_secs_f64();
                let (segments, stats) = agreed(&world, rank, cast)?;
                (stats, owned, delivery, deliver, segments.len() as u64, None)
            };
            let owned = composite_owned(owned);
            let mut image = gather_image(&world, ROOT, &owned.pixels, args.size);
            if let Some(image) = &mut image {
                // Composited depths are segments' rebased t_in: from the eye, as P = 1's.
                let uniform = CameraUniform::rebased(
                    camera,
                    args.size.0,
                    args.size.1,
                    local.globals.origin,
                    local.globals.radius,
                );
                add_eye_offsets(image, &uniform);
            }
            if cameras.len() == 1 || frame > 0 {
                frame_seconds.push(start.elapsed().as_secs_f64());
            }
            let mut report = [0.0f64; REPORT];
            report[R_STEPS] = stats.tet_steps as f64;
            report[R_RAYS] = stats.rays as f64;
            report[R_ENTRIES] = stats.entries as f64;
            report[R_STARTS] = stats.starts as f64;
            report[R_CAP] = stats.step_cap_hits as f64;
            report[R_SENT] = delivery.segments_sent as f64;
            report[R_RECEIVED] = delivery.segments_received as f64;
            report[R_BYTES] = delivery.bytes_sent as f64;
            report[R_PREP] = prep_seconds;
            report[R_CAST] = stats.seconds.march.unwrap_or(0.0);
            report[R_OVERLAP] = overlapped.unwrap_or(0.0);
            report[R_VIEW_DEP] = stats.seconds.raster.unwrap_or(0.0);
            report[R_DELIVER] = deliver;
            report[R_SORT] = owned.sort_seconds;
            report[R_MERGE] = owned.merge_seconds;
            report[R_INTERLEAVED] = owned.interleaved_pixels as f64;
            report[R_SCATTER_BYTES] = local.scatter_bytes as f64;
            report[R_TILES] = stats.entry_tiles as f64;
            report[R_TETS] = local.mesh.tets.len() as f64;
            report[R_SEGMENTS] = produced as f64;
            report[R_CULLED] = f64::from(u8::from(stats.culled));
            // Each dynamic or sequence frame's loads, as the in-process sequence reports
            // them (one task per rank without a dynamic deal).
            // One part cast whole: its exterior faces tested once.
            let whole = (
                Moved::default(),
                0,
                1,
                0,
                renderer.arrays().exterior_faces.len() as u64,
            );
            let loaded = dynamic_frame.or(sequence.then_some(whole));
            if let Some((moved, pilot, tasks, stolen, faces)) = loaded {
                let load = [
                    stats.tet_steps as f64,
                    report[R_CAST],
                    pilot as f64,
                    tasks as f64,
                    stats.starts as f64,
                    stats.list_builds as f64,
                    faces as f64,
                ];
                if let Some(all) = gather_reports(&world, ROOT, load) {
                    let steps = all.iter().map(|r| r[0]);
                    loads.push(FrameLoadStats {
                        imbalance_steps: imbalance(steps.clone()),
                        imbalance_time: imbalance(all.iter().map(|r| r[1])),
                        tet_steps_total: steps.sum::<f64>() + all.iter().map(|r| r[2]).sum::<f64>(),
                        starts_total: all.iter().map(|r| r[4]).sum(),
                        faces_tested: all.iter().map(|r| r[6]).sum(),
                        list_builds: all.iter().map(|r| r[5]).sum(),
                        cast_seconds_total: all.iter().map(|r| r[1]).sum(),
                        parts_moved: moved.parts as f64,
                        bytes_moved: moved.bytes as f64,
                        tasks: all.iter().map(|r| r[3]).sum(),
                        tasks_stolen: stolen as f64,
                        pilot_tet_steps: all.iter().map(|r| r[2]).sum(),
                    });
                }
            }
            last = Some((image, report));
        }
        let (image, report) = last.ok_or_else(|| anyhow!("no frame rendered"))?;
        let reports = gather_reports(&world, ROOT, report);
        let (Some(image), Some(reports)) = (image, reports) else {
            return Ok(());
        };
        let sum = |k: usize| reports.iter().map(|r| r[k]).sum::<f64>() as u64;
        let mean_load = (dynamic || sequence)
            .then(|| FrameLoadStats::mean(&loads))
            .flatten();
        let camera = cameras.last().expect("at least one frame");
        let ranks_json = reports
            .iter()
            .enumerate()
            .map(|(r, rep)| RankStats {
                rank: r,
                tet_steps: rep[R_STEPS] as u64,
                segments_sent: rep[R_SENT] as u64,
                segments_received: rep[R_RECEIVED] as u64,
                bytes_sent: rep[R_BYTES] as u64,
                seconds: RankSeconds {
                    view_indep_prep: Some(rep[R_PREP]),
                    view_dep_prep: Some(rep[R_VIEW_DEP]),
                    ray_casting: Some(rep[R_CAST]),
                    segment_deliver: Some(rep[R_DELIVER]),
                    segment_deliver_overlapped: (args.send_chunks > 1).then_some(rep[R_OVERLAP]),
                    segment_sort: Some(rep[R_SORT]),
                    segment_merge: Some(rep[R_MERGE]),
                },
            })
            .collect();
        let parts_json = reports
            .iter()
            .enumerate()
            .map(|(p, rep)| PartStats {
                part: p,
                rank: p,
                tets: rep[R_TETS] as usize,
                rays: rep[R_RAYS] as u64,
                entries: rep[R_ENTRIES] as u64,
                starts: rep[R_STARTS] as u64,
                tet_steps: rep[R_STEPS] as u64,
                step_cap_hits: rep[R_CAP] as u64,
                culled: rep[R_CULLED] != 0.0,
                seconds: rep[R_CAST],
            })
            .collect();
        let rays = image
            .rgba
            .iter()
            .zip(&image.depth)
            .filter(|(_, d)| d.is_finite())
            .count();
        if args.verbose && pieces {
            eprintln!(
                "{ranks} ranks: the file's {ranks} pieces, each read by its rank in {:.3} s \
                 (the slowest), nothing partitioned or scattered, set-up {setup_seconds:.3} s",
                start.load_seconds
            );
        } else if args.verbose {
            eprintln!(
                "{ranks} ranks: read {:.3} s, partition {:.3} s, scatter {:.3} s ({} bytes), \
                 set-up {setup_seconds:.3} s",
                start.load_seconds,
                start.partition_seconds,
                start.scatter_seconds,
                sum(R_SCATTER_BYTES)
            );
        }
        let rendered = Rendered {
            image,
            counts: FrameCounts {
                pixels: args.size.0 as u64 * args.size.1 as u64,
                rays: rays as u64,
                entries: sum(R_ENTRIES),
                tet_steps: sum(R_STEPS),
                step_cap_hits: sum(R_CAP),
                entry_tiles: Some(sum(R_TILES)),
                mesh_fetch: Some(mesh_fetch),
                refine: None,
            },
            seconds: StageSeconds {
                view_indep_prep: Some(start.partition_seconds + prep_seconds),
                upload: None,
                march: median(&reports.iter().map(|r| r[R_CAST]).collect::<Vec<_>>()),
                frame: median(&frame_seconds),
                ..StageSeconds::default()
            },
            adapter: Some(adapter),
            distributed: Some(DistributedStats {
                partitions: ranks,
                partitioner: if pieces {
                    "pieces".to_string()
                } else {
                    args.partitioner.to_string()
                },
                ranks: ranks_json,
                parts: parts_json,
                // Over the sequence with --frames, else the last frame's, between ranks.
                imbalance_time: Some(match (&mean_load, sequence) {
                    (Some(m), true) => m.imbalance_time,
                    _ => imbalance(reports.iter().map(|r| r[R_CAST])),
                }),
                imbalance_steps: match (&mean_load, sequence) {
                    (Some(m), true) => m.imbalance_steps,
                    _ => imbalance(reports.iter().map(|r| r[R_STEPS])),
                },
                segments: sum(R_SEGMENTS),
                interleaved_pixels: sum(R_INTERLEAVED),
                scatter_seconds: Some(start.scatter_seconds),
                partition_cache: start.partition_cache.map(|c| c.name().to_string()),
                balance: args.balance.to_string(),
                summary: mean_load,
                frames: (dynamic || sequence).then_some(loads),
            }),
            error_estimate: None,
            integrator_choice: None,
        };
        let mut rendered = rendered;
        if let Some(whole) = &start.whole {
            super::super::render::estimate_rendered(
                &mut rendered,
                &whole.mesh,
                &whole.topology,
                &whole.field,
                &loaded_tf.tf,
                camera,
            );
        }
        finish(
            args,
            &settings,
            &summary,
            &loaded_tf,
            camera,
            rendered,
            start.load_seconds,
        )
    }
}
