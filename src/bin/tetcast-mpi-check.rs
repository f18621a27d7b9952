//! Self-asserting MPI program (run with `mpiexec -n 2..4`): rank 0 generates a mesh, every
//! rank receives it through `dist::broadcast_mesh`, builds its topology, and all ranks
//! check that they agree, and that their copy is the mesh they generate themselves: the
//! counts, and checksums of the points (the f64 bit patterns), the tets and the fields.
//! Exits non-zero on any disagreement.
//!
//! `--perturb points|tets|fields`: the last rank flips the lowest bit of one value of its
//! copy after the broadcast, to show that the check catches a difference there (the MPI
//! test expects this run to fail and to name the part).

use mpi::collective::SystemOperation;
use mpi::traits::*;
use tetcast::dist::broadcast_mesh;
use tetcast::mesh::generate::{generate, GridParams, MeshKind};
use tetcast::mesh::TetMesh;
use tetcast::topology::Topology;

/// The mesh's parts that are checksummed, in the order of [`checksums`].
const PARTS: [&str; 3] = ["points", "tets", "fields"];

/// FNV-1a over 64-bit words: each step is a bijection of the running hash, so a change in
/// any one word changes the result, and the order counts.
fn fnv1a(words: impl Iterator<Item = u64>) -> u64 {
    words.fold(0xcbf2_9ce4_8422_2325, |h, w| {
        (h ^ w).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// Checksums of the points (bit patterns of the coordinates), the tets and the fields'
/// values, in the order of [`PARTS`].
fn checksums(mesh: &TetMesh) -> [u64; 3] {
    [
        fnv1a(
            mesh.points
                .iter()
                .flat_map(|p| p.to_array())
                .map(f64::to_bits),
        ),
        fnv1a(mesh.tets.iter().flatten().map(|&v| v as u64)),
        fnv1a(
            mesh.fields
                .iter()
                .flat_map(|f| &f.values)
                .map(|v| v.to_bits()),
        ),
    ]
}

/// `--perturb PART`: the part the last rank changes, if asked.
fn perturbed_part() -> Option<String> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.as_slice() {
        [] => None,
        [flag, part] if flag == "--perturb" && PARTS.contains(&part.as_str()) => Some(part.clone()),
        _ => {
            eprintln!("usage: tetcast-mpi-check [--perturb points|tets|fields]");
            std::process::exit(2);
        }
    }
}

/// Flips the lowest bit of the first value of `part`.
fn perturb(mesh: &mut TetMesh, part: &str) {
    match part {
        "points" => mesh.points[0].x = f64::from_bits(mesh.points[0].x.to_bits() ^ 1),
        "tets" => mesh.tets[0][0] ^= 1,
        _ => mesh.fields[0].values[0] = f64::from_bits(mesh.fields[0].values[0].to_bits() ^ 1),
    }
}

fn main() {
    let perturb_part = perturbed_part();
    let Some(universe) = mpi::initialize() else {
        eprintln!("tetcast-mpi-check: MPI could not be initialised");
        std::process::exit(2);
    };
    let world = universe.world();
    let rank = world.rank();
    let params = GridParams::new(MeshKind::Cavity, [6, 5, 4]);
    let root_mesh = (rank == 0).then(|| generate(&params).expect("a valid grid"));
    let mut mesh = broadcast_mesh(&world, 0, root_mesh);
    let topology = Topology::build(&mesh);
    if let Some(part) = &perturb_part {
        if rank == world.size() - 1 {
            perturb(&mut mesh, part);
        }
    }
    // What every rank makes of the mesh on its own, as the truth for its copy.
    let local = generate(&params).expect("a valid grid");

    let sums = checksums(&mesh);
    let facts = [
        mesh.tets.len() as u64,
        topology.exterior_faces.len() as u64,
        sums[0],
        sums[1],
        sums[2],
    ];
    let mut lowest = [0u64; 5];
    let mut highest = [0u64; 5];
    world.all_reduce_into(&facts[..], &mut lowest[..], SystemOperation::min());
    world.all_reduce_into(&facts[..], &mut highest[..], SystemOperation::max());

    let local_sums = checksums(&local);
    let differing: Vec<&str> = PARTS
        .iter()
        .enumerate()
        .filter(|&(i, _)| lowest[2 + i] != highest[2 + i] || sums[i] != local_sums[i])
        .map(|(_, &part)| part)
        .collect();
    let mut ok = differing.is_empty() && lowest[..2] == highest[..2];
    ok &= facts[0] as usize == params.tet_count();
    ok &= facts[1] as usize == params.exterior_face_count();
    ok &= topology.boundary_euler_characteristic() == 4;
    println!(
        "rank {rank}/{}: {} tets, {} exterior faces, checksums points {:016x} tets {:016x} \
         fields {:016x}: {}",
        world.size(),
        facts[0],
        facts[1],
        sums[0],
        sums[1],
        sums[2],
        if ok {
            "ok".to_string()
        } else {
            format!("MISMATCH ({})", differing.join(", "))
        }
    );
    let mut all_ok = 0u8;
    world.all_reduce_into(&(ok as u8), &mut all_ok, SystemOperation::min());
    if all_ok == 0 {
        std::process::exit(1);
    }
}
