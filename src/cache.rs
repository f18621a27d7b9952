//! The on-disk cache of view-independent preprocessing that costs more to redo than to
//! read back. Today that is partitions: METIS on a 998,250-tet Kuhn grid takes 0.63–0.71 s
//! on this project's 2-core machines, reading its 4 MB back a few milliseconds. Topology
//! is not cached: it builds in 0.34 s per million tets, and what it holds (faces,
//! neighbours, face planes: ~180 MiB per million tets) would take a good part of that to read.
//!
//! An entry is one file named by a BLAKE3 key over everything its result depends on: the
//! kind of entry, tetcast's version, the parameters, and the mesh's content (its points
//! and tets, so any file format and any `.pvtu`'s pieces are covered). A file holds a
//! magic word, the value count and the values (little-endian u32); one that does not
//! check out is a miss and is written again. Writes go to a temporary file and are
//! renamed into place, so a reader never sees half an entry. After each write the folder
//! is trimmed to [`MAX_BYTES`], oldest entries first.

use crate::mesh::TetMesh;
use crate::partition::{Partition, Partitioner};
use std::io;
use std::path::{Path, PathBuf};

/// The most bytes the cache folder keeps.
pub const MAX_BYTES: u64 = 1 << 30;

/// The first word of every entry file.
const MAGIC: u32 = 0x7463_6331; // "tcc1"

/// A cache folder.
#[derive(Debug, Clone)]
pub struct Cache {
    dir: PathBuf,
}

/// What a lookup did, for `-v` and the stats.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CacheUse {
    /// Read from the cache.
    Hit,
    /// Computed and written to the cache.
    Miss,
    /// No cache (`--no-cache`).
    Off,
}

impl CacheUse {
    pub fn name(self) -> &'static str {
        match self {
            CacheUse::Hit => "hit",
            CacheUse::Miss => "miss",
            CacheUse::Off => "off",
        }
    }
}

impl Cache {
    /// The user's cache folder: `$XDG_CACHE_HOME/tetcast`, else `$HOME/.cache/tetcast`.
    pub fn default_dir() -> Option<PathBuf> {
        let base = std::env::var_os("XDG_CACHE_HOME")
            .filter(|v| !v.is_empty())
            .map(PathBuf::from)
            .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cache")))?;
        Some(base.join("tetcast"))
    }

    pub fn new(dir: impl Into<PathBuf>) -> Self {
        Self { dir: dir.into() }
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    fn path(&self, key: &str) -> PathBuf {
        self.dir.join(format!("{key}.bin"))
    }

    /// The values stored under `key`, or `None` (absent, unreadable or malformed).
    pub fn load_u32s(&self, key: &str) -> Option<Vec<u32>> {
        let bytes = std::fs::read(self.path(key)).ok()?;
        let words: Vec<u32> = bytes
            .chunks_exact(4)
            .map(|c| u32::from_le_bytes(c.try_into().expect("4 bytes")))
            .collect();
        match words.as_slice() {
            [MAGIC, count, values @ ..]
                if bytes.len() % 4 == 0 && *count as usize == values.len() =>
            {
                Some(values.to_vec())
            }
            _ => None,
        }
    }

    /// Stores `values` under `key`, then trims the folder to [`MAX_BYTES`].
    pub fn store_u32s(&self, key: &str, values: &[u32]) -> io::Result<()> {
        std::fs::create_dir_all(&self.dir)?;
        let mut bytes = Vec::with_capacity(8 + 4 * values.len());
        bytes.extend_from_slice(&MAGIC.to_le_bytes());
        bytes.extend_from_slice(&(values.len() as u32).to_le_bytes());
        for v in values {
            bytes.extend_from_slice(&v.to_le_bytes());
        }
        let tmp = self.dir.join(format!("{key}.{}.tmp", std::process::id()));
        std::fs::write(&tmp, &bytes)?;
        std::fs::rename(&tmp, self.path(key))?;
        self.trim(MAX_BYTES)
    }

    /// Removes the oldest entries until the folder holds at most `max` bytes.
    pub fn trim(&self, max: u64) -> io::Result<()> {
        let mut entries: Vec<(std::time::SystemTime, u64, PathBuf)> = std::fs::read_dir(&self.dir)?
            .filter_map(|e| {
                let e = e.ok()?;
                let meta = e.metadata().ok()?;
                let path = e.path();
                if path.extension()? != "bin" {
                    return None;
                }
                Some((meta.modified().ok()?, meta.len(), path))
            })
            .collect();
        entries.sort();
        let mut total: u64 = entries.iter().map(|(_, len, _)| len).sum();
        for (_, len, path) in entries {
            if total <= max {
                break;
            }
            std::fs::remove_file(&path)?;
            total -= len;
        }
        Ok(())
    }
}

/// The key of a partition of `mesh` into `parts` by `method`.
pub fn partition_key(mesh: &TetMesh, parts: usize, method: Partitioner) -> String {
    let mut h = blake3::Hasher::new();
    h.update(b"partition\0");
    h.update(env!("CARGO_PKG_VERSION").as_bytes());
    h.update(&(parts as u64).to_le_bytes());
    h.update(method.name().as_bytes());
    h.update(&(mesh.points.len() as u64).to_le_bytes());
    for p in &mesh.points {
        for c in p.to_array() {
            h.update(&c.to_le_bytes());
        }
    }
    h.update(bytemuck::cast_slice(&mesh.tets));
    h.finalize().to_hex().to_string()
}

/// `compute`'s partition of `mesh`, read from `cache` when it holds one for the same
/// mesh and parameters, else computed and stored (a failed store only warns: the cache
/// is a speed-up, never a reason to fail).
pub fn cached_partition<E>(
    cache: Option<&Cache>,
    mesh: &TetMesh,
    parts: usize,
    method: Partitioner,
    compute: impl FnOnce() -> Result<Partition, E>,
) -> Result<(Partition, CacheUse), E> {
    let Some(cache) = cache else {
        return Ok((compute()?, CacheUse::Off));
    };
    let key = partition_key(mesh, parts, method);
    if let Some(part_of) = cache.load_u32s(&key) {
        let fits =
            part_of.len() == mesh.tets.len() && part_of.iter().all(|&p| (p as usize) < parts);
        if fits {
            return Ok((Partition { parts, part_of }, CacheUse::Hit));
        }
    }
    let partition = compute()?;
    if let Err(e) = cache.store_u32s(&key, &partition.part_of) {
        eprintln!(
            "warning: could not write the partition cache in {}: {e} (--no-cache skips it)",
            cache.dir().display()
        );
    }
    Ok((partition, CacheUse::Miss))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> Cache {
        let dir = std::env::temp_dir().join(format!("tetcast-cache-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        Cache::new(dir)
    }

    #[test]
    fn values_round_trip_and_a_malformed_entry_is_a_miss() {
        let cache = scratch("round-trip");
        assert_eq!(cache.load_u32s("k"), None);
        cache.store_u32s("k", &[3, 1, 4, 1, 5]).expect("store");
        assert_eq!(cache.load_u32s("k"), Some(vec![3, 1, 4, 1, 5]));
        // Cut short: the count no longer matches.
        let path = cache.path("k");
        let bytes = std::fs::read(&path).unwrap();
        std::fs::write(&path, &bytes[..bytes.len() - 4]).unwrap();
        assert_eq!(cache.load_u32s("k"), None);
        std::fs::write(&path, b"not an entry").unwrap();
        assert_eq!(cache.load_u32s("k"), None);
    }

    #[test]
    fn trimming_drops_the_oldest_entries_first() {
        let cache = scratch("trim");
        for (k, n) in [("a", 100), ("b", 100), ("c", 100)] {
            cache.store_u32s(k, &vec![7; n]).expect("store");
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
        // Each entry is 8 + 400 bytes: keep room for two.
        cache.trim(2 * 408).expect("trim");
        assert_eq!(cache.load_u32s("a"), None);
        assert!(cache.load_u32s("b").is_some() && cache.load_u32s("c").is_some());
    }
}
