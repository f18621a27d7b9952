//! Self-asserting MPI program (run with `mpiexec -n 2..4`): rank 0 generates a mesh, every
//! rank receives it through `dist::broadcast_mesh`, builds its topology, and all ranks
//! check that they agree. Exits non-zero on any disagreement.

use mpi::collective::SystemOperation;
use mpi::traits::*;
use tetcast::dist::broadcast_mesh;
use tetcast::mesh::generate::{generate, GridParams, MeshKind};
use tetcast::topology::Topology;

fn main() {
    let Some(universe) = mpi::initialize() else {
        eprintln!("tetcast-mpi-check: MPI could not be initialised");
        std::process::exit(2);
    };
    let world = universe.world();
    let rank = world.rank();
    let root_mesh = (rank == 0)
        .then(|| generate(&GridParams::new(MeshKind::Cavity, [6, 5, 4])).expect("a valid grid"));
    let expected = GridParams::new(MeshKind::Cavity, [6, 5, 4]);
    let mesh = broadcast_mesh(&world, 0, root_mesh);
    let topology = Topology::build(&mesh);

    // A checksum every rank computes from its own copy.
    let checksum: u64 = mesh
        .tets
        .iter()
        .enumerate()
        .map(|(i, t)| {
            (i as u64 + 1)
                * (t[0] as u64 ^ (t[1] as u64) << 8 ^ (t[2] as u64) << 16 ^ (t[3] as u64) << 24)
        })
        .fold(0u64, u64::wrapping_add)
        ^ mesh.fields[0]
            .values
            .iter()
            .map(|v| v.to_bits())
            .fold(0, u64::wrapping_add);
    let facts = [
        mesh.tets.len() as u64,
        topology.exterior_faces.len() as u64,
        checksum,
    ];
    let mut lowest = [0u64; 3];
    let mut highest = [0u64; 3];
    world.all_reduce_into(&facts[..], &mut lowest[..], SystemOperation::min());
    world.all_reduce_into(&facts[..], &mut highest[..], SystemOperation::max());

    let mut ok = lowest == highest;
    ok &= facts[0] as usize == expected.tet_count();
    ok &= facts[1] as usize == expected.exterior_face_count();
    ok &= topology.boundary_euler_characteristic() == 4;
    println!(
        "rank {rank}/{}: {} tets, {} exterior faces, checksum {:016x}: {}",
        world.size(),
        facts[0],
        facts[1],
        facts[2],
        if ok { "ok" } else { "MISMATCH" }
    );
    let mut all_ok = 0u8;
    world.all_reduce_into(&(ok as u8), &mut all_ok, SystemOperation::min());
    if all_ok == 0 {
        std::process::exit(1);
    }
}
