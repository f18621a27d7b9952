//! Adaptive image-space refinement (Levoy, "Volume rendering by adaptive refinement",
//! 1990): march only the anchors — the pixels at even column and row, a quarter of
//! them — then fill each other pixel from its two or four anchors where that is
//! known to be safe, and march the rest. A pixel is interpolated only when
//!
//! - its ray crosses as many candidate entry faces as each of its anchors' rays (the
//!   entry lists count them): a silhouette, a cavity, a hole, or with skipping the
//!   edge of a visible region, between them sends the pixel to the march;
//! - its anchors agree on whether anything was integrated; and
//! - the interpolation's estimated error is at most `error` in every channel: from the
//!   anchors one further out on each side, the cubic through four anchors in a line
//!   differs from the linear interpolation at the midpoint by (a − b − c + d)/16 (its
//!   Taylor error for a smooth image), summed over both axes for a pixel between four.
//!
//! Interpolated pixels take the mean of their anchors' premultiplied RGBA (bilinear at
//! the midpoint) and of their depths. Pixels without anchors two further out on each
//! side (the image's borders) are marched. What it can miss: a feature narrower than
//! two pixels that no anchor sees and that crosses no exterior face (a thin peak of the
//! TF inside the volume); `--no-refine` marches every pixel.
//!
//! Everything stays on the device: refine_decide.wgsl writes the interpolated pixels
//! into the march's image and appends the others to a list, refine_dispatch.wgsl turns
//! its count into the second march's indirect dispatch. Twin of the decision:
//! [`crate::film::refine::refine`].

pub use crate::film::refine::RefineCounts;
use crate::gpu::device::{GpuContext, GpuError};
use crate::gpu::layout::WORKGROUP_SIZE;

/// The default largest estimated interpolation error per channel (`render
/// --refine-error`): a twentieth of the tolerance helper's 2e-3 max abs, since the
/// estimate can be exceeded (the worst pixels measured at 512²: 3.6e-4 on the cube,
/// 4.4e-4 on the forebody) and early termination at 0.999 may take another 1e-3.
pub const DEFAULT_REFINE_ERROR: f32 = 1e-4;

/// Words before the listed pixels in the list: listed, interpolated.
pub const LIST_HEADER_WORDS: u64 = 2;

/// shaders/refine_common.wgsl `RefineParams` of a pass over `grid`.
fn refine_params(width: u32, height: u32, grid: [u32; 2], error: f32) -> [u32; 4] {
    [width, height, grid[0], error.to_bits()]
}

/// The cells, decide and dispatch pipelines with the buffers of one image size.
pub struct RefinePass {
    cells_pipeline: wgpu::ComputePipeline,
    cells_params: wgpu::Buffer,
    cells_grid: [u32; 2],
    /// refine_cells.wgsl's word per anchor cell.
    cells: wgpu::Buffer,
    decide: wgpu::ComputePipeline,
    dispatch_pipeline: wgpu::ComputePipeline,
    params: wgpu::Buffer,
    grid: [u32; 2],
    /// [0] listed, [1] interpolated, then the listed pixels.
    list: wgpu::Buffer,
    /// The second march's workgroups x, y, z.
    dispatch: wgpu::Buffer,
    march_grid: wgpu::Buffer,
    width: u32,
    height: u32,
}

impl RefinePass {
    /// For `width` × `height` images whose march runs `march_workgroups_x` workgroups
    /// along x.
    pub fn new(
        ctx: &GpuContext,
        width: u32,
        height: u32,
        march_workgroups_x: u32,
    ) -> Result<Self, GpuError> {
        let pixels = width as u64 * height as u64;
        let grid = ctx.dispatch_grid("refinement", pixels.div_ceil(WORKGROUP_SIZE as u64))?;
        let params = refine_params(width, height, grid, DEFAULT_REFINE_ERROR);
        let cell_count = width.div_ceil(2) as u64 * height.div_ceil(2) as u64;
        let cells_grid =
            ctx.dispatch_grid("refinement", cell_count.div_ceil(WORKGROUP_SIZE as u64))?;
        let cells_params = refine_params(width, height, cells_grid, DEFAULT_REFINE_ERROR);
        Ok(Self {
            cells_pipeline: ctx.compute_pipeline("refine_cells.wgsl")?,
            cells_params: ctx
                .uniform_buffer("refine cells params", bytemuck::bytes_of(&cells_params)),
            cells_grid,
            cells: ctx.storage_buffer_zeroed("refine cells", cell_count * 4),
            decide: ctx.compute_pipeline("refine_decide.wgsl")?,
            dispatch_pipeline: ctx.compute_pipeline("refine_dispatch.wgsl")?,
            params: ctx.uniform_buffer("refine params", bytemuck::bytes_of(&params)),
            grid,
            list: ctx.storage_buffer_zeroed("refine list", (LIST_HEADER_WORDS + pixels) * 4),
            dispatch: ctx.storage_buffer_zeroed("refine dispatch", 12),
            march_grid: ctx.uniform_buffer(
                "refine march grid",
                bytemuck::bytes_of(&[march_workgroups_x, 0, 0, 0]),
            ),
            width,
            height,
        })
    }

    /// The error bound of the next frames.
    pub fn set_error(&self, ctx: &GpuContext, error: f32) {
        for (buffer, grid) in [
            (&self.params, self.grid),
            (&self.cells_params, self.cells_grid),
        ] {
            let params = refine_params(self.width, self.height, grid, error);
            ctx.queue
                .write_buffer(buffer, 0, bytemuck::bytes_of(&params));
        }
    }

    /// Records the decision over the march's image `rgba` / `depth` (the anchors
    /// marched) with the entry lists' `offsets`, and the second march's dispatch.
    pub fn encode(
        &self,
        ctx: &GpuContext,
        encoder: &mut wgpu::CommandEncoder,
        offsets: &wgpu::Buffer,
        rgba: &wgpu::Buffer,
        depth: &wgpu::Buffer,
    ) {
        encoder.clear_buffer(&self.list, 0, Some(LIST_HEADER_WORDS * 4));
        let cells = ctx.bind_group(
            "refine cells",
            &self.cells_pipeline,
            &[&self.cells_params, offsets, depth, &self.cells, rgba],
        );
        let decide = ctx.bind_group(
            "refine decide",
            &self.decide,
            &[&self.params, offsets, rgba, depth, &self.list, &self.cells],
        );
        let dispatch = ctx.bind_group(
            "refine dispatch",
            &self.dispatch_pipeline,
            &[&self.list, &self.dispatch, &self.march_grid],
        );
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("refine"),
            timestamp_writes: None,
        });
        pass.set_pipeline(&self.cells_pipeline);
        pass.set_bind_group(0, &cells, &[]);
        pass.dispatch_workgroups(self.cells_grid[0], self.cells_grid[1], 1);
        pass.set_pipeline(&self.decide);
        pass.set_bind_group(0, &decide, &[]);
        pass.dispatch_workgroups(self.grid[0], self.grid[1], 1);
        pass.set_pipeline(&self.dispatch_pipeline);
        pass.set_bind_group(0, &dispatch, &[]);
        pass.dispatch_workgroups(1, 1, 1);
    }

    /// The list the second march reads (march.wgsl `refine_pixels`).
    pub fn list(&self) -> &wgpu::Buffer {
        &self.list
    }

    /// The second march's indirect dispatch.
    pub fn dispatch(&self) -> &wgpu::Buffer {
        &self.dispatch
    }
}
