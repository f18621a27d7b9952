//! Empty-space skipping on the device: the tets a transfer function can make visible
//! (*active*), the neighbours the march may step into (active to active only) and the
//! active sub-mesh's locally exterior faces, where rays start. The rule and its CPU twin
//! are in src/gpu/twin/skip.rs; the renderer swaps these buffers in for the mesh's
//! neighbours and exterior faces (src/gpu/renderer.rs `set_skipping`), so visible faces,
//! raster and march run unchanged and a run of inactive tets costs no step.
//!
//! [`ActiveSet::update`] recomputes everything on the device from the TF's zero
//! intervals, the only input that changes (a few hundred bytes): three dispatches over
//! the tets and their faces (skip_active.wgsl, skip_count.wgsl, then scan_blocks.wgsl
//! and skip_compact.wgsl for a deterministic compaction in slot order), no readback.
//! The faces buffer holds [`face_capacity`] slots, the most any TF can need. A last
//! one-thread dispatch (skip_dispatch.wgsl) sizes the visible-face pass to the count, so
//! that it runs over the active faces only and never reads the slots past them.

use crate::gpu::device::{GpuContext, GpuError};
use crate::gpu::layout::{BlockParams, ExteriorFaceGpu, WORKGROUP_SIZE};
use crate::gpu::mesh_buffers::{GpuMesh, MeshArrays};
use crate::gpu::twin::skip::{face_capacity, ZeroIntervals};
use crate::gpu::visible_faces::DeviceSized;

/// The skipping pipelines (made once per device).
#[derive(Clone)]
pub struct SkipPipelines {
    active: wgpu::ComputePipeline,
    count: wgpu::ComputePipeline,
    scan: wgpu::ComputePipeline,
    compact: wgpu::ComputePipeline,
    dispatch: wgpu::ComputePipeline,
}

impl SkipPipelines {
    pub fn new(ctx: &GpuContext) -> Result<Self, GpuError> {
        Ok(Self {
            active: ctx.compute_pipeline("skip_active.wgsl")?,
            count: ctx.compute_pipeline("skip_count.wgsl")?,
            scan: ctx.compute_pipeline("scan_blocks.wgsl")?,
            compact: ctx.compute_pipeline("skip_compact.wgsl")?,
            dispatch: ctx.compute_pipeline("skip_dispatch.wgsl")?,
        })
    }
}

/// The active sub-mesh of one mesh on the device, for the last TF given.
pub struct ActiveSet {
    pipelines: SkipPipelines,
    tet_params: wgpu::Buffer,
    tet_grid: [u32; 2],
    slot_params: wgpu::Buffer,
    slot_grid: [u32; 2],
    /// u32 per tet: 1 active.
    active: wgpu::Buffer,
    block_sums: wgpu::Buffer,
    /// `[0]`: the active sub-mesh's exterior faces (scan_blocks.wgsl's total).
    total: wgpu::Buffer,
    /// The march's neighbours: the mesh's between active tets, else none.
    neighbors: wgpu::Buffer,
    /// The active sub-mesh's exterior faces in slot order, then zeroed slots.
    faces: wgpu::Buffer,
    face_capacity: u32,
    /// The visible-face pass's sizes for the active faces (skip_dispatch.wgsl).
    sized: DeviceSized,
    limits: wgpu::Buffer,
    tets: u32,
    memory_bytes: u64,
}

impl ActiveSet {
    /// Buffers for `mesh` (uploaded from `arrays`); [`ActiveSet::update`] fills them.
    pub fn new(
        ctx: &GpuContext,
        pipelines: &SkipPipelines,
        arrays: &MeshArrays,
        mesh: &GpuMesh,
    ) -> Result<Self, GpuError> {
        let max = ctx.limits.max_compute_workgroups_per_dimension;
        let too_large = |what, items: u64| GpuError::DispatchTooLarge {
            what,
            needed: items.div_ceil(WORKGROUP_SIZE as u64),
            max,
        };
        let tets = mesh.tet_count;
        let slots = tets
            .checked_mul(4)
            .ok_or_else(|| too_large("empty-space skipping", tets as u64 * 4))?;
        let (tet_params, tet_grid) =
            BlockParams::new(tets, max).ok_or_else(|| too_large("skipping", tets as u64))?;
        let (slot_params, slot_grid) =
            BlockParams::new(slots, max).ok_or_else(|| too_large("skipping", slots as u64))?;
        let capacity = face_capacity(arrays);
        let face_capacity =
            u32::try_from(capacity).map_err(|_| too_large("the active faces", capacity))?;
        let face_bytes = capacity * std::mem::size_of::<ExteriorFaceGpu>() as u64;
        let block_bytes = slot_params.block_count as u64 * 4;
        let neighbor_bytes = tets as u64 * 16;
        let params = ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("skip visible params"),
            size: std::mem::size_of::<BlockParams>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::STORAGE,
            mapped_at_creation: false,
        });
        let sized = DeviceSized {
            params,
            dispatch: ctx.storage_buffer_zeroed("skip visible dispatch", 12),
        };
        let limits = ctx.uniform_buffer("skip limits", bytemuck::bytes_of(&[max, 0, 0, 0]));
        Ok(Self {
            pipelines: pipelines.clone(),
            tet_params: ctx.uniform_buffer("skip tet params", bytemuck::bytes_of(&tet_params)),
            tet_grid,
            slot_params: ctx.uniform_buffer("skip slot params", bytemuck::bytes_of(&slot_params)),
            slot_grid,
            active: ctx.storage_buffer_zeroed("skip active", tets as u64 * 4),
            block_sums: ctx.storage_buffer_zeroed("skip block sums", block_bytes),
            total: ctx.storage_buffer_zeroed("skip total", 4),
            neighbors: ctx.storage_buffer_zeroed("skip neighbors", neighbor_bytes),
            faces: ctx.storage_buffer_zeroed("skip faces", face_bytes),
            face_capacity,
            sized,
            limits,
            tets,
            memory_bytes: tets as u64 * 4 + block_bytes + 4 + neighbor_bytes + face_bytes,
        })
    }

    /// Recomputes the active set of `mesh` for `zero` on the device (submitted, not
    /// waited for: later submissions see it).
    pub fn update(&self, ctx: &GpuContext, mesh: &GpuMesh, zero: &ZeroIntervals) {
        let intervals = ctx.storage_buffer(
            "skip zero intervals",
            bytemuck::cast_slice(&zero.device_words()),
        );
        let p = &self.pipelines;
        let active_group = ctx.bind_group(
            "skip active",
            &p.active,
            &[
                &self.tet_params,
                &mesh.points,
                &mesh.tets,
                &intervals,
                &self.active,
            ],
        );
        let count_group = ctx.bind_group(
            "skip count",
            &p.count,
            &[
                &self.slot_params,
                &mesh.neighbors,
                &self.active,
                &self.neighbors,
                &self.block_sums,
            ],
        );
        let scan_group = ctx.bind_group(
            "skip scan",
            &p.scan,
            &[&self.slot_params, &self.block_sums, &self.total],
        );
        let compact_group = ctx.bind_group(
            "skip compact",
            &p.compact,
            &[
                &self.slot_params,
                &mesh.neighbors,
                &self.active,
                &self.block_sums,
                &mesh.tets,
                &self.faces,
            ],
        );
        let dispatch_group = ctx.bind_group(
            "skip dispatch",
            &p.dispatch,
            &[
                &self.total,
                &self.sized.params,
                &self.sized.dispatch,
                &self.limits,
            ],
        );
        let mut encoder = ctx
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("skip"),
            });
        {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("skip"),
                timestamp_writes: None,
            });
            let [x, y] = self.tet_grid;
            pass.set_pipeline(&p.active);
            pass.set_bind_group(0, &active_group, &[]);
            pass.dispatch_workgroups(x, y, 1);
            let [x, y] = self.slot_grid;
            pass.set_pipeline(&p.count);
            pass.set_bind_group(0, &count_group, &[]);
            pass.dispatch_workgroups(x, y, 1);
            pass.set_pipeline(&p.scan);
            pass.set_bind_group(0, &scan_group, &[]);
            pass.dispatch_workgroups(1, 1, 1);
            pass.set_pipeline(&p.compact);
            pass.set_bind_group(0, &compact_group, &[]);
            pass.dispatch_workgroups(x, y, 1);
            pass.set_pipeline(&p.dispatch);
            pass.set_bind_group(0, &dispatch_group, &[]);
            pass.dispatch_workgroups(1, 1, 1);
        }
        ctx.queue.submit([encoder.finish()]);
    }

    /// `mesh` as the march sees it with skipping: the masked neighbours and the active
    /// sub-mesh's exterior faces (all [`face_capacity`] slots) in place of its own.
    pub fn view_of(&self, mesh: &GpuMesh) -> GpuMesh {
        let mut view = mesh.clone();
        view.neighbors = self.neighbors.clone();
        view.exterior_faces = self.faces.clone();
        view.exterior_face_count = self.face_capacity;
        view
    }

    /// The visible-face pass's sizes, which follow the active faces' count on the device.
    pub fn sizing(&self) -> &DeviceSized {
        &self.sized
    }

    /// The active flags, masked neighbours and active faces (count, then the faces) of
    /// the last update, read back (for tests and stats).
    pub fn read(&self, ctx: &GpuContext) -> Result<ActiveReadback, GpuError> {
        let tets = self.tets as usize;
        let active = ctx.read_u32s("skip active", &self.active, tets)?;
        let neighbors = ctx.read_u32s("skip neighbors", &self.neighbors, tets * 4)?;
        let count = ctx.read_u32s("skip total", &self.total, 1)?[0];
        let bytes = ctx.read_buffer("skip faces", &self.faces, count as u64 * 16)?;
        Ok(ActiveReadback {
            active: active.iter().map(|&a| a == 1).collect(),
            neighbors: neighbors
                .chunks_exact(4)
                .map(|c| [c[0], c[1], c[2], c[3]])
                .collect(),
            faces: bytemuck::pod_collect_to_vec(&bytes),
        })
    }

    /// Bytes of the skipping buffers on the device.
    pub fn memory_bytes(&self) -> u64 {
        self.memory_bytes
    }
}

/// [`ActiveSet::read`]'s result.
#[derive(Debug, Clone, PartialEq)]
pub struct ActiveReadback {
    pub active: Vec<bool>,
    pub neighbors: Vec<[u32; 4]>,
    pub faces: Vec<ExteriorFaceGpu>,
}
