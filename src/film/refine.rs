//! Twin of adaptive image-space refinement (src/gpu/refine.rs, whose header says what
//! it does and why): the decisions of shaders/refine_cells.wgsl and refine_decide.wgsl
//! in the same f32 arithmetic, applied to an image whose every pixel was marched. A
//! refined GPU frame equals [`refine`] of the same frame marched whole, bit for bit: the
//! anchors and the listed pixels are marched alike either way, and the rest are these
//! interpolations of the anchors.

use super::Image;

/// A cell no pixel may be interpolated in (refine_cells.wgsl REFINE_NO_CELL).
pub const NO_CELL: u32 = u32::MAX;

/// How a frame's pixels were cast with refinement on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RefineCounts {
    /// Pixels marched first (even column and row).
    pub anchors: u64,
    /// Pixels marched after the decision.
    pub listed: u64,
    /// Pixels interpolated from their anchors.
    pub interpolated: u64,
}

/// The pixels a refined frame marches first (even column and row) of a `width` ×
/// `height` image; march.wgsl maps its anchor invocations the same way.
pub fn anchor_count(width: u32, height: u32) -> u64 {
    width.div_ceil(2) as u64 * height.div_ceil(2) as u64
}

/// The estimated error of linear interpolation halfway between b and c, from anchors
/// a, b, c, d two pixels apart on a line: (a − b − c + d)/16 per channel.
fn midpoint_error(a: [f32; 4], b: [f32; 4], c: [f32; 4], d: [f32; 4]) -> [f32; 4] {
    [0, 1, 2, 3].map(|k| (((a[k] - b[k]) - (c[k] - d[k])) * 0.0625).abs())
}

fn largest(v: [f32; 4]) -> f32 {
    v[0].max(v[1]).max(v[2].max(v[3]))
}

/// refine_cells.wgsl: per anchor cell (column i/2, row j/2, `width.div_ceil(2)` a row),
/// its corners' common entry count where pixels inside may be interpolated, else
/// [`NO_CELL`]. `image` holds the anchors' values (other pixels are not read); `entries`
/// the candidate entry count of every pixel's ray.
pub fn cell_words(image: &Image, entries: &[u32], error: f32) -> Vec<u32> {
    let (w, h) = (image.width as usize, image.height as usize);
    let at = |i: usize, j: usize| image.rgba[j * w + i];
    let count = |i: usize, j: usize| entries[j * w + i];
    let hit = |i: usize, j: usize| image.depth[j * w + i].is_finite();
    let across = w.div_ceil(2);
    let mut cells = vec![NO_CELL; across * h.div_ceil(2)];
    for (c, word) in cells.iter_mut().enumerate() {
        let (i, j) = (2 * (c % across), 2 * (c / across));
        if !(i >= 2 && i + 4 < w && j >= 2 && j + 4 < h) {
            continue;
        }
        let n = count(i, j);
        let same_entries = count(i + 2, j) == n && count(i, j + 2) == n && count(i + 2, j + 2) == n;
        let same_hit = [(i + 2, j), (i, j + 2), (i + 2, j + 2)]
            .iter()
            .all(|&(x, y)| hit(x, y) == hit(i, j));
        if !(same_entries && same_hit) {
            continue;
        }
        let (a00, a10, a01, a11) = (at(i, j), at(i + 2, j), at(i, j + 2), at(i + 2, j + 2));
        let max4 = |a: [f32; 4], b: [f32; 4]| [0, 1, 2, 3].map(|k| a[k].max(b[k]));
        let ex = max4(
            midpoint_error(at(i - 2, j), a00, a10, at(i + 4, j)),
            midpoint_error(at(i - 2, j + 2), a01, a11, at(i + 4, j + 2)),
        );
        let ey = max4(
            midpoint_error(at(i, j - 2), a00, a01, at(i, j + 4)),
            midpoint_error(at(i + 2, j - 2), a10, a11, at(i + 2, j + 4)),
        );
        if largest([0, 1, 2, 3].map(|k| ex[k] + ey[k])) <= error {
            *word = n;
        }
    }
    cells
}

/// `full` (every pixel marched) as the refined frame makes it: each pixel that is not
/// an anchor and whose cells allow it (refine_decide.wgsl) becomes the mean of its two
/// or four anchors, colour and depth; the others keep their marched values.
pub fn refine(full: &Image, entries: &[u32], error: f32) -> (Image, RefineCounts) {
    let (w, h) = (full.width as usize, full.height as usize);
    assert_eq!(entries.len(), w * h, "an entry count per pixel");
    let cells = cell_words(full, entries, error);
    let across = w.div_ceil(2);
    // A cell by its top-left anchor (i, j), none left of column 0 or above row 0.
    let allows = |i: isize, j: isize, n: u32| {
        i >= 0 && j >= 0 && cells[(j as usize / 2) * across + i as usize / 2] == n
    };
    let mut out = full.clone();
    let mut counts = RefineCounts {
        anchors: anchor_count(full.width, full.height),
        ..RefineCounts::default()
    };
    for j in 0..h {
        for i in 0..w {
            let (odd_i, odd_j) = (i % 2 == 1, j % 2 == 1);
            if !odd_i && !odd_j {
                continue;
            }
            let (i0, i1) = if odd_i { (i - 1, i + 1) } else { (i, i) };
            let (j0, j1) = if odd_j { (j - 1, j + 1) } else { (j, j) };
            let n = entries[j * w + i];
            let (ii, jj) = (i as isize, j as isize);
            let ok = match (odd_i, odd_j) {
                (true, true) => allows(ii - 1, jj - 1, n),
                (true, false) => allows(ii - 1, jj - 2, n) && allows(ii - 1, jj, n),
                _ => allows(ii - 2, jj - 1, n) && allows(ii, jj - 1, n),
            };
            if !ok {
                counts.listed += 1;
                continue;
            }
            let at = |x: usize, y: usize| full.rgba[y * w + x];
            let (a00, a10, a01, a11) = (at(i0, j0), at(i1, j0), at(i0, j1), at(i1, j1));
            out.rgba[j * w + i] =
                [0, 1, 2, 3].map(|k| ((a00[k] + a10[k]) + (a01[k] + a11[k])) * 0.25);
            let d = |x: usize, y: usize| full.depth[y * w + x];
            out.depth[j * w + i] = if d(i0, j0).is_finite() {
                ((d(i0, j0) + d(i1, j0)) + (d(i0, j1) + d(i1, j1))) * 0.25
            } else {
                f32::INFINITY
            };
            counts.interpolated += 1;
        }
    }
    (out, counts)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A `w` × `h` image of `f(i, j)` in every channel, hit everywhere at depth 1.
    fn image_of(w: u32, h: u32, f: impl Fn(f32, f32) -> f32) -> Image {
        let mut image = Image::new(w, h);
        for j in 0..h {
            for i in 0..w {
                let v = f(i as f32, j as f32);
                image.rgba[(j * w + i) as usize] = [v; 4];
                image.depth[(j * w + i) as usize] = 1.0;
            }
        }
        image
    }

    #[test]
    fn a_linear_image_is_interpolated_everywhere_inside_and_exactly() {
        let full = image_of(32, 24, |x, y| 0.25 + x / 128.0 + y / 256.0);
        let entries = vec![1; 32 * 24];
        let (refined, counts) = refine(&full, &entries, 1e-6);
        assert_eq!(counts.anchors, 16 * 12);
        assert_eq!(
            counts.anchors + counts.listed + counts.interpolated,
            32 * 24
        );
        // At least every pixel that is not an anchor 6 or more pixels from the borders
        // (its cells have anchors two further out on each side).
        assert!(
            counts.interpolated >= (32 - 12) * (24 - 12) * 3 / 4,
            "{counts:?}"
        );
        let diff = crate::film::compare(&full, &refined).expect("same size");
        assert!(diff.max_abs <= 1e-6, "{diff}");
    }

    #[test]
    fn the_borders_are_marched() {
        let full = image_of(16, 16, |_, _| 0.5);
        let (_, counts) = refine(&full, &vec![0; 256], 1.0);
        // Columns and rows 0, 1 and 13..16 have no anchors two further out.
        let (w, h) = (16usize, 16usize);
        let cells = cell_words(&full, &vec![0; 256], 1.0);
        for (c, &word) in cells.iter().enumerate() {
            let (i, j) = (2 * (c % 8), 2 * (c / 8));
            assert_eq!(
                word == 0,
                i >= 2 && i + 4 < w && j >= 2 && j + 4 < h,
                "cell ({i}, {j})"
            );
        }
        assert!(counts.listed > 0 && counts.interpolated > 0, "{counts:?}");
    }

    #[test]
    fn curvature_a_different_entry_count_or_a_miss_sends_pixels_to_the_march() {
        // A parabola k x²: (a − b − c + d)/16 = 16k/16 = k along x, which is exactly
        // the linear interpolation's error at the midpoint.
        let k = 1e-3;
        let full = image_of(32, 32, |x, _| k * x * x);
        let entries = vec![2; 32 * 32];
        let (_, tight) = refine(&full, &entries, 0.99 * k);
        let (_, loose) = refine(&full, &entries, 1.01 * k);
        assert_eq!(tight.interpolated, 0, "{tight:?}");
        assert!(loose.interpolated > 0, "{loose:?}");
        // One ray with another entry count keeps every pixel of its cells marched.
        let mut other = entries.clone();
        other[16 * 32 + 17] = 3;
        let (refined, counts) = refine(&full, &other, 1.0);
        let (_, all) = refine(&full, &entries, 1.0);
        assert!(counts.interpolated < all.interpolated);
        assert_eq!(refined.rgba[16 * 32 + 17], full.rgba[16 * 32 + 17]);
        // An anchor that hit nothing beside ones that did.
        let mut missed = full.clone();
        missed.depth[16 * 32 + 16] = f32::INFINITY;
        let (_, counts) = refine(&missed, &entries, 1.0);
        assert!(counts.interpolated < all.interpolated);
    }
}
