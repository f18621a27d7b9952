//! Placeholder: being written.
use crate::mesh::{LoadError, RawMesh};
use std::path::Path;

pub fn read(path: &Path, _bytes: &[u8]) -> Result<RawMesh, LoadError> {
    Err(LoadError::new(path, "reader", "not written yet"))
}
