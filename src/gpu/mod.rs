//! The GPU engine (wgpu compute, WGSL in `shaders/`): the device, the one Rust mirror of
//! the WGSL structs, the mesh's buffers, and the stages of a frame — visible exterior
//! faces, then (coming) entry lists and the cell-to-cell march. Each stage has a CPU twin
//! that reads like its shader; `twin` holds those of the later stages.

pub mod composite;
pub mod device;
pub mod display;
pub mod entries;
pub mod layout;
pub mod march;
pub mod mesh_buffers;
pub mod mesh_textures;
pub mod partitioned;
pub mod preintegrate;
/// The measured alternative to the compute count pass (hardware raster, fragment-stage
/// atomics), not used by the renderer: benches/raster_compare.rs times it.
pub mod raster_hw;
pub mod refine;
pub mod renderer;
pub mod shaders;
pub mod skip;
pub mod twin;
pub mod visible_faces;

pub use device::{GpuContext, GpuError};
pub use mesh_buffers::{GpuMesh, MeshArrays, MeshBuffersError};
