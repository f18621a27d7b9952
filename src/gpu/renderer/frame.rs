//! An image frame ([`GpuRenderer::render`], [`GpuRenderer::render_on_device`],
//! [`GpuRenderer::render_instrumented`]): the visible faces and the entry lists' count in
//! one submission, the one 12-byte readback of their total, then per window of the lists
//! the fill and the march (cut into slices when asked, and given up between them when
//! the cancel check says so), and the image's and counters' readback.

use super::{GpuFrameStats, GpuRenderError, GpuRenderOptions, GpuRenderer, GpuStageSeconds};
use crate::camera::Camera;
use crate::film::refine::anchor_count;
use crate::film::Image;
use crate::gpu::device::GpuError;
use crate::gpu::layout::{CameraUniform, EntryWindowGpu};
use crate::gpu::march::{MarchCounters, MarchMesh, COUNTERS};
use crate::gpu::refine::{RefineCounts, RefinePass};
use crate::gpu::twin::entries::{EyeLocator, EyeStart};
use crate::gpu::twin::v3;
use std::sync::mpsc;
use std::time::Instant;

impl GpuRenderer {
    pub(super) fn render_with(
        &mut self,
        camera: &Camera,
        width: u32,
        height: u32,
        options: &GpuRenderOptions,
        instrument: bool,
        read_image: bool,
    ) -> Result<(Option<Image>, GpuFrameStats), GpuRenderError> {
        self.prepare(width, height)?;
        let start = Instant::now();
        let uniform = CameraUniform::rebased(camera, width, height, self.mesh.origin, self.radius);
        // Through the BVH over the tets, once per frame: the brute force's answer
        // (twin::entries::locate_eye) bit for bit.
        let eye_at = v3(uniform.origin);
        let (lo, hi) = self.eye_box;
        let eye: Option<EyeStart> =
            if uniform.is_orthographic() || !(eye_at.cmpge(lo).all() && eye_at.cmple(hi).all()) {
                None
            } else {
                let arrays = &self.arrays;
                self.eye_locator
                    .get_or_insert_with(|| EyeLocator::new(arrays))
                    .locate(arrays, eye_at)
            };
        let settings = self.march_settings(options)?;
        let ctx = &self.ctx;
        let frame = self.frame.as_mut().expect("prepared above");
        let march_mesh = MarchMesh {
            buffers: &self.mesh,
            textures: self.textures.as_ref(),
        };
        self.visible.write_camera(ctx, &uniform);
        frame.entries.write_camera(ctx, &uniform);
        frame
            .march
            .set_frame(ctx, &uniform, &self.tf, eye, &settings)?;
        let overhead = self.submit_overhead;
        let mut seconds = GpuStageSeconds::default();
        let mut stage_start = Instant::now();
        let lap = |slot: &mut Option<f64>, t: &mut Instant| {
            *slot = Some((t.elapsed().as_secs_f64() - overhead).max(0.0));
            *t = Instant::now();
        };
        // Raster and march times add up over the tiles.
        let lap_add = |slot: &mut Option<f64>, t: &mut Instant| {
            let time = (t.elapsed().as_secs_f64() - overhead).max(0.0);
            *slot = Some(slot.unwrap_or(0.0) + time);
            *t = Instant::now();
        };
        let encoder = |label| {
            ctx.device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some(label) })
        };

        // Visible faces, then the count and scan.
        let mut enc = encoder("visible faces");
        self.visible.encode(&mut enc);
        if instrument {
            ctx.submit_and_wait(enc)?;
            lap(&mut seconds.visible_faces, &mut stage_start);
            enc = encoder("entry count");
        }
        frame.entries.encode_count(&mut enc);
        ctx.queue.submit([enc.finish()]);
        // The one 12-byte readback besides the image (the total and the overflow flags):
        // the entry buffer must fit the total.
        frame.entries.set_rows(None);
        let total = frame.entries.read_total(ctx)?;

        // Fill, sort, march and the copy into the staging buffer; per window of the lists
        // (one unless they exceed a binding), each in its own submission after its
        // window is written.
        let lists = frame.entry_lists();
        let tiles = frame.entries.windows().len();
        // Refinement: one window of lists marched whole (src/gpu/refine.rs).
        let slices = if self.wait_between_windows {
            self.march_slices.max(1)
        } else {
            1
        };
        let refine = match self.refine_error {
            Some(error) if tiles == 1 && slices == 1 => {
                let workgroups_x = frame.march.workgroups_x();
                if frame.refine.is_none() {
                    frame.refine = Some(RefinePass::new(ctx, width, height, workgroups_x)?);
                }
                let pass = frame.refine.as_ref().expect("made above");
                pass.set_error(ctx, error);
                Some(pass)
            }
            _ => None,
        };
        let mut enc = encoder("frame");
        for tile in 0..tiles {
            if tile > 0 {
                if self.wait_between_windows {
                    ctx.submit_and_wait(enc)?;
                    if self.cancel.as_ref().is_some_and(|give_up| give_up()) {
                        return Err(GpuRenderError::Cancelled);
                    }
                } else {
                    ctx.queue.submit([enc.finish()]);
                }
                frame.entries.set_window(ctx, tile);
                enc = encoder("frame tile");
            }
            frame.entries.encode_fill(&mut enc);
            if instrument {
                ctx.submit_and_wait(enc)?;
                lap_add(&mut seconds.raster, &mut stage_start);
                enc = encoder("march");
            }
            // The march in slices of the window's pixels, each waited for, the lists
            // filled once: a UI on the same queue waits for a slice, not a window.
            let window = frame.entries.windows()[tile];
            // A refined frame marches in encode_refined's passes, not in slices.
            let slices = if let Some(refine) = refine {
                frame
                    .march
                    .encode_refined(ctx, &mut enc, march_mesh, &self.tf, &lists, refine);
                0
            } else {
                slices
            };
            for k in 0..slices {
                let slice = slice_window(&window, k, slices);
                if slices > 1 {
                    // The fill, or the slice before: the window uniform then changes.
                    ctx.submit_and_wait(enc)?;
                    if k > 0 && self.cancel.as_ref().is_some_and(|give_up| give_up()) {
                        return Err(GpuRenderError::Cancelled);
                    }
                    frame.entries.write_window(ctx, &slice);
                    enc = encoder("march slice");
                }
                frame.march.encode_window(
                    ctx,
                    &mut enc,
                    march_mesh,
                    &self.tf,
                    &lists,
                    tile == 0 && k == 0,
                    slice.pixels(),
                );
            }
            if instrument {
                ctx.submit_and_wait(enc)?;
                lap_add(&mut seconds.march, &mut stage_start);
                enc = encoder("readback");
            }
        }
        let pixels = width as u64 * height as u64;
        let (rgba_bytes, depth_bytes) = (pixels * 16, pixels * 4);
        if read_image {
            enc.copy_buffer_to_buffer(frame.march.rgba(), 0, &frame.staging, 0, rgba_bytes);
            enc.copy_buffer_to_buffer(
                frame.march.depth(),
                0,
                &frame.staging,
                rgba_bytes,
                depth_bytes,
            );
        }
        enc.copy_buffer_to_buffer(
            frame.march.counters(),
            0,
            &frame.staging,
            rgba_bytes + depth_bytes,
            COUNTERS as u64 * 4,
        );
        let header_at = rgba_bytes + depth_bytes + COUNTERS as u64 * 4;
        if let Some(refine) = refine {
            enc.copy_buffer_to_buffer(refine.list(), 0, &frame.staging, header_at, 8);
        }
        let (sender, receiver) = mpsc::channel();
        enc.map_buffer_on_submit(&frame.staging, wgpu::MapMode::Read, .., move |result| {
            let _ = sender.send(result);
        });
        ctx.submit_and_wait(enc)?;
        let readback_error = |message: String| GpuError::Readback {
            label: "frame".into(),
            message,
        };
        receiver
            .recv()
            .map_err(|_| readback_error("the map callback never ran".into()))?
            .map_err(|e| readback_error(e.to_string()))?;
        let (image, counters, refined) = {
            let view = frame
                .staging
                .get_mapped_range(..)
                .map_err(|e| readback_error(e.to_string()))?;
            let (rgba, rest) = view.split_at(rgba_bytes as usize);
            let (depth, counters) = rest.split_at(depth_bytes as usize);
            let header: Vec<u32> =
                bytemuck::pod_collect_to_vec(&counters[COUNTERS * 4..COUNTERS * 4 + 8]);
            let image = read_image.then(|| {
                let mut image = Image::new(width, height);
                image.rgba = bytemuck::pod_collect_to_vec(rgba);
                image.depth = bytemuck::pod_collect_to_vec::<u8, f32>(depth)
                    .into_iter()
                    .map(|d| if d >= f32::MAX { f32::INFINITY } else { d })
                    .collect();
                image
            });
            let c: Vec<u32> = bytemuck::pod_collect_to_vec(&counters[..COUNTERS * 4]);
            let counters = MarchCounters::from_words(&c);
            let refined = refine.map(|_| RefineCounts {
                anchors: anchor_count(width, height),
                listed: header[0] as u64,
                interpolated: header[1] as u64,
            });
            (image, counters, refined)
        };
        frame.staging.unmap();
        if instrument {
            lap(&mut seconds.readback, &mut stage_start);
        }
        seconds.frame = start.elapsed().as_secs_f64();
        let mut stats = GpuFrameStats::of(pixels, total, &counters, tiles, eye.is_some(), seconds);
        stats.refine = refined;
        Ok((image, stats))
    }
}

/// Slice `k` of `n` of `window`'s pixels (the same entry base).
fn slice_window(window: &EntryWindowGpu, k: u32, n: u32) -> EntryWindowGpu {
    let len = (window.pixel_end - window.pixel_begin) as u64;
    let at = |k: u32| window.pixel_begin + (len * k as u64 / n as u64) as u32;
    EntryWindowGpu {
        pixel_begin: at(k),
        pixel_end: at(k + 1),
        ..*window
    }
}
