//! The entry count on the hardware rasterizer (src/gpu/raster_hw.rs, a fragment shader
//! appending with atomicAdd) against the renderer's compute count (raster_grid.wgsl and
//! raster_count.wgsl on its row bands), on the same frames: the demo scenes with their cameras and a 4× zoom of
//! each, at 256² and 512². Each pass runs on freshly zeroed counts (zeroed in an untimed
//! submission) and is timed on the CPU around submit and wait (lavapipe's timestamp
//! queries do not time compute work), median of `RUNS` after a warm-up, the passes
//! interleaved round by round; the figures are less one empty submit and wait. The
//! hardware pass draws indirect (3 vertices × visible-count instances, the count copied
//! on the GPU) and flat (3 × exterior-face-count vertices). Then the counts are compared
//! pixel by pixel (the hardware snaps and breaks ties its own way: differences lie on
//! edges), and the whole compute raster stage (count, scan, total readback, fill, sort:
//! `Entries::run`) is timed for context. Both counts are also checked against the CPU
//! twin, which decides where they differ; "big" counts the faces whose pixel box exceeds
//! llvmpipe's loop limit (65,535 iterations per invocation), which the bands split.
//! Prints, asserts nothing. Run: `cargo bench --bench raster_compare`.

// The scenes' transfer functions are not needed here.
#[allow(dead_code)]
mod support;

use std::time::Instant;
use tetcast::gpu::device::{ensure_runtime_dir, GpuContext};
use tetcast::gpu::entries::{Entries, EntriesPipelines};
use tetcast::gpu::layout::CameraUniform;
use tetcast::gpu::raster_hw::{ComputeCount, HwAttachment, HwCount, HwCountPipeline, HwDraw};
use tetcast::gpu::twin::entries::{distance_to_projected_edges, project, rasterize};
use tetcast::gpu::visible_faces::{VisibleFaces, VisibleFacesPipelines};
use tetcast::gpu::{GpuMesh, MeshArrays};
use tetcast::stats::median;
use tetcast::topology::Topology;

const RUNS: usize = 15;
const WARM_UP: usize = 2;
/// Differing pixels listed per frame.
const LISTED: usize = 4;
/// Differing pixels whose distance to the nearest projected edge is measured per frame.
const MEASURED: usize = 2000;

fn seconds(f: impl FnOnce()) -> f64 {
    let t = Instant::now();
    f();
    t.elapsed().as_secs_f64()
}

fn empty_submit(ctx: &GpuContext) -> f64 {
    let encoder = ctx.device.create_command_encoder(&Default::default());
    seconds(|| ctx.submit_and_wait(encoder).expect("empty submit"))
}

/// llvmpipe ends every loop of an invocation after this many iterations in all (Mesa
/// gallivm `LP_MAX_TGSI_LOOP_ITERATIONS`, shared between every loop of a shader).
const LAVAPIPE_LOOP_LIMIT: u64 = 65_535;

/// How many of the `visible` faces have a pixel box (as raster_common.wgsl's
/// `raster_setup` bounds its loop) of more than `limit` pixels.
fn faces_beyond(cam: &CameraUniform, arrays: &MeshArrays, visible: &[u32], limit: u64) -> usize {
    let (w, h) = (cam.width, cam.height);
    let range = |v: [f32; 3], n: u32| -> u64 {
        let lo = (v[0].min(v[1]).min(v[2]) - 1.5).ceil().max(0.0);
        let hi = (v[0].max(v[1]).max(v[2]) + 0.5).floor().min(n as f32 - 1.0);
        if lo > hi {
            0
        } else {
            (hi - lo) as u64 + 1
        }
    };
    visible
        .iter()
        .filter(|&&f| {
            let face = arrays.exterior_faces[f as usize];
            let p = [face.v0, face.v1, face.v2].map(|v| {
                let q = arrays.points[v as usize];
                project(cam, glam::Vec3::new(q[0], q[1], q[2]))
            });
            let pixels = if p.iter().all(|q| q[2] > 0.0) {
                range(p.map(|q| q[0] / q[2]), w) * range(p.map(|q| q[1] / q[2]), h)
            } else {
                w as u64 * h as u64
            };
            pixels > limit
        })
        .count()
}

fn main() {
    ensure_runtime_dir();
    let ctx = GpuContext::new(None).expect("a GPU adapter");
    println!("adapter: {}", ctx.describe());
    let visible_pipelines = VisibleFacesPipelines::new(&ctx).expect("selection pipelines");
    let entries_pipelines = EntriesPipelines::new(&ctx).expect("raster pipelines");
    let hw_pipeline = HwCountPipeline::new(&ctx).expect("hardware count pipeline");
    let empty = median(&(0..RUNS).map(|_| empty_submit(&ctx)).collect::<Vec<_>>()).expect("runs");
    println!(
        "times: ms, median of {RUNS} after {WARM_UP} warm-up, CPU wall time around submit + \
         wait less one empty submit + wait ({:.3} ms)",
        empty * 1e3
    );
    println!(
        "{:<9} {:<6} {:>5} {:>7} {:>5} {:>9} {:>10} {:>8} {:>8} {:>7} {:>9} {:>9} {:>7} {:>7} {:>10}",
        "mesh",
        "camera",
        "size",
        "visible",
        "big",
        "compute",
        "hw indir.",
        "hw/comp",
        "hw flat",
        "flat/c",
        "differ",
        "sum c-h",
        "c≠twin",
        "h≠twin",
        "stage"
    );
    let mut notes = Vec::new();
    for demo in support::demo_scenes() {
        let topology = Topology::build(&demo.mesh);
        let arrays = MeshArrays::new(&demo.mesh, &topology, &demo.field).expect("arrays");
        let mesh = GpuMesh::from_arrays(&ctx, &arrays).expect("fits the device");
        let visible = VisibleFaces::new(&ctx, &visible_pipelines, &mesh).expect("selection");
        let mut zoomed = demo.camera.clone();
        zoomed.view_angle /= 4.0;
        for (camera_name, camera) in [("demo", &demo.camera), ("zoom4", &zoomed)] {
            for size in [256u32, 512] {
                let cam = CameraUniform::new(camera, size, size, arrays.origin);
                let compute =
                    ComputeCount::new(&ctx, &mesh, &visible, size, size).expect("compute count");
                let hw = HwCount::new(
                    &ctx,
                    &hw_pipeline,
                    &mesh,
                    &visible,
                    size,
                    size,
                    HwAttachment::Full,
                );
                let mut entries =
                    Entries::new(&ctx, &entries_pipelines, &mesh, &visible, size, size)
                        .expect("raster buffers");
                let ids = visible.select_visible(&ctx, &cam).expect("selection");
                compute.write_camera(&ctx, &cam);
                hw.write_camera(&ctx, &cam);

                // One pass on freshly zeroed counts: zero (untimed), then time the pass.
                let time_compute = || {
                    let mut clear = ctx.device.create_command_encoder(&Default::default());
                    compute.encode_clear(&mut clear);
                    ctx.submit_and_wait(clear).expect("clear");
                    let mut encoder = ctx.device.create_command_encoder(&Default::default());
                    compute.encode(&mut encoder);
                    seconds(|| ctx.submit_and_wait(encoder).expect("compute count"))
                };
                let time_hw = |draw| {
                    let mut clear = ctx.device.create_command_encoder(&Default::default());
                    hw.encode_clear(&mut clear);
                    ctx.submit_and_wait(clear).expect("clear");
                    let mut encoder = ctx.device.create_command_encoder(&Default::default());
                    hw.encode(&mut encoder, draw);
                    seconds(|| ctx.submit_and_wait(encoder).expect("hw count"))
                };
                for _ in 0..WARM_UP {
                    time_compute();
                    time_hw(HwDraw::Indirect);
                    time_hw(HwDraw::Flat);
                    entries.run(&ctx, &cam).expect("raster stage");
                }
                let (mut tc, mut th, mut tf, mut ts) = (vec![], vec![], vec![], vec![]);
                for _ in 0..RUNS {
                    tc.push(time_compute());
                    th.push(time_hw(HwDraw::Indirect));
                    tf.push(time_hw(HwDraw::Flat));
                    ts.push(seconds(|| {
                        entries.run(&ctx, &cam).expect("raster stage");
                    }));
                }
                let ms =
                    |v: &[f64], submits: f64| (median(v).expect("runs") - submits * empty) * 1e3;
                let (c_ms, h_ms, f_ms) = (ms(&tc, 1.0), ms(&th, 1.0), ms(&tf, 1.0));
                // Entries::run waits twice (the total's readback, then the fill).
                let s_ms = ms(&ts, 2.0);

                // The counts of the last runs: compute vs hardware (indirect), and the
                // compute count against the stage's own.
                compute.run(&ctx, &cam).expect("compute count");
                hw.run(&ctx, &cam, HwDraw::Indirect).expect("hw count");
                let c = compute.read_counts(&ctx).expect("compute counts");
                let h = hw.read_counts(&ctx).expect("hw counts");
                entries.run(&ctx, &cam).expect("raster stage");
                let stage = entries.read_lists(&ctx).expect("lists").counts;
                let stage_agrees = c == stage;
                let (sum_c, sum_h) = (
                    c.iter().map(|&v| v as i64).sum::<i64>(),
                    h.iter().map(|&v| v as i64).sum::<i64>(),
                );
                let differing: Vec<usize> = (0..c.len()).filter(|&p| c[p] != h[p]).collect();
                // The CPU twin decides who is right where they differ.
                let twin = rasterize(&cam, &arrays, &ids).counts;
                let off_twin = |v: &[u32]| (0..v.len()).filter(|&p| v[p] != twin[p]).count();
                let big = faces_beyond(&cam, &arrays, &ids, LAVAPIPE_LOOP_LIMIT);
                println!(
                    "{:<9} {:<6} {:>5} {:>7} {:>5} {:>9.3} {:>10.3} {:>8.2} {:>8.3} {:>7.2} {:>9} {:>9} {:>7} {:>7} {:>10.3}",
                    demo.name,
                    camera_name,
                    format!("{size}²"),
                    ids.len(),
                    big,
                    c_ms,
                    h_ms,
                    h_ms / c_ms,
                    f_ms,
                    f_ms / c_ms,
                    differing.len(),
                    sum_c - sum_h,
                    off_twin(&c),
                    off_twin(&h),
                    s_ms,
                );
                let (mut worst, mut far) = (0.0f64, 0usize);
                for &p in differing.iter().take(MEASURED) {
                    let (i, j) = (p as u32 % size, p as u32 / size);
                    let d = distance_to_projected_edges(
                        &cam,
                        &arrays,
                        &ids,
                        i as f64 + 0.5,
                        j as f64 + 0.5,
                    );
                    worst = worst.max(d);
                    far += usize::from(d > 1e-3);
                }
                let listed: Vec<String> = differing
                    .iter()
                    .take(LISTED)
                    .map(|&p| {
                        let (i, j) = (p as u32 % size, p as u32 / size);
                        format!("({i},{j}) c{} h{}", c[p], h[p])
                    })
                    .collect();
                notes.push(format!(
                    "{} {camera_name} {size}²: {} of {} pixels differ, farthest {worst:.2e} px \
                     from an edge ({far} beyond 1e-3 px, of the first {}), e.g. {}; totals \
                     compute {sum_c}, hw {sum_h}; compute count = raster stage's counts: \
                     {stage_agrees}; raw medians compute {:.3}, hw {:.3}, flat {:.3}, stage {:.3} ms",
                    demo.name,
                    differing.len(),
                    c.len(),
                    differing.len().min(MEASURED),
                    if listed.is_empty() {
                        "-".to_string()
                    } else {
                        listed.join(", ")
                    },
                    median(&tc).expect("runs") * 1e3,
                    median(&th).expect("runs") * 1e3,
                    median(&tf).expect("runs") * 1e3,
                    median(&ts).expect("runs") * 1e3,
                ));
                if size == 256 && camera_name == "demo" {
                    let tiny = HwCount::new(
                        &ctx,
                        &hw_pipeline,
                        &mesh,
                        &visible,
                        size,
                        size,
                        HwAttachment::Tiny,
                    );
                    tiny.run(&ctx, &cam, HwDraw::Indirect)
                        .expect("hw count, tiny");
                    let t = tiny.read_counts(&ctx).expect("tiny counts");
                    notes.push(format!(
                        "{} {size}² with a 1×1 attachment (viewport {size}×{size} accepted): \
                         {} pixels counted (full target: {})",
                        demo.name,
                        t.iter().filter(|&&v| v > 0).count(),
                        h.iter().filter(|&&v| v > 0).count()
                    ));
                }
            }
        }
    }
    println!(
        "compute = raster_grid.wgsl + raster_count.wgsl on its bands; hw indir. = raster_hw_count.wgsl, draw_indirect; \
         hw flat = direct draw of 3 × exterior faces; differ / sum c-h = compute vs hw \
         indirect counts; c≠twin / h≠twin = pixels where compute / hw differ from the CPU \
         twin (src/gpu/twin/entries.rs); big = visible faces whose pixel box exceeds \
         {LAVAPIPE_LOOP_LIMIT} pixels (llvmpipe's per-invocation loop limit, which the \
         bands keep each invocation under); stage = Entries::run (count, scan, readback, fill, \
         sort) less two empty submits"
    );
    for note in notes {
        println!("  {note}");
    }
}
