//! Times the f64 reference renderer on the demo meshes with their cameras and transfer
//! functions, at 256² and 512²: median of 5 frames after one warm-up, with rays/s and tet
//! steps/s. Prints, asserts nothing. Run: `cargo bench --bench render`.

use std::path::Path;
use std::time::Instant;
use tetcast::camera::Camera;
use tetcast::mesh::load_mesh;
use tetcast::reference::{RenderOptions, Scene};
use tetcast::stats::median;
use tetcast::topology::Topology;
use tetcast::transfer::{load_transfer_function, TfContext};

const RUNS: usize = 5;

fn main() {
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("data");
    println!(
        "f64 reference renderer, {} threads, termination off",
        rayon::current_num_threads()
    );
    println!(
        "{:<10} {:>8} {:>9} {:>10} {:>10} {:>12} {:>14}",
        "mesh", "size", "prep s", "frame s", "entries", "Mrays/s", "M tet steps/s"
    );
    for (mesh_file, camera_file, tf_file) in [
        ("cube.vtu", "cam_cube.json", "tf_cube.json"),
        ("forebody.vtu", "cam_fb.json", "tf_fb.json"),
    ] {
        let mesh = load_mesh(&data.join(mesh_file)).expect("demo mesh loads");
        let field = mesh.default_field().expect("a field");
        let (camera, _) = Camera::from_json_file(data.join(camera_file)).expect("camera");
        let ctx = TfContext {
            field_range: mesh.field_range(field),
            range: None,
            unit_distance: 1.0,
        };
        let tf = load_transfer_function(&data.join(tf_file), &ctx).expect("transfer function");
        let start = Instant::now();
        let topology = Topology::build(&mesh);
        let scene = Scene::new(&mesh, &topology, &field.values, &tf.tf);
        let prep = start.elapsed().as_secs_f64();
        for size in [256u32, 512] {
            let opts = RenderOptions::new(size, size);
            let (_, stats) = scene.render(&camera, &opts, &|| {});
            let mut seconds = Vec::new();
            for _ in 0..RUNS {
                let start = Instant::now();
                std::hint::black_box(scene.render(&camera, &opts, &|| {}));
                seconds.push(start.elapsed().as_secs_f64());
            }
            let frame = median(&seconds).unwrap_or(f64::NAN);
            println!(
                "{:<10} {:>8} {:>9.3} {:>10.3} {:>10} {:>12.3} {:>14.2}",
                mesh_file.trim_end_matches(".vtu"),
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
