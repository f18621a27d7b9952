//! Deep compositing of a partitioned frame on the GPU (Ma 1996 §3.5, in one process):
//! the parts' segments never leave the device. After each part's march, every pixel of
//! its window appends its live segment slots to one frame buffer and counts them
//! (shaders/segments_gather.wgsl); after the last part the entry lists' scan turns the
//! counts into per-pixel offsets, each segment moves to its pixel's range
//! (segments_fill.wgsl), and one invocation per pixel sorts its range and composites it
//! front to back (segments_composite.wgsl). The same count → scan → fill → sort shape
//! as the entry lists (src/gpu/entries.rs), whose scan pipelines it reuses.
//!
//! The CPU twin is src/composite/mod.rs: the same order (t_in, then part, then the
//! start's place in its part's list, which the part's t order already gives) and the
//! same arithmetic, so images agree to rounding (tests/partitioned.rs). A pixel with
//! more segments than the per-pixel sort handles (`MAX_PIXEL_ENTRIES`) makes the frame
//! fall back to the CPU: [`Composite::TooDeep`], then [`SegmentCompositor::read_segments`].

use crate::film::Image;
use crate::gpu::device::{GpuContext, GpuError};
use crate::gpu::entries::{EntriesPipelines, MAX_PIXEL_ENTRIES};
use crate::gpu::layout::{BlockParams, FrameSegmentGpu, SegmentGatherGpu};
use crate::gpu::renderer::RaySegment;

/// Bytes of one frame segment (shaders/segments_common.wgsl `FrameSegment`).
const FRAME_SEGMENT_BYTES: u64 = std::mem::size_of::<FrameSegmentGpu>() as u64;

/// Bits of a segment's key below its part id (segments_common.wgsl).
const SEGMENT_SLOT_BITS: u32 = 11;

/// The most parts a frame composited here may have: the pass that finds interleaved
/// pixels keeps the parts seen in a 128-bit set (more parts composite on the CPU).
pub const MAX_GPU_COMPOSITE_PARTS: usize = 128;

/// The compute pipelines of the compositor (the scan ones are the entry lists').
struct Pipelines {
    gather: wgpu::ComputePipeline,
    blocks: wgpu::ComputePipeline,
    scan: wgpu::ComputePipeline,
    offsets: wgpu::ComputePipeline,
    fill: wgpu::ComputePipeline,
    composite: wgpu::ComputePipeline,
}

/// What a finished frame gives.
#[derive(Debug)]
pub enum Composite {
    /// The composited image (depth: t_in of the first segment, rebased: see
    /// `crate::composite::add_eye_offsets`), the segments composited, the pixels with a
    /// segment and those whose segments interleave (3+ parts, one part's not contiguous).
    Done {
        image: Image,
        segments: u64,
        rays: u64,
        interleaved: u64,
    },
    /// A pixel had `longest` segments, more than the sort takes: composite on the CPU.
    TooDeep { longest: u32 },
}

/// The compositor's buffers for one image size. The frame buffer grows to the most
/// segments a frame has needed.
pub struct SegmentCompositor {
    ctx: GpuContext,
    pipelines: Pipelines,
    width: u32,
    height: u32,
    pixel_params: wgpu::Buffer,
    pixel_grid: [u32; 2],
    counts: wgpu::Buffer,
    offsets: wgpu::Buffer,
    cursors: wgpu::Buffer,
    block_sums: wgpu::Buffer,
    /// The scan's total, longest count above the sort's limit and wrap flag.
    status: wgpu::Buffer,
    /// Appended segments (and appends that found no room).
    cursor: wgpu::Buffer,
    frame: wgpu::Buffer,
    frame_capacity: u64,
    sorted: wgpu::Buffer,
    out_rgba: wgpu::Buffer,
    out_depth: wgpu::Buffer,
    tallies: wgpu::Buffer,
    fill_params: wgpu::Buffer,
    /// Appends this frame may have made at most (the sum of the windows' slots).
    reserved: u64,
}

impl SegmentCompositor {
    /// For `width` × `height` frames; `entries` gives the entry lists' scan pipelines.
    pub fn new(
        ctx: &GpuContext,
        entries: &EntriesPipelines,
        width: u32,
        height: u32,
    ) -> Result<Self, GpuError> {
        let [blocks, scan, offsets] = entries.scan().map(Clone::clone);
        let pipelines = Pipelines {
            gather: ctx.compute_pipeline("segments_gather.wgsl")?,
            blocks,
            scan,
            offsets,
            fill: ctx.compute_pipeline("segments_fill.wgsl")?,
            composite: ctx.compute_pipeline("segments_composite.wgsl")?,
        };
        let pixels = width as u64 * height as u64;
        let max = ctx.limits.max_compute_workgroups_per_dimension;
        let (params, pixel_grid) =
            BlockParams::new(pixels as u32, max).ok_or(GpuError::DispatchTooLarge {
                what: "the segment compositor",
                needed: pixels.div_ceil(crate::gpu::layout::WORKGROUP_SIZE as u64),
                max,
            })?;
        let pixel_bytes = pixels * 4;
        Ok(Self {
            ctx: ctx.clone(),
            pipelines,
            width,
            height,
            pixel_params: ctx.uniform_buffer("composite pixels", bytemuck::bytes_of(&params)),
            pixel_grid,
            counts: ctx.storage_buffer_zeroed("segment counts", pixel_bytes),
            offsets: ctx.storage_buffer_zeroed("segment offsets", pixel_bytes),
            cursors: ctx.storage_buffer_zeroed("segment cursors", pixel_bytes),
            block_sums: ctx
                .storage_buffer_zeroed("segment block sums", params.block_count as u64 * 4),
            status: ctx.storage_buffer_zeroed("segment status", 12),
            cursor: ctx.storage_buffer_zeroed("segment cursor", 8),
            frame: ctx.storage_buffer_zeroed("frame segments", FRAME_SEGMENT_BYTES),
            frame_capacity: 1,
            sorted: ctx.storage_buffer_zeroed("sorted segments", FRAME_SEGMENT_BYTES),
            out_rgba: ctx.storage_buffer_zeroed("composite rgba", pixels * 16),
            out_depth: ctx.storage_buffer_zeroed("composite depth", pixel_bytes),
            tallies: ctx.storage_buffer_zeroed("composite tallies", 12),
            fill_params: ctx.uniform_buffer(
                "segment fill params",
                bytemuck::bytes_of(&BlockParams::new(0, max).expect("one block").0),
            ),
            reserved: 0,
        })
    }

    pub fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    /// Starts a frame: no segments, no counts.
    pub fn begin(&mut self) -> Result<(), GpuError> {
        let mut encoder = self.encoder("composite begin");
        encoder.clear_buffer(&self.counts, 0, None);
        encoder.clear_buffer(&self.cursor, 0, None);
        self.ctx.queue.submit([encoder.finish()]);
        self.reserved = 0;
        Ok(())
    }

    /// Room for `slots` more segments (one part window's slots), grown before the gather
    /// that may append them; what the frame holds so far is kept.
    pub fn reserve(&mut self, slots: u64) -> Result<(), GpuError> {
        self.reserved += slots;
        if self.reserved <= self.frame_capacity {
            return Ok(());
        }
        let capacity = self.reserved.max(self.frame_capacity * 3 / 2);
        let bytes = capacity * FRAME_SEGMENT_BYTES;
        let max = self.max_binding();
        if bytes > max {
            return Err(GpuError::BufferTooLarge {
                what: "the frame's ray segments".into(),
                bytes,
                max,
            });
        }
        let grown = self.ctx.storage_buffer_zeroed("frame segments", bytes);
        let mut encoder = self.encoder("frame segments grow");
        encoder.copy_buffer_to_buffer(
            &self.frame,
            0,
            &grown,
            0,
            self.frame_capacity * FRAME_SEGMENT_BYTES,
        );
        self.ctx.queue.submit([encoder.finish()]);
        self.frame = grown;
        self.frame_capacity = capacity;
        Ok(())
    }

    fn max_binding(&self) -> u64 {
        let limits = &self.ctx.limits;
        limits
            .max_storage_buffer_binding_size
            .min(limits.max_buffer_size)
    }

    fn encoder(&self, label: &str) -> wgpu::CommandEncoder {
        self.ctx
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some(label) })
    }

    /// Records, after a part window's march in `encoder`, the gather of its slots: the
    /// window's uniform and the part's entry offsets (src/gpu/entries.rs), its segment
    /// slots (src/gpu/march.rs) and, with an eye start, where its eye slots begin.
    /// [`SegmentCompositor::reserve`] the window's slots first.
    pub fn encode_gather(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        part: u32,
        (window, window_pixels): (&wgpu::Buffer, u32),
        offsets: &wgpu::Buffer,
        slots: &wgpu::Buffer,
        eye_base: Option<u32>,
    ) {
        let gather = SegmentGatherGpu {
            part,
            has_eye: u32::from(eye_base.is_some()),
            eye_base: eye_base.unwrap_or(0),
            _pad: 0,
        };
        let gather = self
            .ctx
            .uniform_buffer("segment gather", bytemuck::bytes_of(&gather));
        let group = self.ctx.bind_group(
            "segment gather",
            &self.pipelines.gather,
            &[
                &self.pixel_params,
                &gather,
                window,
                offsets,
                slots,
                &self.frame,
                &self.cursor,
                &self.counts,
            ],
        );
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("segment gather"),
            timestamp_writes: None,
        });
        pass.set_pipeline(&self.pipelines.gather);
        pass.set_bind_group(0, &group, &[]);
        // The window's pixels only (segments_gather.wgsl counts from its first).
        let [x, y] = crate::gpu::entries::window_grid(self.pixel_grid[0], window_pixels);
        pass.dispatch_workgroups(x, y, 1);
    }

    /// After the last part's gather: the scan, then (when no pixel is too deep) the fill
    /// and the per-pixel sort and composite, and the image's readback.
    pub fn finish(&mut self) -> Result<Composite, GpuError> {
        let ctx = self.ctx.clone();
        let [px, py] = self.pixel_grid;
        let mut encoder = self.encoder("segment scan");
        encoder.clear_buffer(&self.status, 0, None);
        {
            let blocks = ctx.bind_group(
                "segment blocks",
                &self.pipelines.blocks,
                &[&self.pixel_params, &self.counts, &self.block_sums],
            );
            let scan = ctx.bind_group(
                "segment scan",
                &self.pipelines.scan,
                &[&self.pixel_params, &self.block_sums, &self.status],
            );
            let offsets = ctx.bind_group(
                "segment offsets",
                &self.pipelines.offsets,
                &[
                    &self.pixel_params,
                    &self.counts,
                    &self.block_sums,
                    &self.offsets,
                    &self.cursors,
                    &self.status,
                ],
            );
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("segment scan"),
                timestamp_writes: None,
            });
            pass.set_pipeline(&self.pipelines.blocks);
            pass.set_bind_group(0, &blocks, &[]);
            pass.dispatch_workgroups(px, py, 1);
            pass.set_pipeline(&self.pipelines.scan);
            pass.set_bind_group(0, &scan, &[]);
            pass.dispatch_workgroups(1, 1, 1);
            pass.set_pipeline(&self.pipelines.offsets);
            pass.set_bind_group(0, &offsets, &[]);
            pass.dispatch_workgroups(px, py, 1);
        }
        ctx.queue.submit([encoder.finish()]);
        let status = ctx.read_u32s("segment status", &self.status, 3)?;
        let cursor = ctx.read_u32s("segment cursor", &self.cursor, 2)?;
        let (total, longest, wrapped) = (status[0], status[1], status[2]);
        if cursor[1] != 0 || wrapped != 0 || total != cursor[0] {
            // `reserve` sizes the buffer for every slot, so this is a fault of ours.
            return Err(GpuError::Readback {
                label: "segment compositor".into(),
                message: format!(
                    "{} appends found no room ({} reserved), total {total} against {} \
                     appended, wrapped {wrapped}",
                    cursor[1], self.reserved, cursor[0]
                ),
            });
        }
        if longest > MAX_PIXEL_ENTRIES {
            return Ok(Composite::TooDeep { longest });
        }
        let sorted_bytes = (total as u64).max(1) * FRAME_SEGMENT_BYTES;
        if self.sorted.size() < sorted_bytes {
            self.sorted = ctx.storage_buffer_zeroed("sorted segments", sorted_bytes);
        }
        let max = ctx.limits.max_compute_workgroups_per_dimension;
        let (fill_params, fill_grid) =
            BlockParams::new(total, max).ok_or(GpuError::DispatchTooLarge {
                what: "the segment fill",
                needed: (total as u64).div_ceil(crate::gpu::layout::WORKGROUP_SIZE as u64),
                max,
            })?;
        ctx.queue
            .write_buffer(&self.fill_params, 0, bytemuck::bytes_of(&fill_params));
        let fill = ctx.bind_group(
            "segment fill",
            &self.pipelines.fill,
            &[&self.fill_params, &self.frame, &self.cursors, &self.sorted],
        );
        let composite = ctx.bind_group(
            "segment composite",
            &self.pipelines.composite,
            &[
                &self.pixel_params,
                &self.counts,
                &self.offsets,
                &self.sorted,
                &self.out_rgba,
                &self.out_depth,
                &self.tallies,
            ],
        );
        let mut encoder = self.encoder("segment composite");
        encoder.clear_buffer(&self.tallies, 0, None);
        {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("segment composite"),
                timestamp_writes: None,
            });
            if total > 0 {
                pass.set_pipeline(&self.pipelines.fill);
                pass.set_bind_group(0, &fill, &[]);
                pass.dispatch_workgroups(fill_grid[0], fill_grid[1], 1);
            }
            pass.set_pipeline(&self.pipelines.composite);
            pass.set_bind_group(0, &composite, &[]);
            pass.dispatch_workgroups(px, py, 1);
        }
        ctx.submit_and_wait(encoder)?;
        let pixels = self.width as usize * self.height as usize;
        let rgba = ctx.read_buffer("composite rgba", &self.out_rgba, pixels as u64 * 16)?;
        let depth = ctx.read_buffer("composite depth", &self.out_depth, pixels as u64 * 4)?;
        let tallies = ctx.read_u32s("composite tallies", &self.tallies, 3)?;
        let mut image = Image::new(self.width, self.height);
        image.rgba = bytemuck::pod_collect_to_vec(&rgba);
        image.depth = bytemuck::pod_collect_to_vec::<u8, f32>(&depth)
            .into_iter()
            .map(|d| if d >= f32::MAX { f32::INFINITY } else { d })
            .collect();
        debug_assert_eq!(tallies[2], 0, "part ids beyond MAX_GPU_COMPOSITE_PARTS");
        Ok(Composite::Done {
            image,
            segments: u64::from(total),
            rays: u64::from(tallies[0]),
            interleaved: u64::from(tallies[1]),
        })
    }

    /// The frame's segments on the host (after [`Composite::TooDeep`]), in append order.
    pub fn read_segments(&self) -> Result<Vec<RaySegment>, GpuError> {
        let cursor = self.ctx.read_u32s("segment cursor", &self.cursor, 2)?;
        let bytes = self.ctx.read_buffer(
            "frame segments",
            &self.frame,
            u64::from(cursor[0]) * FRAME_SEGMENT_BYTES,
        )?;
        let segments: Vec<FrameSegmentGpu> = bytemuck::pod_collect_to_vec(&bytes);
        Ok(segments
            .into_iter()
            .map(|s| RaySegment {
                pixel: s.pixel,
                part: s.key >> SEGMENT_SLOT_BITS,
                t_in: s.t_in,
                t_out: s.t_out,
                rgba: s.rgba,
            })
            .collect())
    }
}
