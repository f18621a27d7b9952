//! Times the renderer's raster stage (`Entries::run`: grid, count and scan, the total's
//! readback, fill and sort) on the demo scenes with their cameras at 128², 256² and 512², and a
//! 4× zoom at 512², and splits it into its two submissions: pass 1 (`encode_count`: grid,
//! count, scan) and pass 2 (`encode_fill`: fill, sort; each after an untimed pass 1, whose
//! cursors it uses). The selection runs before and is not timed. Each figure is CPU wall time around submit and wait, median of `RUNS` after
//! a warm-up, less the empty submits and waits it contains (two for the stage, one for
//! each pass; their own median is printed). Names the adapter first, so figures from
//! different adapters are never mixed. Prints, asserts nothing. Run:
//! `cargo bench --bench raster_stage`.

// The scenes' transfer functions are not needed here.
#[allow(dead_code)]
mod support;

use std::time::Instant;
use tetcast::gpu::device::{ensure_runtime_dir, GpuContext};
use tetcast::gpu::entries::{Entries, EntriesPipelines};
use tetcast::gpu::layout::CameraUniform;
use tetcast::gpu::visible_faces::{VisibleFaces, VisibleFacesPipelines};
use tetcast::gpu::{GpuMesh, MeshArrays};
use tetcast::stats::median;
use tetcast::topology::Topology;

const RUNS: usize = 9;
const WARM_UP: usize = 1;

fn seconds(f: impl FnOnce()) -> f64 {
    let t = Instant::now();
    f();
    t.elapsed().as_secs_f64()
}

fn empty_submit(ctx: &GpuContext) -> f64 {
    let encoder = ctx.device.create_command_encoder(&Default::default());
    seconds(|| ctx.submit_and_wait(encoder).expect("empty submit"))
}

/// The median of `RUNS` timings of `f`.
fn median_of(mut f: impl FnMut() -> f64) -> f64 {
    median(&(0..RUNS).map(|_| f()).collect::<Vec<_>>()).expect("runs")
}

fn main() {
    ensure_runtime_dir();
    let ctx = GpuContext::new(None).expect("a GPU adapter");
    println!("adapter: {}", ctx.describe());
    let visible_pipelines = VisibleFacesPipelines::new(&ctx).expect("selection pipelines");
    let entries_pipelines = EntriesPipelines::new(&ctx).expect("raster pipelines");
    let empty = median_of(|| empty_submit(&ctx));
    println!(
        "times: ms, median of {RUNS} after {WARM_UP} warm-up, CPU wall time around submit + \
         wait less the empty submits + waits in it ({:.3} ms each)",
        empty * 1e3
    );
    println!(
        "{:<9} {:<6} {:>5} {:>10} {:>12} {:>9} {:>9} {:>10} {:>14}",
        "mesh",
        "camera",
        "size",
        "stage",
        "stage (raw)",
        "pass 1",
        "pass 2",
        "entries",
        "draw grid"
    );
    for demo in support::demo_scenes() {
        let topology = Topology::build(&demo.mesh);
        let arrays = MeshArrays::new(&demo.mesh, &topology, &demo.field).expect("arrays");
        let mesh = GpuMesh::from_arrays(&ctx, &arrays).expect("fits the device");
        let visible = VisibleFaces::new(&ctx, &visible_pipelines, &mesh).expect("selection");
        let mut zoomed = demo.camera.clone();
        zoomed.view_angle /= 4.0;
        for (camera_name, camera, size) in [
            // 128²: about the viewer's preview of a 1280×800 window (1/8 each way).
            ("demo", &demo.camera, 128u32),
            ("demo", &demo.camera, 256),
            ("demo", &demo.camera, 512),
            ("zoom4", &zoomed, 512),
        ] {
            let cam = CameraUniform::new(camera, size, size, arrays.origin);
            let mut entries = Entries::new(&ctx, &entries_pipelines, &mesh, &visible, size, size)
                .expect("raster buffers");
            visible.run(&ctx, &cam).expect("selection");
            let mut total = 0;
            for _ in 0..WARM_UP {
                total = entries.run(&ctx, &cam).expect("raster stage");
            }
            let draw_grid = entries.read_draw_grid(&ctx).expect("draw grid");
            let stage = median_of(|| {
                seconds(|| {
                    entries.run(&ctx, &cam).expect("raster stage");
                })
            });
            let submit = |encode: &dyn Fn(&mut wgpu::CommandEncoder)| {
                let mut encoder = ctx.device.create_command_encoder(&Default::default());
                encode(&mut encoder);
                seconds(|| ctx.submit_and_wait(encoder).expect("pass"))
            };
            let count = median_of(|| submit(&|encoder| entries.encode_count(encoder)));
            // Pass 2 starts from the cursors pass 1 sets: each timed fill follows an
            // untimed count (a fill after a fill would find its lists already full).
            let fill = median_of(|| {
                submit(&|encoder| entries.encode_count(encoder));
                submit(&|encoder| entries.encode_fill(encoder))
            });
            println!(
                "{:<9} {:<6} {:>5} {:>10.3} {:>12.3} {:>9.3} {:>9.3} {:>10} {:>14}",
                demo.name,
                camera_name,
                format!("{size}²"),
                (stage - 2.0 * empty) * 1e3,
                stage * 1e3,
                (count - empty) * 1e3,
                (fill - empty) * 1e3,
                total,
                format!("{draw_grid:?}")
            );
        }
    }
    println!(
        "stage = Entries::run less two empty submits; pass 1 = grid + count + scan, pass 2 = \
         fill + sort, each less one empty submit; entries = the frame's total; draw grid = \
         the count's workgroups (x, y, row bands)"
    );
}
