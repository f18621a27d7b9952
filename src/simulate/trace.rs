//! The work trace of a frame: every tet each ray steps, in order, as the GPU march
//! steps them. It comes from the march's CPU twin (src/gpu/twin, f32 over the arrays the
//! device holds, with skipping's active sub-mesh when skipping is on) over the whole
//! mesh, with termination off, so that it does not depend on any partition: a ray
//! crosses the same tets whichever parts hold them (the march is watertight at cut
//! faces), and a partition's per-part counters follow from the trace alone
//! (src/simulate/work.rs).

use crate::camera::Camera;
use crate::gpu::twin::march::{march_pixel_path, MarchInputs, STRETCH_START};
use crate::gpu::twin::skip::{active_arrays, ZeroIntervals};
use crate::gpu::twin::{pixel_ray, Integrator, TwinScene};
use crate::mesh::TetMesh;
use crate::topology::Topology;
use crate::transfer::TransferFunction;
use rayon::prelude::*;

/// The twin scene a trace marches.
pub struct TraceScene {
    twin: TwinScene,
}

/// One frame's trace: pixel p (row-major, p = j · width + i) stepped the tets
/// `path[offsets[p]..offsets[p + 1]]`, each stretch (start marched) led by
/// [`STRETCH_START`].
#[derive(Debug, Clone)]
pub struct FrameTrace {
    pub width: u32,
    pub height: u32,
    pub offsets: Vec<usize>,
    pub path: Vec<u32>,
}

impl TraceScene {
    /// The scene of `mesh` under `tf`; `skipping` marches only the active sub-mesh, as
    /// the GPU does by default (`--no-skip` turns it off).
    ///
    /// # Panics
    /// As [`TwinScene::new`].
    pub fn new(
        mesh: &TetMesh,
        topology: &Topology,
        field: &[f64],
        tf: &TransferFunction,
        skipping: bool,
    ) -> Self {
        let mut twin = TwinScene::new(mesh, topology, field, tf);
        if skipping {
            twin.arrays = active_arrays(&twin.arrays, &ZeroIntervals::of(&twin.tf));
        }
        Self { twin }
    }

    /// Traces every pixel of `camera` at `width` × `height`, rows in parallel.
    pub fn trace(&self, camera: &Camera, width: u32, height: u32) -> FrameTrace {
        let frame = self.twin.prepare(camera, width, height);
        let twin = &self.twin;
        let inputs = MarchInputs {
            mesh: &twin.arrays,
            tf: &twin.tf,
            lut: &twin.lut,
            preintegrated: None,
            integrator: Integrator::Exact,
            dt: 0.0,
            // Off: work counters depend on termination.
            termination: 1.0,
            step_cap: twin.step_cap,
        };
        let rows: Vec<(Vec<usize>, Vec<u32>)> = (0..height)
            .into_par_iter()
            .map(|j| {
                let mut ends = Vec::with_capacity(width as usize);
                let mut path = Vec::new();
                for i in 0..width {
                    let ray = pixel_ray(&frame.camera, i, j);
                    march_pixel_path(
                        &inputs,
                        &ray,
                        frame.entries.pixel(i, j),
                        frame.eye,
                        &mut path,
                    );
                    ends.push(path.len());
                }
                (ends, path)
            })
            .collect();
        let mut offsets = Vec::with_capacity((width * height) as usize + 1);
        offsets.push(0);
        let mut path = Vec::with_capacity(rows.iter().map(|r| r.1.len()).sum());
        for (ends, row) in rows {
            let base = path.len();
            offsets.extend(ends.iter().map(|e| base + e));
            path.extend(row);
        }
        FrameTrace {
            width,
            height,
            offsets,
            path,
        }
    }
}

impl FrameTrace {
    /// The path of pixel `p`.
    pub fn pixel(&self, p: usize) -> &[u32] {
        &self.path[self.offsets[p]..self.offsets[p + 1]]
    }

    /// Tet steps of the whole frame.
    pub fn steps(&self) -> u64 {
        self.path.iter().filter(|&&t| t != STRETCH_START).count() as u64
    }
}
