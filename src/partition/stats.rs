//! How good a partition is, in the terms of Ma (1996), Figure 5: elements per part
//! (balance of the work), physical volume per part (balance of the screen area a part
//! covers, roughly) and boundary faces per part (what a part exchanges with the others).

use super::Partition;
use crate::mesh::TetMesh;
use crate::topology::Topology;
use serde::Serialize;
use std::fmt::Write as _;

/// A count per part and its spread.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CountStats {
    pub per_part: Vec<usize>,
    pub total: usize,
    pub mean: f64,
    /// Population standard deviation over the parts.
    pub std_dev: f64,
    /// `std_dev` as a percentage of `mean` (0 when the mean is 0).
    pub std_dev_percent: f64,
    /// Largest part over the mean (1 is perfect balance; 0 when the mean is 0).
    pub max_over_mean: f64,
}

impl CountStats {
    pub fn new(per_part: Vec<usize>) -> Self {
        let total: usize = per_part.iter().sum();
        let n = per_part.len().max(1) as f64;
        let mean = total as f64 / n;
        let variance = per_part
            .iter()
            .map(|&c| (c as f64 - mean).powi(2))
            .sum::<f64>()
            / n;
        let std_dev = variance.sqrt();
        let max = per_part.iter().copied().max().unwrap_or(0) as f64;
        let ratio = |x: f64| if mean > 0.0 { x / mean } else { 0.0 };
        Self {
            per_part,
            total,
            mean,
            std_dev,
            std_dev_percent: 100.0 * ratio(std_dev),
            max_over_mean: ratio(max),
        }
    }
}

/// Physical volume per part.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct VolumeStats {
    /// Σ |tet volume| over the mesh, in world units³.
    pub total: f64,
    /// Each part's volume over the total (sums to 1 up to rounding).
    pub fraction: Vec<f64>,
    /// Largest part volume over the smallest; `null` when a part has no volume.
    pub largest_over_smallest: Option<f64>,
}

/// The statistics of one partition of one mesh.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PartitionStats {
    pub parts: usize,
    pub tets: usize,
    /// Tets per part.
    pub elements: CountStats,
    pub volume: VolumeStats,
    /// Boundary faces per part: interior faces whose two tets lie in different parts,
    /// counted once for each of the two parts (so `total` is twice `total_cut_faces`).
    pub cut_faces: CountStats,
    /// Interior faces whose two tets lie in different parts, each counted once.
    pub total_cut_faces: usize,
    /// Faces on the mesh's own boundary (exterior faces), per part.
    pub exterior_faces: CountStats,
}

impl PartitionStats {
    /// Measures `partition` of `mesh` (whose topology is `topology`).
    pub fn gather(mesh: &TetMesh, topology: &Topology, partition: &Partition) -> Self {
        let parts = partition.parts;
        let part_of = &partition.part_of;
        let mut volume = vec![0.0f64; parts];
        let mut cut = vec![0usize; parts];
        for (t, &p) in part_of.iter().enumerate() {
            volume[p as usize] += mesh.tet_volume(t).abs();
            for f in 0..4 {
                if let Some((u, _)) = topology.neighbor(t, f) {
                    if part_of[u as usize] != p {
                        cut[p as usize] += 1;
                    }
                }
            }
        }
        let mut exterior = vec![0usize; parts];
        for face in &topology.exterior_faces {
            exterior[part_of[face.tet as usize] as usize] += 1;
        }
        let total_volume: f64 = volume.iter().sum();
        let fraction = volume
            .iter()
            .map(|&v| {
                if total_volume > 0.0 {
                    v / total_volume
                } else {
                    0.0
                }
            })
            .collect();
        let smallest = volume.iter().copied().fold(f64::INFINITY, f64::min);
        let largest = volume.iter().copied().fold(0.0, f64::max);
        let cut_faces = CountStats::new(cut);
        Self {
            parts,
            tets: part_of.len(),
            elements: CountStats::new(partition.counts()),
            volume: VolumeStats {
                total: total_volume,
                fraction,
                largest_over_smallest: (smallest > 0.0).then(|| largest / smallest),
            },
            total_cut_faces: cut_faces.total / 2,
            cut_faces,
            exterior_faces: CountStats::new(exterior),
        }
    }

    /// A table, one row per part, and the summary figures.
    pub fn text(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "{:>6} {:>10} {:>10} {:>10} {:>10}",
            "part", "elements", "volume %", "cut faces", "exterior"
        );
        for p in 0..self.parts {
            let _ = writeln!(
                s,
                "{:>6} {:>10} {:>10.3} {:>10} {:>10}",
                p,
                self.elements.per_part[p],
                100.0 * self.volume.fraction[p],
                self.cut_faces.per_part[p],
                self.exterior_faces.per_part[p]
            );
        }
        let counts = |s: &mut String, name: &str, c: &CountStats| {
            let _ = writeln!(
                s,
                "{name:<15} mean {:.1}, std dev {:.1} ({:.2} % of mean), max/mean {:.4}",
                c.mean, c.std_dev, c.std_dev_percent, c.max_over_mean
            );
        };
        counts(&mut s, "elements", &self.elements);
        let _ = writeln!(
            s,
            "{:<15} largest/smallest {}",
            "volume",
            self.volume
                .largest_over_smallest
                .map_or("- (a part has no volume)".to_string(), |r| format!(
                    "{r:.3}"
                ))
        );
        counts(&mut s, "cut faces", &self.cut_faces);
        let _ = writeln!(
            s,
            "{:<15} {} interior faces between parts ({} counted from both sides)",
            "total cut", self.total_cut_faces, self.cut_faces.total
        );
        let _ = writeln!(
            s,
            "{:<15} {} on the mesh boundary",
            "exterior faces", self.exterior_faces.total
        );
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn count_stats_of_a_known_list() {
        let c = CountStats::new(vec![2, 4, 4, 4, 5, 5, 7, 9]);
        assert_eq!(c.total, 40);
        assert_eq!(c.mean, 5.0);
        assert_eq!(c.std_dev, 2.0);
        assert_eq!(c.std_dev_percent, 40.0);
        assert_eq!(c.max_over_mean, 1.8);
        let empty = CountStats::new(vec![0, 0]);
        assert_eq!((empty.mean, empty.std_dev_percent), (0.0, 0.0));
    }
}
