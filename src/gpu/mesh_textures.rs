//! How the march reads the mesh: from its storage buffers, or from 2-D texture copies
//! of them by texel fetches ([`MeshFetch`]).
//!
//! Why textures: Mesa 22.3's llvmpipe (lavapipe) lowers a storage-buffer load whose
//! index differs between lanes to a loop over the SIMD lanes that bounds-checks each
//! lane and inserts each component into the vector through the stack (a stalled
//! store-to-load forward per component; seen in the JIT code, where these loops held
//! about half of the march's samples). A texel fetch is one gather for all lanes. A tet
//! step loads 12 such components (the next tet's vertex ids and neighbours, its new
//! vertex); by texel fetches the same march takes about half the time on this CPU
//! (README, "A cheaper step"). Other drivers have no such cliff that we measured, so
//! there the march reads the buffers, as the passes before it do.
//!
//! The storage buffers stay the mesh's one upload: the textures are filled from them
//! on the device, by copies. Points and tets never change after the upload; the
//! neighbours are copied again whenever the march's change (skipping masks them anew for
//! each TF, and turning it on or off swaps the masked and the mesh's own). Element `i` of an array is texel
//! (`i % MESH_TEXTURE_WIDTH`, `i / MESH_TEXTURE_WIDTH`) — shaders/march.wgsl
//! `MESH_TEXTURE_SHIFT` is its log2.

use crate::gpu::device::GpuContext;
use crate::gpu::mesh_buffers::GpuMesh;

/// Texels per row of every mesh texture (a power of two, so the shader divides by a shift).
pub const MESH_TEXTURE_WIDTH: u32 = 4096;

/// Bytes per texel: one `vec4` of 32-bit values, as in the buffers.
const TEXEL_BYTES: u64 = 16;

/// Where the march's tet steps read the mesh arrays (points, tet vertex ids, neighbours).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MeshFetch {
    /// Storage-buffer loads.
    Buffer,
    /// Texel fetches from texture copies of the buffers.
    Texture,
}

impl MeshFetch {
    /// The faster of the two where it was measured: textures on a CPU adapter (lavapipe),
    /// buffers elsewhere; buffers too where the textures would exceed the device's
    /// texture size.
    pub fn auto(ctx: &GpuContext, mesh: &GpuMesh) -> Self {
        if ctx.info.device_type == wgpu::DeviceType::Cpu && MeshTextures::fit(ctx, mesh) {
            MeshFetch::Texture
        } else {
            MeshFetch::Buffer
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            MeshFetch::Buffer => "buffer",
            MeshFetch::Texture => "texture",
        }
    }
}

/// Texture copies of a mesh's points (`Rgba32Float`), tet vertex ids and neighbours
/// (`Rgba32Uint`), laid out as the module header says.
pub struct MeshTextures {
    points: Texture,
    tets: Texture,
    neighbors: Texture,
}

struct Texture {
    texture: wgpu::Texture,
    view: wgpu::TextureView,
    /// Elements (texels in use).
    count: u32,
}

impl MeshTextures {
    /// Whether `mesh`'s arrays fit textures of this device (rows ≤ its 2-D limit).
    pub fn fit(ctx: &GpuContext, mesh: &GpuMesh) -> bool {
        let max_rows = ctx.limits.max_texture_dimension_2d;
        let rows = |count: u32| count.div_ceil(MESH_TEXTURE_WIDTH).max(1);
        MESH_TEXTURE_WIDTH <= max_rows
            && rows(mesh.point_count) <= max_rows
            && rows(mesh.tet_count) <= max_rows
    }

    /// Textures sized for `mesh`'s arrays, filled from its buffers (submitted, not
    /// waited for: later submissions see them). Callers check [`MeshTextures::fit`].
    pub fn new(ctx: &GpuContext, mesh: &GpuMesh) -> Self {
        let make = |label, count, format| Texture::new(ctx, label, count, format);
        let textures = Self {
            points: make(
                "mesh points texture",
                mesh.point_count,
                wgpu::TextureFormat::Rgba32Float,
            ),
            tets: make(
                "mesh tets texture",
                mesh.tet_count,
                wgpu::TextureFormat::Rgba32Uint,
            ),
            neighbors: make(
                "mesh neighbors texture",
                mesh.tet_count,
                wgpu::TextureFormat::Rgba32Uint,
            ),
        };
        let mut encoder = encoder(ctx);
        textures.points.encode_copy(&mut encoder, &mesh.points);
        textures.tets.encode_copy(&mut encoder, &mesh.tets);
        textures
            .neighbors
            .encode_copy(&mut encoder, &mesh.neighbors);
        ctx.queue.submit([encoder.finish()]);
        textures
    }

    /// Copies `mesh`'s neighbours (of the tets these textures were made for) into the
    /// neighbours texture on the device; submitted, not waited for.
    pub fn copy_neighbors_from(&self, ctx: &GpuContext, mesh: &GpuMesh) {
        assert_eq!(self.tets.count, mesh.tet_count, "mesh textures vs mesh");
        let mut encoder = encoder(ctx);
        self.neighbors.encode_copy(&mut encoder, &mesh.neighbors);
        ctx.queue.submit([encoder.finish()]);
    }

    /// The views the march binds: points, tets, neighbours.
    pub fn views(&self) -> [&wgpu::TextureView; 3] {
        [&self.points.view, &self.tets.view, &self.neighbors.view]
    }

    /// Device bytes of the three textures.
    pub fn memory_bytes(&self) -> u64 {
        [&self.points, &self.tets, &self.neighbors]
            .iter()
            .map(|t| t.rows() as u64 * MESH_TEXTURE_WIDTH as u64 * TEXEL_BYTES)
            .sum()
    }

    /// 1 × 1 textures of the three formats, for a march that reads the buffers (its
    /// pipeline still declares the texture bindings).
    pub fn placeholder(ctx: &GpuContext) -> Self {
        let make = |label, format| Texture::new(ctx, label, 1, format);
        Self {
            points: make(
                "placeholder points texture",
                wgpu::TextureFormat::Rgba32Float,
            ),
            tets: make("placeholder tets texture", wgpu::TextureFormat::Rgba32Uint),
            neighbors: make(
                "placeholder neighbors texture",
                wgpu::TextureFormat::Rgba32Uint,
            ),
        }
    }
}

fn encoder(ctx: &GpuContext) -> wgpu::CommandEncoder {
    ctx.device
        .create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("mesh textures"),
        })
}

impl Texture {
    fn new(ctx: &GpuContext, label: &str, count: u32, format: wgpu::TextureFormat) -> Self {
        let rows = count.div_ceil(MESH_TEXTURE_WIDTH).max(1);
        let texture = ctx.device.create_texture(&wgpu::TextureDescriptor {
            label: Some(label),
            size: wgpu::Extent3d {
                width: MESH_TEXTURE_WIDTH,
                height: rows,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
            view_formats: &[],
        });
        let view = texture.create_view(&wgpu::TextureViewDescriptor::default());
        Self {
            texture,
            view,
            count,
        }
    }

    fn rows(&self) -> u32 {
        self.count.div_ceil(MESH_TEXTURE_WIDTH).max(1)
    }

    /// The buffer's `count` elements into the texture: the full rows in one copy, the
    /// last, partial row in another (a copy covers whole rows of its extent).
    fn encode_copy(&self, encoder: &mut wgpu::CommandEncoder, buffer: &wgpu::Buffer) {
        let full_rows = self.count / MESH_TEXTURE_WIDTH;
        let rest = self.count % MESH_TEXTURE_WIDTH;
        let row_bytes = MESH_TEXTURE_WIDTH as u64 * TEXEL_BYTES;
        let mut copy = |row: u32, width: u32, height: u32| {
            encoder.copy_buffer_to_texture(
                wgpu::TexelCopyBufferInfo {
                    buffer,
                    layout: wgpu::TexelCopyBufferLayout {
                        offset: row as u64 * row_bytes,
                        bytes_per_row: Some(row_bytes as u32),
                        rows_per_image: None,
                    },
                },
                wgpu::TexelCopyTextureInfo {
                    texture: &self.texture,
                    mip_level: 0,
                    origin: wgpu::Origin3d { x: 0, y: row, z: 0 },
                    aspect: wgpu::TextureAspect::All,
                },
                wgpu::Extent3d {
                    width,
                    height,
                    depth_or_array_layers: 1,
                },
            );
        };
        if full_rows > 0 {
            copy(0, MESH_TEXTURE_WIDTH, full_rows);
        }
        if rest > 0 {
            copy(full_rows, rest, 1);
        }
    }
}
