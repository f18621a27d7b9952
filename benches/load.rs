//! Times loading (read + build) and `Topology::build` for the meshes in `data/` and, where
//! the shared data folder is present, every twin there. Median of 5; prints, asserts nothing.
//! Run: `cargo bench --bench load`.

use std::path::{Path, PathBuf};
use std::time::Instant;
use tetcast::mesh::load_mesh;
use tetcast::topology::Topology;

const RUNS: usize = 5;

fn median(mut seconds: Vec<f64>) -> f64 {
    seconds.sort_by(f64::total_cmp);
    seconds[seconds.len() / 2]
}

fn main() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files: Vec<PathBuf> = ["cube.vtu", "forebody.vtu"]
        .iter()
        .map(|f| root.join("data").join(f))
        .collect();
    let shared = root.join("../shared/data");
    if shared.is_dir() {
        for f in [
            "cube.bin.vtk",
            "cube.msh",
            "cube.off",
            "forebody.bin.vtk",
            "forebody.msh",
        ] {
            files.push(shared.join(f));
        }
    } else {
        println!("note: {} absent, shared twins not timed", shared.display());
    }
    println!(
        "{:<18} {:>9} {:>8} {:>12} {:>12}",
        "file", "tets", "MB", "load s", "topology s"
    );
    for file in files {
        let mb = std::fs::metadata(&file).map_or(0.0, |m| m.len() as f64 / 1e6);
        let mut load = Vec::new();
        let mut topo = Vec::new();
        let mut tets = 0;
        for _ in 0..RUNS {
            let start = Instant::now();
            let mesh = match load_mesh(&file) {
                Ok(m) => m,
                Err(e) => {
                    println!("{e}");
                    break;
                }
            };
            load.push(start.elapsed().as_secs_f64());
            let start = Instant::now();
            let topology = Topology::build(&mesh);
            topo.push(start.elapsed().as_secs_f64());
            tets = mesh.tets.len();
            std::hint::black_box(topology);
        }
        if load.is_empty() {
            continue;
        }
        let name = file
            .file_name()
            .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
        println!(
            "{name:<18} {tets:>9} {mb:>8.1} {:>12.4} {:>12.4}",
            median(load),
            median(topo)
        );
    }
}
