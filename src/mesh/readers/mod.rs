//! Mesh readers, one module per file format, all producing a [`RawMesh`]; the format is
//! chosen by the file's extension.

pub mod gmsh;
pub mod off;
pub mod pvtu;
pub mod vtk_legacy;
pub mod vtk_model;
pub mod vtu;
pub mod vtu_appended;

use super::error::LoadError;
use super::{build_tet_mesh, RawMesh, TetMesh};
use std::path::Path;

/// The formats tetcast reads, by extension.
pub const SUPPORTED: &str =
    ".vtk (legacy 2.x–5.x, ASCII or binary), .vtu, .pvtu, .msh (Gmsh 4.1), .off (tetra benchmark format)";

/// Reads `path` and builds its tet mesh.
pub fn load_mesh(path: &Path) -> Result<TetMesh, LoadError> {
    let raw = read_raw(path)?;
    build_tet_mesh(path, raw)
}

/// Reads `path` into the format-neutral [`RawMesh`], choosing the reader by extension.
pub fn read_raw(path: &Path) -> Result<RawMesh, LoadError> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase())
        .unwrap_or_default();
    let read: fn(&Path, &[u8]) -> Result<RawMesh, LoadError> = match ext.as_str() {
        "vtk" => vtk_legacy::read,
        "vtu" => vtu::read,
        "pvtu" => pvtu::read,
        "msh" => gmsh::read,
        "off" => off::read,
        _ => {
            return Err(LoadError::new(
                path,
                "file name",
                format!("unknown mesh format \"{ext}\": tetcast reads {SUPPORTED}"),
            ))
        }
    };
    let bytes = std::fs::read(path).map_err(|e| LoadError::io(path, &e))?;
    read(path, &bytes)
}
