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

/// A stage of loading, reported to a progress display.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LoadStage {
    /// Reading the file's bytes: `done` of `total`.
    Reading { done: u64, total: u64 },
    /// Parsing the bytes into cells and arrays.
    Parsing,
    /// Splitting cells, orienting tets, deriving fields (`build`).
    Building,
}

/// Reads `path` and builds its tet mesh.
pub fn load_mesh(path: &Path) -> Result<TetMesh, LoadError> {
    load_mesh_reporting(path, &mut |_| {})
}

/// [`load_mesh`], telling `progress` what it is doing.
pub fn load_mesh_reporting(
    path: &Path,
    progress: &mut dyn FnMut(LoadStage),
) -> Result<TetMesh, LoadError> {
    let raw = read_raw_reporting(path, progress)?;
    progress(LoadStage::Building);
    build_tet_mesh(path, raw)
}

/// Reads `path` into the format-neutral [`RawMesh`], choosing the reader by extension.
pub fn read_raw(path: &Path) -> Result<RawMesh, LoadError> {
    read_raw_reporting(path, &mut |_| {})
}

fn read_raw_reporting(
    path: &Path,
    progress: &mut dyn FnMut(LoadStage),
) -> Result<RawMesh, LoadError> {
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
    let bytes = read_bytes(path, progress)?;
    progress(LoadStage::Parsing);
    read(path, &bytes)
}

/// The whole file, read in chunks so a display can follow a large one.
fn read_bytes(path: &Path, progress: &mut dyn FnMut(LoadStage)) -> Result<Vec<u8>, LoadError> {
    use std::io::Read;
    const CHUNK: usize = 8 << 20;
    let mut file = std::fs::File::open(path).map_err(|e| LoadError::io(path, &e))?;
    let total = file.metadata().map_err(|e| LoadError::io(path, &e))?.len();
    let mut bytes = Vec::with_capacity(total as usize);
    loop {
        let done = bytes.len();
        progress(LoadStage::Reading {
            done: done as u64,
            total,
        });
        let read = file
            .by_ref()
            .take(CHUNK as u64)
            .read_to_end(&mut bytes)
            .map_err(|e| LoadError::io(path, &e))?;
        if read == 0 {
            return Ok(bytes);
        }
    }
}
