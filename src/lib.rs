//! tetcast: distributed GPU-compute direct volume rendering of unstructured tetrahedral
//! meshes. The modules follow the pipeline of Ma (1996): mesh I/O and cell split →
//! topology (view-independent preprocessing) → ...

#[cfg(feature = "mpi")]
pub mod dist;
pub mod info;
pub mod mesh;
pub mod topology;
