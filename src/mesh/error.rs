//! The one error type of mesh loading: it names the file, the place in it and the problem.

use std::fmt;
use std::path::{Path, PathBuf};

/// A mesh could not be read or is not usable.
///
/// `place` says where in the file (e.g. `line 12`, `byte 4096`, `DataArray "offsets"`,
/// `cell 42`), `problem` what is wrong there. Displayed as `FILE: PLACE: PROBLEM`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LoadError {
    pub file: PathBuf,
    pub place: String,
    pub problem: String,
}

impl LoadError {
    pub fn new(file: &Path, place: impl Into<String>, problem: impl Into<String>) -> Self {
        Self {
            file: file.to_path_buf(),
            place: place.into(),
            problem: problem.into(),
        }
    }

    /// An I/O failure while opening or reading `file`.
    pub fn io(file: &Path, err: &std::io::Error) -> Self {
        Self::new(file, "reading the file", err.to_string())
    }
}

impl fmt::Display for LoadError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}: {}: {}",
            self.file.display(),
            self.place,
            self.problem
        )
    }
}

impl std::error::Error for LoadError {}

/// Builds `LoadError`s for one file without repeating its path at every call.
#[derive(Debug, Clone, Copy)]
pub struct ErrAt<'a>(pub &'a Path);

impl ErrAt<'_> {
    pub fn at(&self, place: impl Into<String>, problem: impl Into<String>) -> LoadError {
        LoadError::new(self.0, place, problem)
    }
}

/// Refuses a declared element count whose data could not fit in the file, before anything
/// is allocated for it (a corrupt or hostile count must give an error, not an abort).
/// `min_bytes_each` is the fewest bytes one element can take in this encoding.
pub fn check_count_fits(
    err: ErrAt<'_>,
    place: &str,
    what: &str,
    count: u64,
    min_bytes_each: u64,
    bytes_available: u64,
) -> Result<usize, LoadError> {
    let needed = count.checked_mul(min_bytes_each.max(1));
    match needed {
        Some(n) if n <= bytes_available && count <= usize::MAX as u64 => Ok(count as usize),
        _ => Err(err.at(
            place,
            format!(
                "{what} count {count} cannot fit in the {bytes_available} bytes that remain \
                 (at least {min_bytes_each} bytes each): the file is truncated or the count is wrong"
            ),
        )),
    }
}
