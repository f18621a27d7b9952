//! One rank's frames under `mpirun … render --balance dynamic` (src/dist/balance.rs):
//! the deal every rank computes alike from the all-reduced band steps, the parts it
//! fetched and keeps, and its tasks, taken from rank 0's pool (its share, then steals:
//! src/dist/steal.rs), cast into one list of segments for the delivery.

use anyhow::{anyhow, Result};
use mpi::topology::SimpleCommunicator;
use mpi::traits::*;
use tetcast::balance::dynamic::{band_costs, deal_bands, Holdings, Moved};
use tetcast::balance::pilot_size;
use tetcast::balance::pool::Pool;
use tetcast::camera::Camera;
use tetcast::dist::balance::{all_part_bytes, fetch_parts, mesh_of, summed_band_steps, PartData};
use tetcast::dist::render::LocalPart;
use tetcast::dist::steal::PoolLink;
use tetcast::gpu::march::BandSteps;
use tetcast::gpu::renderer::{
    GpuFrameStats, GpuRenderOptions, GpuRenderer, PartGlobals, RaySegment, SegmentStream,
};
use tetcast::gpu::twin::entries::EyeStart;
use tetcast::topology::Topology;
use tetcast::transfer::TransferFunction;

/// What one rank keeps between dynamic frames.
pub(crate) struct DynamicRank {
    ranks: usize,
    holdings: Holdings,
    /// The parts fetched from other ranks, with their renderers.
    others: Vec<(usize, GpuRenderer)>,
    /// Every part's band steps in the last frame (all ranks' sums).
    last: Option<Vec<BandSteps>>,
    own: PartData,
    part_bytes: Vec<u64>,
    field_name: String,
    tf: TransferFunction,
    globals: PartGlobals,
    /// Frames cast: numbers each frame's shared entry lists.
    frames: u64,
    /// Take tasks from rank 0's pool and steal (`--mpi-steal`), or cast the deal.
    steal: bool,
}

/// One rank's dynamic frame.
pub(crate) struct DynamicFrame {
    pub segments: Vec<RaySegment>,
    /// Its tasks' counters added up.
    pub stats: GpuFrameStats,
    /// What the whole frame's fetches moved (the same on every rank).
    pub moved: Moved,
    /// This rank's pilot steps (the first frame).
    pub pilot_steps: u64,
    pub tasks: usize,
    /// Tasks cast by a rank other than the one dealt them (rank 0's count; 0 elsewhere).
    pub stolen: usize,
    /// The exterior faces of each distinct part this rank cast (its lists' face tests,
    /// as in one process).
    pub faces_tested: u64,
}

/// Collects a task's segments and, while the device marches, answers the pool's
/// requests (rank 0; nothing elsewhere).
struct Serving<'a, 'w> {
    segments: &'a mut Vec<RaySegment>,
    link: Option<&'a mut PoolLink<'w>>,
}

impl SegmentStream for Serving<'_, '_> {
    fn window(&mut self, mut segments: Vec<RaySegment>, _pixels_done: u32) {
        self.segments.append(&mut segments);
        self.idle();
    }

    fn idle(&mut self) {
        if let Some(link) = &mut self.link {
            link.serve();
        }
    }
}

impl DynamicRank {
    /// Collective: every rank calls it.
    pub fn new(
        world: &SimpleCommunicator,
        local: &LocalPart,
        field_name: &str,
        tf: &TransferFunction,
        steal: bool,
    ) -> Self {
        let ranks = world.size() as usize;
        let own = PartData::of(local);
        let part_bytes = all_part_bytes(world, own.bytes());
        let home: Vec<usize> = (0..ranks).collect();
        Self {
            ranks,
            holdings: Holdings::new(&home, ranks),
            others: Vec::new(),
            last: None,
            own,
            part_bytes,
            field_name: field_name.to_string(),
            tf: tf.clone(),
            globals: local.globals,
            frames: 0,
            steal,
        }
    }

    /// One frame's casting, collective. `home` is this rank's own part's renderer;
    /// `eye` the eye start as (part, start). A failure of this rank is returned after
    /// the collectives, so that no rank waits on one that stopped.
    pub fn cast(
        &mut self,
        world: &SimpleCommunicator,
        home: &mut GpuRenderer,
        camera: &Camera,
        (width, height): (u32, u32),
        options: &GpuRenderOptions,
        eye: Option<(u32, EyeStart)>,
    ) -> Result<DynamicFrame> {
        let me = world.rank() as usize;
        let mut failure: Option<anyhow::Error> = None;
        let eye_of = |part: usize| eye.filter(|(p, _)| *p as usize == part).map(|(_, e)| e);
        let mut pilot_steps = 0;
        let costs = match &self.last {
            Some(last) => band_costs(last),
            None => {
                let (w, h) = pilot_size(width, height);
                let mut mine = vec![BandSteps::default(); self.ranks];
                match home.render_segments(camera, w, h, options, eye_of(me), me as u32, None) {
                    Ok((_, st)) => {
                        pilot_steps = st.tet_steps;
                        mine[me] = st.band_steps;
                    }
                    Err(e) => failure = Some(e.into()),
                }
                let pilot = summed_band_steps(world, &mine);
                pilot.iter().map(|b| b.resampled(h)).collect()
            }
        };
        let home_parts: Vec<usize> = (0..self.ranks).collect();
        let tasks = deal_bands(&costs, &home_parts, self.ranks);
        let (received, moved) = fetch_parts(
            world,
            &tasks,
            &mut self.holdings,
            &self.own,
            &self.part_bytes,
        );
        for (part, data) in received {
            let (mesh, field) = mesh_of(&data, &self.field_name);
            let topology = Topology::build(&mesh);
            let built = GpuRenderer::new_part(
                home.context().clone(),
                &mesh,
                &topology,
                &field,
                &self.tf,
                self.globals,
            )
            .and_then(|mut r| {
                r.set_skipping(home.skipping())?;
                r.set_culling(home.culling());
                r.set_mesh_fetch(home.mesh_fetch())?;
                Ok(r)
            });
            match built {
                Ok(r) => self.others.push((part, r)),
                Err(e) => failure = failure.or(Some(e.into())),
            }
        }
        // This frame's tasks of a part march one set of its lists (src/gpu/renderer).
        self.frames += 1;
        home.share_lists(Some(self.frames));
        for (_, r) in &mut self.others {
            r.share_lists(Some(self.frames));
        }
        let mut segments = Vec::new();
        let mut cast = Vec::new();
        let mut faces_of_parts_cast = std::collections::BTreeMap::new();
        let mut mine = vec![BandSteps::default(); self.ranks];
        // Each rank casts its share and then steals, a task at a time from rank 0's pool
        // (--mpi-steal), or casts what it was dealt.
        let mut link = self.steal.then(|| {
            let pool = (me == 0)
                .then(|| Pool::new(&tasks, &costs, self.ranks).steal_held_only(&self.holdings));
            PoolLink::new(world, pool)
        });
        let mut dealt = tasks.iter().filter(|t| t.rank == me).cloned();
        let mut last = None;
        let mut next = |link: &mut Option<PoolLink>, last| match link {
            Some(link) => link.next(last),
            None => dealt.next(),
        };
        while let Some(t) = next(&mut link, last) {
            // A rank that failed keeps asking, so that the frame ends on every rank.
            last = Some(0);
            if failure.is_some() {
                continue;
            }
            let renderer = if t.part == me {
                Some(&mut *home)
            } else {
                self.others
                    .iter_mut()
                    .find(|(p, _)| *p == t.part)
                    .map(|(_, r)| r)
            };
            let Some(renderer) = renderer else {
                failure = Some(anyhow!("rank {me}: part {} was never fetched", t.part));
                continue;
            };
            faces_of_parts_cast.insert(t.part, renderer.arrays().exterior_faces.len() as u64);
            let rows = t.rows(height);
            let part = t.part as u32;
            let mut serving = Serving {
                segments: &mut segments,
                link: link.as_mut(),
            };
            match renderer.render_segments_streamed(
                camera,
                width,
                height,
                options,
                eye_of(t.part),
                part,
                rows,
                &mut serving,
            ) {
                Ok(st) => {
                    last = Some(st.tet_steps);
                    for (to, v) in mine[t.part].0.iter_mut().zip(st.band_steps.0) {
                        *to += v;
                    }
                    cast.push(st);
                }
                Err(e) => failure = Some(e.into()),
            }
        }
        let stolen = link
            .and_then(PoolLink::finish)
            .map_or(0, |pool| pool.stolen);
        self.last = Some(summed_band_steps(world, &mine));
        if let Some(e) = failure {
            return Err(e);
        }
        Ok(DynamicFrame {
            segments,
            stats: GpuFrameStats::sum(cast.iter()),
            moved,
            pilot_steps,
            tasks: cast.len(),
            stolen,
            faces_tested: faces_of_parts_cast.values().sum(),
        })
    }
}
