//! Times the whole GPU frame (`GpuRenderer::render`) on the demo meshes at 256² and 512²:
//! both integrators (fixed at dt-scale 1) with termination off and on (0.999, the default) —
//! ms/frame (median of 5 after a warm-up), rays/s, tet steps/s, PSNR against the f64
//! reference rendered in the same run (termination off), and the reference's own time.
//! Names the adapter first, so figures from different adapters are never mixed.
//! Prints, asserts nothing. Run: `cargo bench --bench gpu_render`.

mod support;

use std::time::Instant;
use tetcast::film::compare;
use tetcast::gpu::device::{ensure_runtime_dir, GpuContext};
use tetcast::gpu::renderer::{GpuRenderOptions, GpuRenderer};
use tetcast::gpu::twin::{Integrator, DEFAULT_TERMINATION};
use tetcast::reference::{RenderOptions, Scene};
use tetcast::stats::median;
use tetcast::topology::Topology;

const RUNS: usize = 5;

fn main() {
    ensure_runtime_dir();
    let mut ctx = Some(GpuContext::new(None).expect("a GPU adapter"));
    println!("adapter: {}", ctx.as_ref().expect("context").describe());
    println!(
        "reference: f64 CPU, {} threads, termination off",
        rayon::current_num_threads()
    );
    println!(
        "{:<9} {:>5} {:<14} {:>6} {:>9} {:>9} {:>9} {:>10} {:>8} {:>9}",
        "mesh",
        "size",
        "integrator",
        "term",
        "ms/frame",
        "Mrays/s",
        "Msteps/s",
        "entries",
        "PSNR dB",
        "ref ms"
    );
    let cases = [
        ("exact", Integrator::Exact, 1.0),
        ("exact", Integrator::Exact, DEFAULT_TERMINATION),
        ("fixed", Integrator::Fixed { dt_scale: 1.0 }, 1.0),
        (
            "fixed",
            Integrator::Fixed { dt_scale: 1.0 },
            DEFAULT_TERMINATION,
        ),
    ];
    for demo in support::demo_scenes() {
        let (mesh, field, tf, camera) = (&demo.mesh, &demo.field, &demo.tf, &demo.camera);
        let topology = Topology::build(mesh);
        let scene = Scene::new(mesh, &topology, field, tf);
        let mut renderer =
            GpuRenderer::new(ctx.take().expect("context"), mesh, &topology, field, tf)
                .expect("renderer");
        for size in [256u32, 512] {
            let opts = RenderOptions::new(size, size);
            let (reference, _) = scene.render(camera, &opts, &|| {});
            let mut ref_seconds = Vec::new();
            for _ in 0..RUNS {
                let start = Instant::now();
                std::hint::black_box(scene.render(camera, &opts, &|| {}));
                ref_seconds.push(start.elapsed().as_secs_f64());
            }
            let ref_ms = median(&ref_seconds).unwrap_or(f64::NAN) * 1e3;
            for (name, integrator, termination) in cases {
                let o = GpuRenderOptions {
                    integrator,
                    termination,
                };
                renderer.render(camera, size, size, &o).expect("warm-up");
                let mut seconds = Vec::new();
                let mut last = None;
                for _ in 0..RUNS {
                    let (image, stats) = renderer.render(camera, size, size, &o).expect("frame");
                    seconds.push(stats.seconds.frame);
                    last = Some((image, stats));
                }
                let (image, stats) = last.expect("frames");
                let frame = median(&seconds).unwrap_or(f64::NAN);
                let psnr = compare(&image, &reference).expect("same size").psnr_db;
                println!(
                    "{:<9} {:>5} {:<14} {:>6} {:>9.1} {:>9.3} {:>9.2} {:>10} {:>8.1} {:>9.1}",
                    demo.name,
                    size,
                    name,
                    if termination >= 1.0 {
                        "off".to_string()
                    } else {
                        format!("{termination}")
                    },
                    frame * 1e3,
                    stats.pixels as f64 / frame / 1e6,
                    stats.tet_steps as f64 / frame / 1e6,
                    stats.entries,
                    psnr,
                    ref_ms,
                );
            }
        }
        ctx = Some(renderer.into_context());
    }
}
