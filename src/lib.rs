//! tetcast: distributed GPU-compute direct volume rendering of unstructured tetrahedral
//! meshes. The modules follow the pipeline of Ma (1996): mesh I/O and cell split (`mesh`)
//! → view-independent preprocessing (`topology`) → camera and transfer function
//! (`camera`, `transfer`) → the optical model (`optics`) → the exact f64 reference
//! renderer (`reference`) → images (`film`) → partitioning for distribution (`partition`)
//! → distribution over MPI ranks (`dist`).

pub mod balance;
pub mod cache;
pub mod camera;
pub mod composite;
#[cfg(feature = "mpi")]
pub mod dist;
pub mod estimate;
pub mod film;
pub mod gpu;
pub mod info;
pub mod integrator_choice;
pub mod mesh;
pub mod optics;
pub mod partition;
pub mod reference;
pub mod simulate;
pub mod stats;
pub mod stress;
pub mod topology;
pub mod transfer;
