//! Part frames ([`GpuRenderer::new_part`]): a frame cast into ray segments, one per
//! start (entry or eye), read back window by window to the host (optionally streamed to
//! a caller while the next window marches) or gathered on the device for compositing.

use super::{
    GpuFrameStats, GpuRenderError, GpuRenderOptions, GpuRenderer, GpuStageSeconds, SharedLists,
};
use crate::camera::Camera;
use crate::gpu::composite::SegmentCompositor;
use crate::gpu::device::{GpuContext, GpuError};
use crate::gpu::entries::{clip_windows, rows_pixels};
use crate::gpu::layout::{CameraUniform, EntryWindowGpu};
use crate::gpu::march::{MarchCounters, MarchMesh, COUNTERS, SEGMENT_BYTES};
use crate::gpu::twin::entries::EyeStart;
use std::time::Instant;

/// One segment of a ray through one part (src/composite/mod.rs composites them).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RaySegment {
    pub pixel: u32,
    pub part: u32,
    /// t of the first and last points integrated.
    pub t_in: f32,
    pub t_out: f32,
    /// Premultiplied RGB and alpha of the segment alone.
    pub rgba: [f32; 4],
}

/// Where a part frame's segments go as they are read back, window by window
/// ([`GpuRenderer::render_segments_streamed`]), so that a caller can deliver them while
/// the next window marches (src/dist/stream.rs).
pub trait SegmentStream {
    /// The segments of the pixels below `pixels_done` not given before, in pixel order.
    fn window(&mut self, segments: Vec<RaySegment>, pixels_done: u32);
    /// Called every [`IDLE_SLICE`] while the device works on a window.
    fn idle(&mut self) {}
}

/// Collects every segment.
impl SegmentStream for Vec<RaySegment> {
    fn window(&mut self, mut segments: Vec<RaySegment>, _pixels_done: u32) {
        self.append(&mut segments);
    }
}

/// How long a streamed frame waits on the device between [`SegmentStream::idle`] calls.
pub const IDLE_SLICE: std::time::Duration = std::time::Duration::from_micros(500);

impl GpuRenderer {
    /// One frame of a part ([`GpuRenderer::new_part`]): every start's segment, read back
    /// window by window. `eye` is the eye start, given by the caller to the one part that
    /// holds the eye's tet (as a tet of this part). `rows` (`begin..end`) casts only
    /// those rows (a rank's share of the part, src/balance); `None` casts all.
    #[allow(clippy::too_many_arguments)]
    pub fn render_segments(
        &mut self,
        camera: &Camera,
        width: u32,
        height: u32,
        options: &GpuRenderOptions,
        eye: Option<EyeStart>,
        part: u32,
        rows: Option<(u32, u32)>,
    ) -> Result<(Vec<RaySegment>, GpuFrameStats), GpuRenderError> {
        let mut segments = Vec::new();
        let sink = SegmentSink::Stream(&mut segments);
        let target = (part, rows);
        let stats = self.segments_to(camera, width, height, options, eye, target, sink)?;
        Ok((segments, stats))
    }

    /// [`GpuRenderer::render_segments`] with each window's segments given to `stream` as
    /// soon as they are read back, and `stream`'s idle work run while the device marches.
    #[allow(clippy::too_many_arguments)]
    pub fn render_segments_streamed(
        &mut self,
        camera: &Camera,
        width: u32,
        height: u32,
        options: &GpuRenderOptions,
        eye: Option<EyeStart>,
        part: u32,
        rows: Option<(u32, u32)>,
        stream: &mut dyn SegmentStream,
    ) -> Result<GpuFrameStats, GpuRenderError> {
        let sink = SegmentSink::Stream(stream);
        self.segments_to(camera, width, height, options, eye, (part, rows), sink)
    }

    /// [`GpuRenderer::render_segments`] with the segments left on the device: each
    /// window's are gathered into `compositor`'s frame (src/gpu/composite.rs) after its
    /// march, on the same device (`compositor` must be of this renderer's context).
    #[allow(clippy::too_many_arguments)]
    pub fn render_segments_on_device(
        &mut self,
        camera: &Camera,
        width: u32,
        height: u32,
        options: &GpuRenderOptions,
        eye: Option<EyeStart>,
        part: u32,
        rows: Option<(u32, u32)>,
        compositor: &mut SegmentCompositor,
    ) -> Result<GpuFrameStats, GpuRenderError> {
        let sink = SegmentSink::Device(compositor);
        self.segments_to(camera, width, height, options, eye, (part, rows), sink)
    }

    /// Part frames numbered `frame` (`None`: none) share one set of entry lists: the
    /// first builds them for every row (visible faces, count, scan, fill and sort) and
    /// keeps them on the device, and the frame's later tasks (other rows of this part,
    /// src/balance) only march their rows of them. A partitioned frame in one process
    /// numbers its frames so (src/gpu/partitioned.rs), since all its ranks' tasks of a
    /// part run on the one device; a frame whose lists need tiles is not shared.
    pub fn share_lists(&mut self, frame: Option<u64>) {
        self.share_frame = frame;
        if frame.is_none() {
            self.shared_lists = None;
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn segments_to(
        &mut self,
        camera: &Camera,
        width: u32,
        height: u32,
        options: &GpuRenderOptions,
        eye: Option<EyeStart>,
        (part, rows): (u32, Option<(u32, u32)>),
        mut sink: SegmentSink,
    ) -> Result<GpuFrameStats, GpuRenderError> {
        assert!(self.segment_mode, "render_segments needs a part renderer");
        if self.culls(camera, width, height) {
            return Ok(GpuFrameStats {
                pixels: width as u64 * height as u64,
                culled: true,
                ..GpuFrameStats::default()
            });
        }
        self.prepare(width, height)?;
        let start = Instant::now();
        let whole = CameraUniform::rebased(camera, width, height, self.mesh.origin, self.radius);
        let uniform = whole.with_rows(rows);
        let settings = self.march_settings(options)?;
        let pixels = width as u64 * height as u64;
        let cast_pixels = rows_pixels(rows, width, height);
        let reused = match self.share_frame {
            Some(f) => self
                .shared_lists
                .take()
                .filter(|s| s.frame == f && s.size == (width, height)),
            None => None,
        };
        let list_builds = u64::from(reused.is_none());
        // The lists this task marches: every pixel's offsets, its windows (clipped to its
        // rows), whether each window must still be filled, and the frame's longest
        // window's entries and pixels (where the eye slots begin, and how many).
        let (offsets, windows, fill, (eye_base, window_pixels)) = match reused {
            Some(shared) => {
                let windows = clip_windows(&[shared.window], cast_pixels);
                let slots = slot_extent(&shared.offsets, &[shared.window]);
                self.shared_lists = Some(shared);
                (None, windows, false, slots)
            }
            None => {
                // Shared lists cover every row; a task's own only its rows.
                let built_rows = if self.share_frame.is_some() {
                    None
                } else {
                    rows
                };
                let built = whole.with_rows(built_rows);
                let ctx = &self.ctx;
                let frame = self.frame.as_mut().expect("prepared above");
                self.visible.write_camera(ctx, &built);
                frame.entries.write_camera(ctx, &built);
                let mut enc = ctx
                    .device
                    .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                        label: Some("part count"),
                    });
                self.visible.encode(&mut enc);
                frame.entries.encode_count(&mut enc);
                ctx.queue.submit([enc.finish()]);
                frame.entries.set_rows(built_rows);
                frame.entries.read_total(ctx)?;
                let offsets = ctx.read_u32s(
                    "entry offsets",
                    frame.entries.offsets(),
                    pixels as usize + 1,
                )?;
                let built_windows = frame.entries.windows().to_vec();
                let slots = slot_extent(&offsets, &built_windows);
                match (self.share_frame, built_windows.as_slice()) {
                    (Some(f), &[window]) => {
                        // Fill and sort every row (no wait: the march follows in order;
                        // in the march's submission when this task casts every row),
                        // then keep the lists for the frame's other tasks.
                        let clipped = clip_windows(&[window], cast_pixels);
                        let fill_apart = clipped != [window];
                        if fill_apart {
                            let mut enc = ctx.device.create_command_encoder(
                                &wgpu::CommandEncoderDescriptor {
                                    label: Some("part fill"),
                                },
                            );
                            frame.entries.encode_fill(&mut enc);
                            ctx.queue.submit([enc.finish()]);
                        }
                        self.shared_lists = Some(SharedLists {
                            frame: f,
                            size: (width, height),
                            offsets,
                            window,
                        });
                        (None, clipped, !fill_apart, slots)
                    }
                    _ => (
                        Some(offsets),
                        clip_windows(&built_windows, cast_pixels),
                        true,
                        slots,
                    ),
                }
            }
        };
        let ctx = &self.ctx;
        let frame = self.frame.as_mut().expect("prepared above");
        let offsets: &[u32] = match &offsets {
            Some(own) => own,
            None => &self.shared_lists.as_ref().expect("kept above").offsets,
        };
        let march_mesh = MarchMesh {
            buffers: &self.mesh,
            textures: self.textures.as_ref(),
        };
        frame
            .march
            .set_segment_slots(ctx, eye_base, window_pixels as u64)?;
        frame
            .march
            .set_frame(ctx, &uniform, &self.tf, eye, &settings)?;
        let encoder = |label| {
            ctx.device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some(label) })
        };
        // View-dependent prep (visible faces, the raster's count and offsets) and ray
        // casting (the lists' fill, the march and the segments' readback).
        let view_dep = start.elapsed().as_secs_f64();
        let mut casting = 0.0;
        let mut entries = 0u64;
        let mut counters = None;
        let lists = frame.entry_lists();
        for (tile, window) in windows.iter().enumerate() {
            frame.entries.write_window(ctx, window);
            // The fill and the march in one submission (one wait): the fill is counted
            // with the casting.
            let lap = Instant::now();
            let mut enc = encoder("part fill and march");
            if fill {
                frame.entries.encode_fill(&mut enc);
            }
            let (begin, end) = (window.pixel_begin as usize, window.pixel_end as usize);
            let base = window.entry_base as u64;
            // The window's entries, at slots offsets − base; then the eye slots (read
            // only when there is an eye start).
            let (first, used) = (
                offsets[begin] as u64,
                (offsets[end] - offsets[begin]) as u64,
            );
            entries += used;
            let slots = if eye.is_some() {
                (first - base)..eye_base + (end - begin) as u64
            } else {
                (first - base)..(first - base + used)
            };
            frame.march.encode_window(
                ctx,
                &mut enc,
                march_mesh,
                &self.tf,
                &lists,
                tile == 0,
                window.pixels(),
            );
            if let SegmentSink::Device(compositor) = &mut sink {
                // At most one live segment per entry and per eye slot.
                let eye_slots = if eye.is_some() { end - begin } else { 0 };
                compositor.reserve(used + eye_slots as u64)?;
                compositor.encode_gather(
                    &mut enc,
                    part,
                    (frame.entries.window(), window.pixels()),
                    frame.entries.offsets(),
                    frame.march.segments(),
                    eye.map(|_| eye_base as u32),
                );
            }
            // The window's segments (to the host) and, after the last window, the
            // counters come back with the march's submission: one wait.
            let streamed = matches!(sink, SegmentSink::Stream(_)) && !slots.is_empty();
            let last_window = tile + 1 == windows.len();
            let segment_range = (
                frame.march.segments(),
                slots.start * SEGMENT_BYTES,
                (slots.end - slots.start) * SEGMENT_BYTES,
            );
            let counter_range = (frame.march.counters(), 0, COUNTERS as u64 * 4);
            let reads: Vec<_> = [(streamed, segment_range), (last_window, counter_range)]
                .into_iter()
                .filter_map(|(wanted, range)| wanted.then_some(range))
                .collect();
            let readback = ctx.record_readback("part segments and counters", &mut enc, &reads);
            sink.wait(ctx, enc)?;
            let mut read = readback.read()?.into_iter();
            let bytes = if streamed { read.next() } else { None };
            if last_window {
                let words = read.next().expect("the counters were read");
                counters = Some(MarchCounters::from_words(bytemuck::cast_slice(&words)));
            }
            let SegmentSink::Stream(stream) = &mut sink else {
                casting += lap.elapsed().as_secs_f64();
                continue;
            };
            let Some(bytes) = bytes else {
                stream.window(Vec::new(), end as u32);
                casting += lap.elapsed().as_secs_f64();
                continue;
            };
            let words: &[[f32; 8]] = bytemuck::cast_slice(&bytes);
            let mut segments = Vec::new();
            let mut take = |p: usize, slot: u64| {
                let w = words[(slot - slots.start) as usize];
                if w[7] != 0.0 {
                    segments.push(RaySegment {
                        pixel: p as u32,
                        part,
                        t_in: w[4],
                        t_out: w[5],
                        rgba: [w[0], w[1], w[2], w[3]],
                    });
                }
            };
            for p in begin..end {
                if eye.is_some() {
                    take(p, eye_base + (p - begin) as u64);
                }
                for e in offsets[p] as u64..offsets[p + 1] as u64 {
                    take(p, e - base);
                }
            }
            stream.window(segments, end as u32);
            casting += lap.elapsed().as_secs_f64();
        }
        let counters = counters.expect("at least one window");
        let seconds = GpuStageSeconds {
            raster: Some(view_dep),
            march: Some(casting),
            frame: start.elapsed().as_secs_f64(),
            ..GpuStageSeconds::default()
        };
        let mut stats = GpuFrameStats::of(
            pixels,
            entries.min(u32::MAX as u64) as u32,
            &counters,
            windows.len(),
            eye.is_some(),
            seconds,
        );
        stats.list_builds = list_builds;
        Ok(stats)
    }
}

/// The segment slots a frame's windows need: the most entries one window uses (the
/// eye slots follow them, so that a readback of a window's slots is no longer than it
/// needs), and the most pixels one window holds (one eye slot each).
fn slot_extent(offsets: &[u32], windows: &[EntryWindowGpu]) -> (u64, u32) {
    let entries = windows
        .iter()
        .map(|w| (offsets[w.pixel_end as usize] - w.entry_base) as u64)
        .max()
        .unwrap_or(0);
    let pixels = windows.iter().map(|w| w.pixels()).max().unwrap_or(0);
    (entries, pixels)
}

/// Where a part frame's segments go: read back to the host, or gathered on the device.
enum SegmentSink<'a> {
    Stream(&'a mut dyn SegmentStream),
    Device(&'a mut SegmentCompositor),
}

impl SegmentSink<'_> {
    /// Submits `enc` and waits, running a stream's idle work meanwhile.
    fn wait(&mut self, ctx: &GpuContext, enc: wgpu::CommandEncoder) -> Result<(), GpuError> {
        match self {
            SegmentSink::Stream(stream) => {
                ctx.submit_and_wait_idle(enc, IDLE_SLICE, &mut || stream.idle())
            }
            SegmentSink::Device(_) => ctx.submit_and_wait(enc),
        }
    }
}
