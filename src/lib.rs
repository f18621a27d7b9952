//! tetcast: distributed GPU-compute direct volume rendering of unstructured tetrahedral
//! meshes. The modules follow the pipeline of Ma (1996): mesh I/O and cell split →
//! topology (view-independent preprocessing) → ...

pub mod mesh;
pub mod info;
pub mod topology;
#[cfg(feature = "mpi")]
pub mod dist;
