//! Times the f64 reference renderer on the demo meshes with their cameras and transfer
//! functions, at 256² and 512²: median of 5 frames after one warm-up, with rays/s and tet
//! steps/s. Prints, asserts nothing. Run: `cargo bench --bench render`.

mod support;

use std::time::Instant;
use tetcast::reference::{RenderOptions, Scene};
use tetcast::stats::median;
use tetcast::topology::Topology;

const RUNS: usize = 5;

fn main() {
    println!(
        "f64 reference renderer, {} threads, termination off",
        rayon::current_num_threads()
    );
    println!(
        "{:<10} {:>8} {:>9} {:>10} {:>10} {:>12} {:>14}",
        "mesh", "size", "prep s", "frame s", "entries", "Mrays/s", "M tet steps/s"
    );
    for demo in support::demo_scenes() {
        let (mesh, camera) = (&demo.mesh, &demo.camera);
        let start = Instant::now();
        let topology = Topology::build(mesh);
        let scene = Scene::new(mesh, &topology, &demo.field, &demo.tf);
        let prep = start.elapsed().as_secs_f64();
        for size in [256u32, 512] {
            let opts = RenderOptions::new(size, size);
            let (_, stats) = scene.render(camera, &opts, &|| {});
            let mut seconds = Vec::new();
            for _ in 0..RUNS {
                let start = Instant::now();
                std::hint::black_box(scene.render(camera, &opts, &|| {}));
                seconds.push(start.elapsed().as_secs_f64());
            }
            let frame = median(&seconds).unwrap_or(f64::NAN);
            println!(
                "{:<10} {:>8} {:>9.3} {:>10.3} {:>10} {:>12.3} {:>14.2}",
                demo.name,
                format!("{size}²"),
                prep,
                frame,
                stats.entries,
                stats.pixels as f64 / frame / 1e6,
                stats.tet_steps as f64 / frame / 1e6,
            );
        }
    }
}
