//! The pre-integration table on the device (shaders/preintegrate.wgsl builds it; its
//! twin and its layout are src/gpu/twin/preintegrate.rs): built from the TF buffer by
//! one compute pass, copied into the 3-D texture the march reads (binding 17), and
//! built again whenever the TF or the table's size changes — no host round trip.

use crate::gpu::device::{GpuContext, GpuError};
use crate::gpu::layout::{MarchParamsGpu, WORKGROUP_SIZE};
use crate::gpu::march::GpuTf;
use crate::gpu::shaders;
use crate::gpu::twin::preintegrate::TableLayout;

/// The shader file of the build.
pub const SHADER: &str = "preintegrate.wgsl";

/// The table as a 3-D `Rgba32Float` texture: x = front s, y = back s, z = length.
pub struct GpuPreintegratedTable {
    pub layout: TableLayout,
    _texture: wgpu::Texture,
    pub view: wgpu::TextureView,
}

fn texture(ctx: &GpuContext, label: &str, (x, y, z): (u32, u32, u32)) -> wgpu::Texture {
    ctx.device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d {
            width: x,
            height: y,
            depth_or_array_layers: z,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D3,
        format: wgpu::TextureFormat::Rgba32Float,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    })
}

/// Records the build of `layout`'s entries for the TF in `tf` into a new storage buffer.
fn encode_build(
    ctx: &GpuContext,
    tf: &GpuTf,
    layout: TableLayout,
    encoder: &mut wgpu::CommandEncoder,
) -> Result<wgpu::Buffer, GpuError> {
    let (n, m) = (layout.size, layout.lengths);
    let bytes = layout.entries() as u64 * 16;
    let max = ctx.limits.max_storage_buffer_binding_size;
    if bytes > max {
        return Err(GpuError::BufferTooLarge {
            what: format!("pre-integration table {n}² × {m}"),
            bytes,
            max,
        });
    }
    let source = shaders::resolve(SHADER)?;
    let pipeline = ctx.compute_pipeline_from_source(SHADER, &source)?;
    let params = MarchParamsGpu {
        tf_count: tf.count,
        preint_size: n,
        preint_lengths: m,
        preint_s0: layout.s0,
        preint_per_unit: layout.per_unit,
        preint_l_max: layout.l_max,
        ..bytemuck::Zeroable::zeroed()
    };
    let params = ctx.uniform_buffer("preintegrate params", bytemuck::bytes_of(&params));
    let values = ctx.storage_buffer_zeroed("preintegrate table", bytes);
    let bind_group = ctx.bind_group("preintegrate", &pipeline, &[&params, &tf.buffer, &values]);
    let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
        label: Some("preintegrate"),
        timestamp_writes: None,
    });
    pass.set_pipeline(&pipeline);
    pass.set_bind_group(0, &bind_group, &[]);
    pass.dispatch_workgroups((n * n).div_ceil(WORKGROUP_SIZE), m, 1);
    drop(pass);
    Ok(values)
}

fn new_encoder(ctx: &GpuContext) -> wgpu::CommandEncoder {
    ctx.device
        .create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("preintegrate"),
        })
}

impl GpuPreintegratedTable {
    /// Builds the table of `layout` for the TF in `tf`.
    pub fn build(ctx: &GpuContext, tf: &GpuTf, layout: TableLayout) -> Result<Self, GpuError> {
        let (n, m) = (layout.size, layout.lengths);
        let mut encoder = new_encoder(ctx);
        let values = encode_build(ctx, tf, layout, &mut encoder)?;
        let texture = texture(ctx, "pre-integration table", (n, n, m));
        // Rows of n texels, 16 bytes each: n a multiple of 16 keeps them the multiple of
        // 256 bytes a copy needs (TABLE_SIZES).
        encoder.copy_buffer_to_texture(
            wgpu::TexelCopyBufferInfo {
                buffer: &values,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(n * 16),
                    rows_per_image: Some(n),
                },
            },
            texture.as_image_copy(),
            wgpu::Extent3d {
                width: n,
                height: n,
                depth_or_array_layers: m,
            },
        );
        ctx.submit_and_wait(encoder)?;
        let view = texture.create_view(&wgpu::TextureViewDescriptor::default());
        Ok(Self {
            layout,
            _texture: texture,
            view,
        })
    }

    /// The entries the build computes, read back (the stage its twin checks:
    /// `crate::gpu::twin::preintegrate::PreintegratedTable::values`).
    pub fn compute_values(
        ctx: &GpuContext,
        tf: &GpuTf,
        layout: TableLayout,
    ) -> Result<Vec<[f32; 4]>, GpuError> {
        let mut encoder = new_encoder(ctx);
        let values = encode_build(ctx, tf, layout, &mut encoder)?;
        ctx.submit_and_wait(encoder)?;
        let bytes = ctx.read_buffer("preintegrate table", &values, layout.entries() as u64 * 16)?;
        Ok(bytemuck::pod_collect_to_vec(&bytes))
    }

    /// A 1 × 1 × 1 texture for the march's binding when it integrates otherwise.
    pub fn placeholder(ctx: &GpuContext) -> wgpu::TextureView {
        texture(ctx, "placeholder pre-integration table", (1, 1, 1))
            .create_view(&wgpu::TextureViewDescriptor::default())
    }
}
