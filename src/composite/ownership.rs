//! Which rank composites which pixels (the paper's image-space division, §3.5): every
//! rank's segments of a pixel go to its owner, which sorts and composites them.
//! Interleaved rows spread a centred object's pixels evenly over the ranks; strips keep
//! each rank's pixels contiguous (cheaper to gather); tiles are a compromise.

/// Side of a tile of [`Ownership::Tiles`], pixels.
pub const TILE: u32 = 16;

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Ownership {
    /// Bands of whole rows, band k on rank k.
    Strips,
    /// Row r on rank r mod P.
    Interleaved,
    /// 16 × 16 tiles, dealt round-robin in row-major order.
    Tiles,
}

impl Ownership {
    /// The rank, of `ranks`, that owns pixel `p = j · width + i`.
    pub fn owner(self, pixel: u32, width: u32, height: u32, ranks: usize) -> usize {
        let ranks = ranks.max(1);
        let (i, j) = (pixel % width.max(1), pixel / width.max(1));
        match self {
            Ownership::Strips => {
                // Rows split as evenly as possible: rank k has rows [k·H/P, (k+1)·H/P).
                ((j as u64 * ranks as u64) / height.max(1) as u64) as usize
            }
            Ownership::Interleaved => j as usize % ranks,
            Ownership::Tiles => {
                let across = width.div_ceil(TILE) as usize;
                ((j / TILE) as usize * across + (i / TILE) as usize) % ranks
            }
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Ownership::Strips => "strips",
            Ownership::Interleaved => "interleaved",
            Ownership::Tiles => "tiles",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_pixel_has_one_owner_and_every_rank_some_pixels() {
        for (w, h) in [(64, 48), (7, 3), (100, 1)] {
            for ranks in [1, 2, 3, 4, 7] {
                for o in [Ownership::Strips, Ownership::Interleaved, Ownership::Tiles] {
                    let mut count = vec![0usize; ranks];
                    for p in 0..w * h {
                        let r = o.owner(p, w, h, ranks);
                        assert!(r < ranks, "{o:?} {w}x{h} P={ranks}: pixel {p} to {r}");
                        count[r] += 1;
                    }
                    if o != Ownership::Tiles && h as usize >= ranks {
                        assert!(count.iter().all(|&c| c > 0), "{o:?} {w}x{h} P={ranks}");
                    }
                }
            }
        }
    }
}
