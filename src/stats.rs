//! The `--stats` JSON object of `tetcast render` — an interface scripts outside the
//! project rely on. Keys a backend cannot fill are `null`. Stage times and `frame` are
//! medians over the repeats; the counts are for one frame.

use serde::Serialize;

/// Wall-clock seconds per stage (`None` = the backend has no such stage).
#[derive(Debug, Clone, Default, Serialize)]
pub struct StageSeconds {
    pub load: Option<f64>,
    pub view_indep_prep: Option<f64>,
    pub upload: Option<f64>,
    pub visible_faces: Option<f64>,
    pub raster: Option<f64>,
    pub march: Option<f64>,
    pub readback: Option<f64>,
    /// One whole frame: view-dependent work through the finished image.
    pub frame: Option<f64>,
}

/// The GPU adapter a frame ran on (wgpu's names); `null` for the CPU backend.
#[derive(Debug, Clone, Serialize)]
pub struct AdapterStats {
    pub name: String,
    pub backend: String,
}

#[derive(Debug, Clone, Serialize)]
pub struct RenderStatsJson {
    pub version: &'static str,
    pub backend: &'static str,
    pub adapter: Option<AdapterStats>,
    pub mesh: String,
    pub field: String,
    pub size: [u32; 2],
    pub integrator: String,
    pub termination: f64,
    pub repeat: usize,
    pub seconds: StageSeconds,
    pub pixels: u64,
    /// Pixels with at least one entry.
    pub rays: u64,
    pub entries: u64,
    pub tet_steps: u64,
    pub step_cap_hits: u64,
    /// GPU only: entry-list overflows that forced a retry.
    pub entry_retries: Option<u64>,
    /// GPU only: windows the entry lists were built and marched in (1 unless they
    /// exceed one storage binding).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub entry_tiles: Option<u64>,
}

/// The median of a non-empty list of seconds (`None` when empty).
pub fn median(seconds: &[f64]) -> Option<f64> {
    if seconds.is_empty() {
        return None;
    }
    let mut s = seconds.to_vec();
    s.sort_by(f64::total_cmp);
    let n = s.len();
    Some(if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_of_odd_and_even_counts() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(median(&[4.0, 1.0, 2.0, 3.0]), Some(2.5));
        assert_eq!(median(&[]), None);
    }
}
