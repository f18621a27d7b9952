//! Times `Topology::build` on a Kuhn grid of about a million tets (the 2 s target for
//! this 2-core machine), plus the generator and `build_tet_mesh`. Prints; asserts nothing.
//! Run: `cargo bench --bench topology` (optional argument: cells per axis, default 55).

use std::path::Path;
use std::time::Instant;
use tetcast::mesh::build_tet_mesh;
use tetcast::mesh::generate::{generate_raw, GridParams, MeshKind};
use tetcast::topology::Topology;

const RUNS: usize = 5;
const TARGET_SECONDS: f64 = 2.0;

fn median(mut seconds: Vec<f64>) -> f64 {
    seconds.sort_by(f64::total_cmp);
    seconds[seconds.len() / 2]
}

fn main() {
    // `cargo bench` passes `--bench`; the first plain number is the resolution.
    let cells: usize = std::env::args()
        .skip(1)
        .find_map(|a| a.parse().ok())
        .unwrap_or(55);
    let params = GridParams::new(MeshKind::Kuhn, [cells; 3]);
    println!(
        "Kuhn grid {cells}³ cells, {} tets, {} threads",
        params.tet_count(),
        rayon::current_num_threads()
    );

    let mut generate_s = Vec::new();
    let mut build_s = Vec::new();
    let mut mesh = None;
    for _ in 0..RUNS {
        let start = Instant::now();
        let raw = match generate_raw(&params) {
            Ok(raw) => raw,
            Err(e) => {
                eprintln!("cannot generate: {e}");
                std::process::exit(1);
            }
        };
        generate_s.push(start.elapsed().as_secs_f64());
        let start = Instant::now();
        match build_tet_mesh(Path::new("generated"), raw) {
            Ok(m) => mesh = Some(m),
            Err(e) => {
                eprintln!("cannot build: {e}");
                std::process::exit(1);
            }
        }
        build_s.push(start.elapsed().as_secs_f64());
    }
    let Some(mesh) = mesh else { return };
    println!("generate_raw    median {:.3} s", median(generate_s));
    println!("build_tet_mesh  median {:.3} s", median(build_s));

    let mut topology_s = Vec::new();
    for run in 0..RUNS {
        let start = Instant::now();
        let topology = Topology::build(&mesh);
        let seconds = start.elapsed().as_secs_f64();
        println!(
            "Topology::build run {run}: {seconds:.3} s ({} faces, {} exterior, χ = {}, {:.0} MiB)",
            topology.face_count(),
            topology.exterior_faces.len(),
            topology.boundary_euler_characteristic(),
            topology.memory_bytes() as f64 / (1024.0 * 1024.0)
        );
        topology_s.push(seconds);
        drop(topology);
    }
    report(
        "Topology::build median",
        median(topology_s),
        mesh.tets.len(),
    );

    // Real files seldom number points and tets as neatly as a grid: the same mesh with
    // both orders shuffled shows the cost of cache misses.
    let mut shuffled = mesh;
    shuffle(&mut shuffled.points, &mut shuffled.tets);
    let mut topology_s = Vec::new();
    for _ in 0..RUNS {
        let start = Instant::now();
        let topology = Topology::build(&shuffled);
        topology_s.push(start.elapsed().as_secs_f64());
        drop(topology);
    }
    report(
        "Topology::build median, shuffled ids",
        median(topology_s),
        shuffled.tets.len(),
    );
}

fn report(what: &str, seconds: f64, tets: usize) {
    println!(
        "{what} {seconds:.3} s, {:.2} M tets/s, {:.2} of the {TARGET_SECONDS} s target",
        tets as f64 / seconds / 1e6,
        seconds / TARGET_SECONDS
    );
}

/// Deterministic Fisher–Yates shuffles of the point ids and of the tet order.
fn shuffle(points: &mut [glam::DVec3], tets: &mut [[u32; 4]]) {
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let mut next = |bound: usize| {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state % bound as u64) as usize
    };
    let mut new_id: Vec<u32> = (0..points.len() as u32).collect();
    for i in (1..new_id.len()).rev() {
        new_id.swap(i, next(i + 1));
    }
    let mut moved = vec![glam::DVec3::ZERO; points.len()];
    for (old, &new) in new_id.iter().enumerate() {
        moved[new as usize] = points[old];
    }
    points.copy_from_slice(&moved);
    for tet in tets.iter_mut() {
        *tet = tet.map(|v| new_id[v as usize]);
    }
    for i in (1..tets.len()).rev() {
        tets.swap(i, next(i + 1));
    }
}
