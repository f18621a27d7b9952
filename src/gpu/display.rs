//! A frame shown from the device: the march's premultiplied RGBA turned, on the GPU,
//! into an 8-bit texture holding exactly the bytes `tetcast render -o x.png` writes
//! (over the default black background), for a viewer to draw with no copy through the
//! host (shaders/display_rgba8.wgsl).
//!
//! The colour convention, fixed here: the texture is [`DISPLAY_FORMAT`], `Rgba8Unorm`,
//! not sRGB, so sampling it gives the PNG's byte / 255 with no decode; egui treats
//! texture values as already gamma-encoded and writes them unchanged to the non-sRGB
//! framebuffer it prefers, so the screen shows the PNG's bytes.

use crate::gpu::device::{pipeline_from_source, GpuContext, GpuError};
use crate::gpu::layout::WORKGROUP_SIZE;
use crate::gpu::shaders;

/// The display texture's format: the PNG's bytes, no sRGB transfer (see the module).
pub const DISPLAY_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;

/// Keep in sync with `DisplayParams` in shaders/display_rgba8.wgsl.
#[repr(C)]
#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct DisplayParams {
    width: u32,
    height: u32,
    row_pixels: u32,
    workgroups_x: u32,
}

/// The buffers and texture of one image size.
struct Target {
    width: u32,
    height: u32,
    row_pixels: u32,
    params: wgpu::Buffer,
    packed: wgpu::Buffer,
    texture: wgpu::Texture,
    grid: [u32; 2],
}

/// The display pass and the texture it writes, made again when the size changes.
pub struct DisplayPass {
    pipeline: wgpu::ComputePipeline,
    target: Option<Target>,
}

impl DisplayPass {
    pub fn new(ctx: &GpuContext) -> Result<Self, GpuError> {
        Ok(Self {
            pipeline: ctx.compute_pipeline("display_rgba8.wgsl")?,
            target: None,
        })
    }

    /// Encodes the conversion of `rgba` (a `width` × `height` frame, `vec4<f32>` per
    /// pixel, row 0 at the top) into the display texture, which it returns (a new one
    /// when the size changed: TEXTURE_BINDING, COPY_SRC and COPY_DST).
    pub fn encode(
        &mut self,
        ctx: &GpuContext,
        encoder: &mut wgpu::CommandEncoder,
        rgba: &wgpu::Buffer,
        width: u32,
        height: u32,
    ) -> Result<wgpu::Texture, GpuError> {
        if self
            .target
            .as_ref()
            .is_none_or(|t| (t.width, t.height) != (width, height))
        {
            self.target = Some(Self::target(ctx, width, height)?);
        }
        let t = self.target.as_ref().expect("made above");
        let bind_group = ctx.bind_group("display", &self.pipeline, &[&t.params, rgba, &t.packed]);
        {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("display"),
                timestamp_writes: None,
            });
            pass.set_pipeline(&self.pipeline);
            pass.set_bind_group(0, &bind_group, &[]);
            pass.dispatch_workgroups(t.grid[0], t.grid[1], 1);
        }
        encoder.copy_buffer_to_texture(
            wgpu::TexelCopyBufferInfo {
                buffer: &t.packed,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(t.row_pixels * 4),
                    rows_per_image: Some(height),
                },
            },
            t.texture.as_image_copy(),
            wgpu::Extent3d {
                width,
                height,
                depth_or_array_layers: 1,
            },
        );
        Ok(t.texture.clone())
    }

    fn target(ctx: &GpuContext, width: u32, height: u32) -> Result<Target, GpuError> {
        // Texture copies want rows of a multiple of 256 bytes.
        let row_pixels = width.next_multiple_of(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT / 4);
        let pixels = width as u64 * height as u64;
        let grid = ctx.dispatch_grid("the display pass", pixels.div_ceil(WORKGROUP_SIZE as u64))?;
        let params = DisplayParams {
            width,
            height,
            row_pixels,
            workgroups_x: grid[0],
        };
        let texture = display_texture(ctx, "display", width, height);
        Ok(Target {
            width,
            height,
            row_pixels,
            params: ctx.uniform_buffer("display params", bytemuck::bytes_of(&params)),
            packed: ctx
                .storage_buffer_zeroed("display bytes", row_pixels as u64 * height as u64 * 4),
            texture,
            grid,
        })
    }
}

/// Draws display textures into a UI's colour target (shaders/display_blit.wgsl): a
/// triangle over the render pass's viewport, each fragment the texel under it, no
/// filter, no blend. At 1:1 the target gets the texture's bytes exactly (a non-sRGB
/// target: the colour convention above); a larger viewport shows a small frame's pixels
/// as blocks. On llvmpipe this costs a fraction of a textured egui quad per pixel.
pub struct DisplayBlit {
    pipeline: wgpu::RenderPipeline,
}

impl DisplayBlit {
    /// The blit into targets of `format`, on `device`.
    pub fn new(device: &wgpu::Device, format: wgpu::TextureFormat) -> Result<Self, GpuError> {
        const SHADER: &str = "display_blit.wgsl";
        let source = shaders::resolve(SHADER)?;
        let pipeline = pipeline_from_source(device, SHADER, &source, |module| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(SHADER),
                layout: None,
                vertex: wgpu::VertexState {
                    module,
                    entry_point: Some(shaders::VERTEX_ENTRY_POINT),
                    compilation_options: Default::default(),
                    buffers: &[],
                },
                primitive: wgpu::PrimitiveState::default(),
                depth_stencil: None,
                multisample: wgpu::MultisampleState::default(),
                fragment: Some(wgpu::FragmentState {
                    module,
                    entry_point: Some(shaders::FRAGMENT_ENTRY_POINT),
                    compilation_options: Default::default(),
                    targets: &[Some(wgpu::ColorTargetState {
                        format,
                        blend: None,
                        write_mask: wgpu::ColorWrites::ALL,
                    })],
                }),
                multiview_mask: None,
                cache: None,
            })
        })?;
        Ok(Self { pipeline })
    }

    /// The bind group that draws `texture` (a [`DISPLAY_FORMAT`] texture).
    pub fn bind(&self, device: &wgpu::Device, texture: &wgpu::Texture) -> wgpu::BindGroup {
        let view = texture.create_view(&wgpu::TextureViewDescriptor::default());
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("display blit"),
            layout: &self.pipeline.get_bind_group_layout(0),
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::TextureView(&view),
            }],
        })
    }

    /// Draws the texture of `bind_group` over `pass`'s current viewport.
    pub fn draw(&self, pass: &mut wgpu::RenderPass<'_>, bind_group: &wgpu::BindGroup) {
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, bind_group, &[]);
        pass.draw(0..3, 0..1);
    }
}

/// A [`DISPLAY_FORMAT`] texture of `width × height`, as the display pass writes it: drawn
/// by the UI, written by copies, read back by tests.
fn display_texture(ctx: &GpuContext, label: &str, width: u32, height: u32) -> wgpu::Texture {
    ctx.device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: DISPLAY_FORMAT,
        usage: wgpu::TextureUsages::TEXTURE_BINDING
            | wgpu::TextureUsages::COPY_DST
            | wgpu::TextureUsages::COPY_SRC,
        view_formats: &[],
    })
}

/// The display pass's host twin for an image already on the host (one composited
/// there, as the partitioned renderer's is): the texture the pass would make of it, the
/// bytes of the CLI's PNG over black. An empty image gives a 1×1 black texture.
pub fn upload_image(ctx: &GpuContext, image: &crate::film::Image) -> wgpu::Texture {
    let (width, height) = (image.width.max(1), image.height.max(1));
    let texture = display_texture(ctx, "display (host image)", width, height);
    let mut bytes: Vec<u8> = image
        .rgba
        .iter()
        .flat_map(|p| [to_u8_twin(p[0]), to_u8_twin(p[1]), to_u8_twin(p[2]), 255])
        .collect();
    bytes.resize(4 * width as usize * height as usize, 0);
    ctx.queue.write_texture(
        texture.as_image_copy(),
        &bytes,
        wgpu::TexelCopyBufferLayout {
            offset: 0,
            bytes_per_row: Some(4 * width),
            rows_per_image: Some(height),
        },
        wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        },
    );
    texture
}

/// CPU twin of the shader's `to_u8`: round(clamp(x, 0, 1) · 255), ties up, NaN → 0, in
/// f64 as the PNG writer does it (exact: x · 255 needs 32 of f64's 53 bits).
pub fn to_u8_twin(x: f32) -> u8 {
    (f64::from(x).clamp(0.0, 1.0) * 255.0).round() as u8
}

/// Reads a [`DISPLAY_FORMAT`] texture back as `width · height · 4` bytes, rows from the
/// top (tests; it waits for the device).
pub fn read_texture(ctx: &GpuContext, texture: &wgpu::Texture) -> Result<Vec<u8>, GpuError> {
    let (width, height) = (texture.width(), texture.height());
    let row_bytes = (width * 4).next_multiple_of(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT);
    let buffer = ctx.storage_buffer_zeroed("display readback", row_bytes as u64 * height as u64);
    let mut encoder = ctx
        .device
        .create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("display readback"),
        });
    encoder.copy_texture_to_buffer(
        texture.as_image_copy(),
        wgpu::TexelCopyBufferInfo {
            buffer: &buffer,
            layout: wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(row_bytes),
                rows_per_image: Some(height),
            },
        },
        wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        },
    );
    ctx.submit_and_wait(encoder)?;
    let bytes = ctx.read_buffer("display", &buffer, row_bytes as u64 * height as u64)?;
    Ok(bytes
        .chunks(row_bytes as usize)
        .flat_map(|row| &row[..width as usize * 4])
        .copied()
        .collect())
}
