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
    /// `--image-sample-distance` > 1: interpolating the rays to every pixel (in `frame`).
    pub upsample: Option<f64>,
    /// `--estimate-error`: tracing the sample again and the interval, outside `frame`.
    pub error_estimate: Option<f64>,
    /// `--target-psnr`: the pilot frames and the choice, outside `frame`.
    pub integrator_choice: Option<f64>,
}

/// `--estimate-error` (src/estimate.rs): the image's estimated PSNR against the f64
/// reference and its 95 % interval, from `pixels` pixels traced again. `high_db` is
/// `null` when the sample shows no error (and `psnr_db` then too: +∞).
#[derive(Debug, Clone, Serialize)]
pub struct ErrorEstimateStats {
    pub psnr_db: Option<f64>,
    pub low_db: f64,
    pub high_db: Option<f64>,
    pub pixels: usize,
}

impl ErrorEstimateStats {
    pub fn of(e: &crate::estimate::ErrorEstimate) -> Self {
        Self {
            psnr_db: e.psnr_db.is_finite().then_some(e.psnr_db),
            low_db: e.low_db,
            high_db: e.high_db,
            pixels: e.pixels,
        }
    }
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
    /// Pixels per ray along each axis (`--image-sample-distance`; 1 = a ray per pixel).
    pub image_sample_distance: u32,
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
    /// GPU only: how the march read the mesh, "buffer" or "texture"
    /// (src/gpu/mesh_textures.rs).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mesh_fetch: Option<&'static str>,
    /// GPU: adaptive refinement's pixels {anchors, listed, interpolated} and its error
    /// bound; `null` when every pixel was marched (`--no-refine`, parts, MPI).
    pub refine: Option<serde_json::Value>,
    /// `null` unless `--estimate-error` (or `--target-psnr`).
    pub error_estimate: Option<ErrorEstimateStats>,
    /// `null` unless `--target-psnr`: {integrator, knob, predicted_db, target_db,
    /// refined, pilots} (src/cli/integrator_flags.rs `IntegratorChoiceStats`).
    pub integrator_choice: Option<serde_json::Value>,
    /// Partitioned frames (`--partitions P`, or the parts `render` chose): the distributed
    /// algorithm's keys. Top-level counts are then sums over the parts.
    #[serde(flatten, skip_serializing_if = "Option::is_none")]
    pub distributed: Option<DistributedStats>,
}

/// The distributed algorithm's keys (Ma 1996, §4): per rank and per part, and the load
/// imbalance 1 − avg / max (the paper's Equation 2).
#[derive(Debug, Clone, Serialize)]
pub struct DistributedStats {
    pub partitions: usize,
    pub partitioner: String,
    /// In one process every part is a virtual rank (segments are not sent, and rank 0
    /// sorts and composites every pixel: the other ranks' sort and merge are `null`).
    pub ranks: Vec<RankStats>,
    pub parts: Vec<PartStats>,
    /// From the ranks' ray-casting times (`null` where they cannot be taken).
    pub imbalance_time: Option<f64>,
    /// From the ranks' tet steps: independent of machine noise.
    pub imbalance_steps: f64,
    pub segments: u64,
    /// Pixels whose segments from 3 or more parts interleave in depth.
    pub interleaved_pixels: u64,
    /// Under MPI, seconds of the parts' scatter from rank 0 (0 with `--partitions
    /// pieces`: each rank reads its own); `null` in one process.
    pub scatter_seconds: Option<f64>,
    /// The partition came from the cache ("hit"), was computed and stored ("miss"), or
    /// no cache was used ("off"; src/cache.rs); `null` for a file's pieces.
    pub partition_cache: Option<String>,
    /// How parts were dealt to ranks: "none" or "static:N" (src/balance.rs).
    pub balance: String,
    /// `--frames`: each frame's loads, and their means (then also the top-level
    /// `imbalance_steps` and `imbalance_time`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub frames: Option<Vec<FrameLoadStats>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub summary: Option<FrameLoadStats>,
}

/// The ranks' loads in one frame of a sequence (or their means in `summary`).
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct FrameLoadStats {
    /// 1 − avg / max of the ranks' tet steps.
    pub imbalance_steps: f64,
    /// The same of their cast times.
    pub imbalance_time: f64,
    pub tet_steps_total: f64,
    /// Entries marched and eye starts (segments) of every rank: the work of leaving and
    /// re-entering parts.
    pub starts_total: f64,
    /// Exterior faces the visible-face passes test when each rank builds its own lists
    /// of each part it casts, once per rank and part in a frame (as MPI ranks do): what
    /// splitting a part among ranks repeats.
    pub faces_tested: f64,
    /// Entry-list builds (visible faces, the raster's count and scan) this process ran:
    /// in one process a part's tasks of a frame share one (src/gpu/renderer/segments.rs).
    pub list_builds: f64,
    /// Every task's cast seconds added up (in one process, the whole frame's casting).
    pub cast_seconds_total: f64,
    /// Parts that changed rank before this frame (0: static deals never move one); with
    /// `dynamic`, part copies fetched by a rank that did not hold them.
    pub parts_moved: f64,
    /// The bytes of those parts (as the MPI scatter sends a part).
    pub bytes_moved: f64,
    /// Tasks cast (one per part, or with `dynamic` a rank's run of a part's rows, cut
    /// into pieces that a rank casts in turn or another steals).
    pub tasks: f64,
    /// Tasks a rank stole from another's queue within the frame (`dynamic`).
    pub tasks_stolen: f64,
    /// Tet steps of the pilot frame that predicts a frame without history (`dynamic`'s
    /// first frame, at 1/8 of the size; included in `tet_steps_total`).
    pub pilot_tet_steps: f64,
}

impl FrameLoadStats {
    /// The means of `frames` (`None` for none).
    pub fn mean(frames: &[FrameLoadStats]) -> Option<Self> {
        if frames.is_empty() {
            return None;
        }
        let n = frames.len() as f64;
        let mean = |f: fn(&FrameLoadStats) -> f64| frames.iter().map(f).sum::<f64>() / n;
        Some(Self {
            imbalance_steps: mean(|f| f.imbalance_steps),
            imbalance_time: mean(|f| f.imbalance_time),
            tet_steps_total: mean(|f| f.tet_steps_total),
            starts_total: mean(|f| f.starts_total),
            faces_tested: mean(|f| f.faces_tested),
            list_builds: mean(|f| f.list_builds),
            cast_seconds_total: mean(|f| f.cast_seconds_total),
            parts_moved: mean(|f| f.parts_moved),
            bytes_moved: mean(|f| f.bytes_moved),
            tasks: mean(|f| f.tasks),
            tasks_stolen: mean(|f| f.tasks_stolen),
            pilot_tet_steps: mean(|f| f.pilot_tet_steps),
        })
    }
}

#[derive(Debug, Clone, Serialize)]
pub struct RankStats {
    pub rank: usize,
    pub tet_steps: u64,
    pub segments_sent: u64,
    pub segments_received: u64,
    pub bytes_sent: u64,
    pub seconds: RankSeconds,
}

/// A rank's stage times; view-dependent prep is the visible faces and the raster, ray
/// casting the march (`null` where a stage is not timed apart). With `--send-chunks`,
/// `segment_deliver` is the delivery left after casting (what the frame waits for) and
/// `segment_deliver_overlapped` the MPI time spent while casting went on (it is inside
/// `ray_casting`); otherwise the latter is `null`.
#[derive(Debug, Clone, Default, Serialize)]
pub struct RankSeconds {
    pub view_indep_prep: Option<f64>,
    pub view_dep_prep: Option<f64>,
    pub ray_casting: Option<f64>,
    pub segment_deliver: Option<f64>,
    pub segment_deliver_overlapped: Option<f64>,
    pub segment_sort: Option<f64>,
    pub segment_merge: Option<f64>,
}

#[derive(Debug, Clone, Serialize)]
pub struct PartStats {
    pub part: usize,
    /// The rank that casts it (`--balance`; the part itself without).
    pub rank: usize,
    pub tets: usize,
    pub rays: u64,
    pub entries: u64,
    pub starts: u64,
    pub tet_steps: u64,
    pub step_cap_hits: u64,
    /// The part did no work: outside the view, or wholly transparent under the TF.
    pub culled: bool,
    /// The part's frame, its submits waited on one after another (CPU clock: lavapipe's
    /// timestamps do not time compute).
    pub seconds: f64,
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
