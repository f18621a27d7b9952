//! View-dependent preprocessing on the GPU (Ma 1996, §3.3): the exterior faces that
//! face the camera, as a compacted list of face ids in ascending order — deterministic,
//! so the rasterizer that draws them sees the same list on every run and device.
//!
//! Three dispatches in one compute pass: `visible_faces.wgsl` flags each face and counts
//! each block of [`WORKGROUP_SIZE`] faces, `scan_blocks.wgsl` prefix-sums the block
//! counts (one workgroup, writes the total), `compact.wgsl` writes each flagged id at
//! its block offset plus its rank in the block. A flag array and a scan rather than an
//! atomic append: an atomic counter would give the same set in a different order each
//! run, and the sort that fixes it costs more than the scan.
//!
//! **The facing rule** (one f32 expression, the same in WGSL and in [`facing`]): with the
//! face's outward plane `(n, d)` in mesh-local coordinates,
//! - perspective: `s = dot(n, eye) − d`, the eye's signed distance from the plane;
//! - orthographic: `s = −dot(n, forward)`;
//!
//! and the face is a *candidate* when `s > −(EDGE_ON_EPS · scale + slack)`: the march's
//! Plücker signs decide which candidates a ray enters (src/gpu/twin/entries.rs,
//! watertightness), and they may enter a face whose f32 facing says it turns away by up
//! to `slack = Σ side_error_bound / (2A) · reach` (the three side values sum to
//! `2A · d·n`; `reach` is 1 orthographic, `ray_shift + origin_bound + max |p|` perspective, a bound on the distance from the eye), so the
//! pass keeps those too. Nothing is culled at `near`: rays may start inside the mesh.
//! **The edge-on band**: a face is *edge-on* when
//! `|s| ≤ EDGE_ON_EPS · scale`, with `scale = |eye| + |d|` (perspective) or `1`
//! (orthographic, unit vectors). `EDGE_ON_EPS = 1e-5` is about 80 f32 ulps, far above
//! the rounding of the three-term dot product under any evaluation order or FMA
//! contraction (< 5 ulps of `scale`) and of the f32 inputs against their f64 originals;
//! outside the band the GPU, the twin and an f64 evaluation agree exactly, inside it they
//! may differ. An edge-on face projects to a sliver that holds almost no pixel centre,
//! and the raster stage recomputes every entry from the ray and the plane.

use crate::gpu::device::{GpuContext, GpuError};
use crate::gpu::layout::{BlockParams, CameraUniform, WORKGROUP_SIZE};
use crate::gpu::mesh_buffers::{GpuMesh, MeshArrays};
use crate::gpu::twin::entries::{face_plane, norm};
use crate::gpu::twin::plucker::side_error_bound;
use crate::gpu::twin::v3;
use bytemuck::Zeroable;

/// Relative width of the edge-on band (see the module notes).
pub const EDGE_ON_EPS: f32 = 1e-5;

/// The facing measure `s` of a plane, exactly as visible_faces.wgsl computes it.
pub fn facing(camera: &CameraUniform, plane: [f32; 4]) -> f32 {
    let [nx, ny, nz, d] = plane;
    if camera.is_orthographic() {
        let [fx, fy, fz] = camera.forward;
        return -(nx * fx + ny * fy + nz * fz);
    }
    // The eye as the rebased plane's centre minus the shift along forward (an f32 eye far
    // away is off by its own rounding): (n · base − d) − shift · (n · forward).
    let [bx, by, bz] = camera.ray_base;
    let [fx, fy, fz] = camera.forward;
    (nx * bx + ny * by + nz * bz - d) - camera.ray_shift * (nx * fx + ny * fy + nz * fz)
}

/// The magnitude `s` is relative to (see the module notes).
pub fn facing_scale(camera: &CameraUniform, plane: [f32; 4]) -> f32 {
    if camera.is_orthographic() {
        return 1.0;
    }
    let [bx, by, bz] = camera.ray_base;
    (bx * bx + by * by + bz * bz).sqrt() + camera.ray_shift + plane[3].abs()
}

/// Whether the face of `plane` lies in the edge-on band, where implementations may
/// disagree on its visibility.
pub fn is_edge_on(camera: &CameraUniform, plane: [f32; 4]) -> bool {
    facing(camera, plane).abs() <= EDGE_ON_EPS * facing_scale(camera, plane)
}

/// How far a face's f32 facing may be below zero while the march's signs can still
/// enter it (see the module notes), exactly as visible_faces.wgsl computes it.
pub fn facing_slack(camera: &CameraUniform, p: [[f32; 4]; 3]) -> f32 {
    let p = p.map(v3);
    let n = p.map(norm);
    let bound = camera.origin_bound;
    let err = side_error_bound(bound, n[0].max(n[1]), norm(p[1] - p[0]))
        + side_error_bound(bound, n[1].max(n[2]), norm(p[2] - p[1]))
        + side_error_bound(bound, n[2].max(n[0]), norm(p[0] - p[2]));
    let two_area = norm((p[1] - p[0]).cross(p[2] - p[0]));
    let reach = if camera.is_orthographic() {
        1.0
    } else {
        camera.ray_shift + bound + n[0].max(n[1]).max(n[2])
    };
    if two_area > 0.0 {
        err / two_area * reach
    } else {
        f32::MAX
    }
}

/// CPU twin of visible_faces.wgsl: the flag (1 candidate, 0 not) of every exterior face.
pub fn cpu_flags(camera: &CameraUniform, mesh: &MeshArrays) -> Vec<u32> {
    mesh.exterior_faces
        .iter()
        .map(|face| {
            let p = [face.v0, face.v1, face.v2].map(|v| mesh.points[v as usize]);
            let plane = face_plane([face.v0, face.v1, face.v2], p.map(v3));
            let band = EDGE_ON_EPS * facing_scale(camera, plane) + facing_slack(camera, p);
            u32::from(facing(camera, plane) > -band)
        })
        .collect()
}

/// CPU twin of scan_blocks.wgsl + compact.wgsl: the ids of the flagged items, ascending.
pub fn cpu_compact(flags: &[u32]) -> Vec<u32> {
    (0..flags.len() as u32)
        .filter(|&i| flags[i as usize] == 1)
        .collect()
}

/// CPU twin of the whole selection: the visible exterior face ids, ascending.
pub fn cpu_visible_faces(camera: &CameraUniform, mesh: &MeshArrays) -> Vec<u32> {
    cpu_compact(&cpu_flags(camera, mesh))
}

/// The three compiled pipelines of the selection (made once per device).
#[derive(Clone)]
pub struct VisibleFacesPipelines {
    select: wgpu::ComputePipeline,
    scan: wgpu::ComputePipeline,
    compact: wgpu::ComputePipeline,
}

impl VisibleFacesPipelines {
    pub fn new(ctx: &GpuContext) -> Result<Self, GpuError> {
        Ok(Self {
            select: ctx.compute_pipeline("visible_faces.wgsl")?,
            scan: ctx.compute_pipeline("scan_blocks.wgsl")?,
            compact: ctx.compute_pipeline("compact.wgsl")?,
        })
    }
}

/// How many faces the selection runs over: the mesh's (fixed), or a count the device
/// writes (empty-space skipping's active faces, src/gpu/skip.rs): `params` holds the
/// [`BlockParams`] (UNIFORM usage) and `dispatch` the workgroups (INDIRECT usage) of
/// that count, both at most the mesh's `exterior_face_count` slots.
pub struct DeviceSized {
    pub params: wgpu::Buffer,
    pub dispatch: wgpu::Buffer,
}

/// The selection's buffers and bind groups for one mesh; the camera is rewritten per
/// frame and the result stays on the device ([`VisibleFaces::ids`],
/// [`VisibleFaces::total`]) for the raster stage.
pub struct VisibleFaces {
    pipelines: VisibleFacesPipelines,
    camera: wgpu::Buffer,
    flags: wgpu::Buffer,
    total: wgpu::Buffer,
    ids: wgpu::Buffer,
    select_group: wgpu::BindGroup,
    scan_group: wgpu::BindGroup,
    compact_group: wgpu::BindGroup,
    grid: [u32; 2],
    /// The indirect dispatch of a device-sized selection.
    dispatch: Option<wgpu::Buffer>,
    face_count: u32,
    memory_bytes: u64,
}

impl VisibleFaces {
    /// Buffers for the exterior faces of `mesh`.
    pub fn new(
        ctx: &GpuContext,
        pipelines: &VisibleFacesPipelines,
        mesh: &GpuMesh,
    ) -> Result<Self, GpuError> {
        Self::new_sized(ctx, pipelines, mesh, None)
    }

    /// Buffers for the first of `mesh`'s exterior face slots, as many as `sized` says
    /// when given (else all).
    pub fn new_sized(
        ctx: &GpuContext,
        pipelines: &VisibleFacesPipelines,
        mesh: &GpuMesh,
        sized: Option<&DeviceSized>,
    ) -> Result<Self, GpuError> {
        let face_count = mesh.exterior_face_count;
        let max = ctx.limits.max_compute_workgroups_per_dimension;
        let Some((params, grid)) = BlockParams::new(face_count, max) else {
            return Err(GpuError::DispatchTooLarge {
                what: "the visible-face selection",
                needed: face_count.div_ceil(WORKGROUP_SIZE) as u64,
                max,
            });
        };
        let camera = ctx.uniform_buffer("camera", bytemuck::bytes_of(&CameraUniform::zeroed()));
        let params_buffer = match sized {
            Some(sized) => sized.params.clone(),
            None => ctx.uniform_buffer("visible faces params", bytemuck::bytes_of(&params)),
        };
        let face_bytes = face_count as u64 * 4;
        let block_bytes = params.block_count as u64 * 4;
        let flags = ctx.storage_buffer_zeroed("visible flags", face_bytes);
        let block_sums = ctx.storage_buffer_zeroed("visible block sums", block_bytes);
        let total = ctx.storage_buffer_zeroed("visible total", 4);
        let ids = ctx.storage_buffer_zeroed("visible ids", face_bytes);
        let select_group = ctx.bind_group(
            "visible faces",
            &pipelines.select,
            &[
                &camera,
                &params_buffer,
                &mesh.exterior_faces,
                &flags,
                &block_sums,
                &mesh.points,
            ],
        );
        let scan_group = ctx.bind_group(
            "visible scan",
            &pipelines.scan,
            &[&params_buffer, &block_sums, &total],
        );
        let compact_group = ctx.bind_group(
            "visible compact",
            &pipelines.compact,
            &[&params_buffer, &flags, &block_sums, &ids],
        );
        Ok(Self {
            pipelines: pipelines.clone(),
            camera,
            flags,
            total,
            ids,
            select_group,
            scan_group,
            compact_group,
            grid,
            dispatch: sized.map(|s| s.dispatch.clone()),
            face_count,
            memory_bytes: 2 * face_bytes
                + block_bytes
                + 4
                + std::mem::size_of::<CameraUniform>() as u64
                + std::mem::size_of::<BlockParams>() as u64,
        })
    }

    /// Sets the camera of the next [`VisibleFaces::encode`].
    pub fn write_camera(&self, ctx: &GpuContext, camera: &CameraUniform) {
        ctx.queue
            .write_buffer(&self.camera, 0, bytemuck::bytes_of(camera));
    }

    /// Records the selection into `encoder` (one compute pass, three dispatches).
    pub fn encode(&self, encoder: &mut wgpu::CommandEncoder) {
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("visible faces"),
            timestamp_writes: None,
        });
        let [x, y] = self.grid;
        let dispatch = |pass: &mut wgpu::ComputePass| match &self.dispatch {
            Some(indirect) => pass.dispatch_workgroups_indirect(indirect, 0),
            None => pass.dispatch_workgroups(x, y, 1),
        };
        pass.set_pipeline(&self.pipelines.select);
        pass.set_bind_group(0, &self.select_group, &[]);
        dispatch(&mut pass);
        pass.set_pipeline(&self.pipelines.scan);
        pass.set_bind_group(0, &self.scan_group, &[]);
        pass.dispatch_workgroups(1, 1, 1);
        pass.set_pipeline(&self.pipelines.compact);
        pass.set_bind_group(0, &self.compact_group, &[]);
        dispatch(&mut pass);
    }

    /// Runs the selection for `camera` and waits for it (no readback).
    pub fn run(&self, ctx: &GpuContext, camera: &CameraUniform) -> Result<(), GpuError> {
        self.write_camera(ctx, camera);
        let mut encoder = ctx
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("visible faces"),
            });
        self.encode(&mut encoder);
        ctx.submit_and_wait(encoder)
    }

    /// Runs the selection and reads the visible face ids back (for tests and twins; a
    /// frame keeps them on the device).
    pub fn select_visible(
        &self,
        ctx: &GpuContext,
        camera: &CameraUniform,
    ) -> Result<Vec<u32>, GpuError> {
        self.run(ctx, camera)?;
        let total = ctx.read_u32s("visible total", &self.total, 1)?[0];
        if total > self.face_count {
            return Err(GpuError::Readback {
                label: "visible total".into(),
                message: format!("{total} visible of {} faces", self.face_count),
            });
        }
        ctx.read_u32s("visible ids", &self.ids, total as usize)
    }

    /// The per-face flags of the last run, read back (for tests).
    pub fn read_flags(&self, ctx: &GpuContext) -> Result<Vec<u32>, GpuError> {
        ctx.read_u32s("visible flags", &self.flags, self.face_count as usize)
    }

    /// The visible face ids, ascending, in the first `total[0]` entries.
    pub fn ids(&self) -> &wgpu::Buffer {
        &self.ids
    }

    /// `[0]`: how many faces are visible (usable as an indirect argument).
    pub fn total(&self) -> &wgpu::Buffer {
        &self.total
    }

    /// Bytes of the selection's buffers.
    pub fn memory_bytes(&self) -> u64 {
        self.memory_bytes
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn compaction_keeps_ascending_flagged_ids() {
        assert_eq!(cpu_compact(&[0, 1, 1, 0, 1]), vec![1, 2, 4]);
        assert!(cpu_compact(&[]).is_empty());
    }
}
