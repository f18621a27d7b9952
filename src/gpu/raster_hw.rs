//! The measured alternative to the compute count pass, **not used by the renderer**: the
//! per-pixel entry counts (pass 1 of [`crate::gpu::entries`]) drawn by the hardware
//! rasterizer, a fragment shader appending with `atomicAdd` (shaders/raster_hw_count.wgsl),
//! beside [`ComputeCount`], the existing compute count pass (raster_count.wgsl) on its
//! own, so that benches/raster_compare.rs can time the two on the same frames and
//! tests/gpu_raster_hw.rs can compare their counts.
//!
//! What the hardware path needs (wgpu 30, Vulkan):
//! - no feature beyond the defaults: storage buffers read in the vertex stage (downlevel
//!   `VERTEX_STORAGE`) and written in the fragment stage (downlevel
//!   `FRAGMENT_WRITABLE_STORAGE`, Vulkan `fragmentStoresAndAtomics`), both checked here;
//!   the vertex stage only reads (no `VERTEX_WRITABLE_STORAGE`). wgpu 30 has no
//!   per-stage storage limit apart from `max_storage_buffers_per_shader_stage`, which the
//!   device already raises to the adapter's (the vertex stage binds 4, the fragment 1);
//! - a colour attachment (a render pass without one is refused, `MissingAttachments`).
//!   wgpu 30 accepts a viewport larger than the attachment, but the render area and the
//!   default scissor are the attachment's, and a scissor cannot exceed it, so a 1 × 1
//!   dummy only counts pixel (0, 0): the attachment must be image-sized
//!   ([`HwAttachment::Full`], R8, writes masked off, cleared and discarded).
//!   [`HwAttachment::Tiny`] is kept to show it;
//! - the visible count from the GPU: the selection's `total[0]` is copied into an
//!   indirect-args buffer `[3, total, 0, 0]` and drawn with `draw_indirect`, 3 vertices
//!   per instance, one instance per visible face ([`HwDraw::Indirect`]); or, as the
//!   compute raster does, 3 × exterior-face-count vertices drawn directly with the slots
//!   past the visible count dropped in the vertex shader ([`HwDraw::Flat`]).
//!
//! Culling is off (the selection already chose the faces) and there is no depth.
//!
//! Measured on lavapipe (benches/raster_compare.rs): the hardware count is slower on the
//! demo views at 256² (many small faces: per-triangle setup dominates) and faster once
//! faces cover more pixels (512², zoomed views). [`ComputeCount`] is the renderer's
//! compute count (the grid pass, then the count on its row bands, src/gpu/entries.rs):
//! the bands keep every invocation under llvmpipe's limit of 65,535 loop trips (Mesa
//! gallivm `LP_MAX_TGSI_LOOP_ITERATIONS`), which a one-invocation-per-face count broke
//! on faces over 65k pixels; this pass has no loop.

use crate::gpu::device::{GpuContext, GpuError};
use crate::gpu::layout::{BlockParams, CameraUniform, WORKGROUP_SIZE};
use crate::gpu::mesh_buffers::GpuMesh;
use crate::gpu::shaders::{self, FRAGMENT_ENTRY_POINT, VERTEX_ENTRY_POINT};
use crate::gpu::visible_faces::VisibleFaces;
use bytemuck::Zeroable;

/// The shader file of the hardware count pass.
pub const SHADER: &str = "raster_hw_count.wgsl";

/// The format of the dummy colour attachment (never written: write mask empty).
pub const TARGET_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R8Unorm;

/// How the hardware pass gets its face count.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HwDraw {
    /// `draw_indirect` with `[3, visible total, 0, 0]`, the total copied on the GPU.
    Indirect,
    /// `draw(0 .. 3 × exterior faces)`, slots past the visible total dropped.
    Flat,
}

/// The size of the dummy colour attachment.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HwAttachment {
    /// The image's size: every pixel can be rasterized.
    Full,
    /// 1 × 1 with the image-sized viewport: only pixel (0, 0) is rasterized.
    Tiny,
}

/// The compiled render pipeline of the hardware count (made once per device).
#[derive(Clone)]
pub struct HwCountPipeline {
    pipeline: wgpu::RenderPipeline,
}

impl HwCountPipeline {
    /// The pipeline of raster_hw_count.wgsl; refuses an adapter without storage buffers
    /// in the vertex stage or writable ones in the fragment stage.
    pub fn new(ctx: &GpuContext) -> Result<Self, GpuError> {
        let needed =
            wgpu::DownlevelFlags::VERTEX_STORAGE | wgpu::DownlevelFlags::FRAGMENT_WRITABLE_STORAGE;
        let have = ctx.adapter.get_downlevel_capabilities().flags;
        if !have.contains(needed) {
            return Err(GpuError::Pipeline {
                label: SHADER.to_string(),
                message: format!(
                    "the adapter lacks {:?} (storage buffers in the vertex and fragment stages)",
                    needed - have
                ),
            });
        }
        let source = shaders::resolve(SHADER)?;
        let pipeline = ctx.pipeline_from_source(SHADER, &source, |module| {
            ctx.device
                .create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                    label: Some(SHADER),
                    layout: None,
                    vertex: wgpu::VertexState {
                        module,
                        entry_point: Some(VERTEX_ENTRY_POINT),
                        compilation_options: Default::default(),
                        buffers: &[],
                    },
                    primitive: wgpu::PrimitiveState {
                        topology: wgpu::PrimitiveTopology::TriangleList,
                        cull_mode: None,
                        ..Default::default()
                    },
                    depth_stencil: None,
                    multisample: wgpu::MultisampleState::default(),
                    fragment: Some(wgpu::FragmentState {
                        module,
                        entry_point: Some(FRAGMENT_ENTRY_POINT),
                        compilation_options: Default::default(),
                        targets: &[Some(wgpu::ColorTargetState {
                            format: TARGET_FORMAT,
                            blend: None,
                            write_mask: wgpu::ColorWrites::empty(),
                        })],
                    }),
                    multiview_mask: None,
                    cache: None,
                })
        })?;
        Ok(Self { pipeline })
    }
}

/// The hardware count's buffers for one mesh, its selection and one image size.
pub struct HwCount {
    pipeline: wgpu::RenderPipeline,
    width: u32,
    height: u32,
    camera: wgpu::Buffer,
    counts: wgpu::Buffer,
    /// `[3, visible total, 0, 0]`: the indirect draw's arguments.
    args: wgpu::Buffer,
    visible_total: wgpu::Buffer,
    group: wgpu::BindGroup,
    target: wgpu::TextureView,
    exterior_face_count: u32,
}

impl HwCount {
    /// Buffers for counting the faces `visible` selects from `mesh` in a `width` ×
    /// `height` image, with an `attachment`-sized dummy target.
    pub fn new(
        ctx: &GpuContext,
        pipeline: &HwCountPipeline,
        mesh: &GpuMesh,
        visible: &VisibleFaces,
        width: u32,
        height: u32,
        attachment: HwAttachment,
    ) -> Self {
        let camera = ctx.uniform_buffer(
            "hw count camera",
            bytemuck::bytes_of(&CameraUniform::zeroed()),
        );
        let counts = ctx.storage_buffer_zeroed("hw counts", width as u64 * height as u64 * 4);
        // Zeroed storage buffers carry INDIRECT usage; [1] is set per encode.
        let args = ctx.storage_buffer_zeroed("hw count draw args", 16);
        ctx.queue
            .write_buffer(&args, 0, bytemuck::cast_slice(&[3u32, 0, 0, 0]));
        let layout = pipeline.pipeline.get_bind_group_layout(0);
        let buffers = [
            &camera,
            visible.total(),
            visible.ids(),
            &mesh.exterior_faces,
            &mesh.points,
            &counts,
        ];
        let entries: Vec<wgpu::BindGroupEntry> = buffers
            .iter()
            .enumerate()
            .map(|(i, b)| wgpu::BindGroupEntry {
                binding: i as u32,
                resource: b.as_entire_binding(),
            })
            .collect();
        let group = ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("hw count"),
            layout: &layout,
            entries: &entries,
        });
        let (tw, th) = match attachment {
            HwAttachment::Full => (width.max(1), height.max(1)),
            HwAttachment::Tiny => (1, 1),
        };
        let target = ctx
            .device
            .create_texture(&wgpu::TextureDescriptor {
                label: Some("hw count dummy target"),
                size: wgpu::Extent3d {
                    width: tw,
                    height: th,
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format: TARGET_FORMAT,
                usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
                view_formats: &[],
            })
            .create_view(&wgpu::TextureViewDescriptor::default());
        Self {
            pipeline: pipeline.pipeline.clone(),
            width,
            height,
            camera,
            counts,
            args,
            visible_total: visible.total().clone(),
            group,
            target,
            exterior_face_count: mesh.exterior_face_count,
        }
    }

    /// Sets the camera of the next encode; its width and height must be this pass's.
    pub fn write_camera(&self, ctx: &GpuContext, camera: &CameraUniform) {
        debug_assert_eq!((camera.width, camera.height), (self.width, self.height));
        ctx.queue
            .write_buffer(&self.camera, 0, bytemuck::bytes_of(camera));
    }

    /// Records zeroing the counts.
    pub fn encode_clear(&self, encoder: &mut wgpu::CommandEncoder) {
        encoder.clear_buffer(&self.counts, 0, None);
    }

    /// Records the count pass (after the selection; the counts must be zeroed).
    pub fn encode(&self, encoder: &mut wgpu::CommandEncoder, draw: HwDraw) {
        if draw == HwDraw::Indirect {
            encoder.copy_buffer_to_buffer(&self.visible_total, 0, &self.args, 4, 4);
        }
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("hw count"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: &self.target,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                    store: wgpu::StoreOp::Discard,
                },
            })],
            depth_stencil_attachment: None,
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_viewport(0.0, 0.0, self.width as f32, self.height as f32, 0.0, 1.0);
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &self.group, &[]);
        match draw {
            HwDraw::Indirect => pass.draw_indirect(&self.args, 0),
            HwDraw::Flat => pass.draw(0..3 * self.exterior_face_count, 0..1),
        }
    }

    /// Zeroes the counts, counts for `camera` and waits (the selection for the same
    /// camera must have been submitted).
    pub fn run(
        &self,
        ctx: &GpuContext,
        camera: &CameraUniform,
        draw: HwDraw,
    ) -> Result<(), GpuError> {
        self.write_camera(ctx, camera);
        let mut encoder = ctx
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("hw count"),
            });
        self.encode_clear(&mut encoder);
        self.encode(&mut encoder, draw);
        ctx.submit_and_wait(encoder)
    }

    /// `[p]`: how many visible faces cover pixel `p = j · width + i`.
    pub fn counts(&self) -> &wgpu::Buffer {
        &self.counts
    }

    /// The counts of the last run, read back.
    pub fn read_counts(&self, ctx: &GpuContext) -> Result<Vec<u32>, GpuError> {
        let pixels = self.width as usize * self.height as usize;
        ctx.read_u32s("hw counts", &self.counts, pixels)
    }
}

/// The renderer's compute count on its own — raster_grid.wgsl (which counts the faces
/// of one band itself), raster_dispatch.wgsl, then raster_count.wgsl on that grid (the
/// taller faces), bound and dispatched as [`crate::gpu::entries::Entries::encode_count`]
/// does, with its own counts — the baseline the hardware count is measured against.
pub struct ComputeCount {
    grid_pipeline: wgpu::ComputePipeline,
    dispatch_pipeline: wgpu::ComputePipeline,
    pipeline: wgpu::ComputePipeline,
    width: u32,
    height: u32,
    camera: wgpu::Buffer,
    counts: wgpu::Buffer,
    /// The (x, y, z) workgroups of the count, written by raster_dispatch.wgsl.
    draw_grid: wgpu::Buffer,
    drawn_status: wgpu::Buffer,
    grid_group: wgpu::BindGroup,
    dispatch_group: wgpu::BindGroup,
    group: wgpu::BindGroup,
    grid: [u32; 2],
}

impl ComputeCount {
    pub fn new(
        ctx: &GpuContext,
        mesh: &GpuMesh,
        visible: &VisibleFaces,
        width: u32,
        height: u32,
    ) -> Result<Self, GpuError> {
        let grid_pipeline = ctx.compute_pipeline("raster_grid.wgsl")?;
        let dispatch_pipeline = ctx.compute_pipeline("raster_dispatch.wgsl")?;
        let pipeline = ctx.compute_pipeline("raster_count.wgsl")?;
        let max = ctx.limits.max_compute_workgroups_per_dimension;
        let (params, grid) =
            BlockParams::new(mesh.exterior_face_count, max).ok_or(GpuError::DispatchTooLarge {
                what: "the raster",
                needed: (mesh.exterior_face_count as u64).div_ceil(WORKGROUP_SIZE as u64),
                max,
            })?;
        let camera = ctx.uniform_buffer(
            "compute count camera",
            bytemuck::bytes_of(&CameraUniform::zeroed()),
        );
        let params = ctx.uniform_buffer("compute count params", bytemuck::bytes_of(&params));
        let counts = ctx.storage_buffer_zeroed("compute counts", width as u64 * height as u64 * 4);
        let draw_grid = ctx.storage_buffer_zeroed("compute count grid", 12);
        let drawn = ctx.storage_buffer_zeroed(
            "compute count drawn faces",
            mesh.exterior_face_count.max(1) as u64 * 4,
        );
        let drawn_status = ctx.storage_buffer_zeroed("compute count drawn status", 12);
        let grid_group = ctx.bind_group(
            "compute count grid",
            &grid_pipeline,
            &[
                &camera,
                &params,
                visible.total(),
                visible.ids(),
                &mesh.exterior_faces,
                &mesh.points,
                &counts,
                &drawn,
                &drawn_status,
            ],
        );
        let dispatch_group = ctx.bind_group(
            "compute count dispatch",
            &dispatch_pipeline,
            &[&params, &drawn_status, &draw_grid],
        );
        let group = ctx.bind_group(
            "compute count",
            &pipeline,
            &[
                &camera,
                &params,
                &drawn_status,
                &drawn,
                &mesh.exterior_faces,
                &mesh.points,
                &counts,
            ],
        );
        Ok(Self {
            grid_pipeline,
            dispatch_pipeline,
            pipeline,
            width,
            height,
            camera,
            counts,
            draw_grid,
            drawn_status,
            grid_group,
            dispatch_group,
            group,
            grid,
        })
    }

    /// Sets the camera of the next encode; its width and height must be this pass's.
    pub fn write_camera(&self, ctx: &GpuContext, camera: &CameraUniform) {
        debug_assert_eq!((camera.width, camera.height), (self.width, self.height));
        ctx.queue
            .write_buffer(&self.camera, 0, bytemuck::bytes_of(camera));
    }

    /// Records zeroing the counts, the grid and the drawn list's status.
    pub fn encode_clear(&self, encoder: &mut wgpu::CommandEncoder) {
        encoder.clear_buffer(&self.counts, 0, None);
        encoder.clear_buffer(&self.draw_grid, 0, None);
        encoder.clear_buffer(&self.drawn_status, 0, None);
    }

    /// Records the grid pass and the count dispatched on it, as the renderer's raster
    /// stage runs them (after the selection; counts and grid must be zeroed).
    pub fn encode(&self, encoder: &mut wgpu::CommandEncoder) {
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("compute count"),
            timestamp_writes: None,
        });
        pass.set_pipeline(&self.grid_pipeline);
        pass.set_bind_group(0, &self.grid_group, &[]);
        pass.dispatch_workgroups(self.grid[0], self.grid[1], 1);
        pass.set_pipeline(&self.dispatch_pipeline);
        pass.set_bind_group(0, &self.dispatch_group, &[]);
        pass.dispatch_workgroups(1, 1, 1);
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &self.group, &[]);
        pass.dispatch_workgroups_indirect(&self.draw_grid, 0);
    }

    /// Zeroes the counts, counts for `camera` and waits.
    pub fn run(&self, ctx: &GpuContext, camera: &CameraUniform) -> Result<(), GpuError> {
        self.write_camera(ctx, camera);
        let mut encoder = ctx
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("compute count"),
            });
        self.encode_clear(&mut encoder);
        self.encode(&mut encoder);
        ctx.submit_and_wait(encoder)
    }

    /// `[p]`: how many visible faces cover pixel `p`.
    pub fn counts(&self) -> &wgpu::Buffer {
        &self.counts
    }

    /// The counts of the last run, read back.
    pub fn read_counts(&self, ctx: &GpuContext) -> Result<Vec<u32>, GpuError> {
        let pixels = self.width as usize * self.height as usize;
        ctx.read_u32s("compute counts", &self.counts, pixels)
    }
}
