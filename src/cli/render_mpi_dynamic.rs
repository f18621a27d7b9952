//! One rank's frames under `mpirun … render --balance dynamic` (src/dist/balance.rs):
//! the deal every rank computes alike from the all-reduced band steps, the parts it
//! fetched and keeps, and its tasks cast into one list of segments for the delivery.

use anyhow::{anyhow, Result};
use mpi::topology::SimpleCommunicator;
use mpi::traits::*;
use tetcast::balance::dynamic::{band_costs, deal_bands, Holdings, Moved};
use tetcast::balance::pilot_size;
use tetcast::camera::Camera;
use tetcast::dist::balance::{all_part_bytes, fetch_parts, mesh_of, summed_band_steps, PartData};
use tetcast::dist::render::LocalPart;
use tetcast::gpu::march::BandSteps;
use tetcast::gpu::renderer::{
    GpuFrameStats, GpuRenderOptions, GpuRenderer, PartGlobals, RaySegment,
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
}

impl DynamicRank {
    /// Collective: every rank calls it.
    pub fn new(
        world: &SimpleCommunicator,
        local: &LocalPart,
        field_name: &str,
        tf: &TransferFunction,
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
        let mut segments = Vec::new();
        let mut cast = Vec::new();
        let mut mine = vec![BandSteps::default(); self.ranks];
        let my_tasks: Vec<_> = tasks.iter().filter(|t| t.rank == me).collect();
        for t in &my_tasks {
            if failure.is_some() {
                break;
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
                break;
            };
            let rows = t.rows(height);
            let part = t.part as u32;
            match renderer.render_segments(
                camera,
                width,
                height,
                options,
                eye_of(t.part),
                part,
                rows,
            ) {
                Ok((mut s, st)) => {
                    segments.append(&mut s);
                    for (to, v) in mine[t.part].0.iter_mut().zip(st.band_steps.0) {
                        *to += v;
                    }
                    cast.push(st);
                }
                Err(e) => failure = Some(e.into()),
            }
        }
        self.last = Some(summed_band_steps(world, &mine));
        if let Some(e) = failure {
            return Err(e);
        }
        Ok(DynamicFrame {
            segments,
            stats: GpuFrameStats::sum(cast.iter()),
            moved,
            pilot_steps,
            tasks: my_tasks.len(),
        })
    }
}
