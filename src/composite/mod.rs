//! Deep compositing of ray segments (Ma 1996, §3.5): the segments that the parts of a
//! partitioned mesh give one pixel, sorted by depth and composited front to back.
//!
//! **Why segments, and why sorted here.** A graph partition gives saw-toothed, non-convex
//! parts, so one pixel's segments from different parts interleave in depth: no part can
//! composite another's, and no order of whole part images is right. Each part writes one
//! segment per start (`t_in`, `t_out`, premultiplied RGB, alpha — src/gpu/march.rs) and
//! never merges across a gap; this module sorts a pixel's segments on `(t_in, part)` —
//! deterministic whatever order they arrive in — and composites them with the optical
//! model's *over* (src/optics.rs: premultiplied colour over black, `A = 1 − T`):
//! `C ← C + (1 − A) · c`, `A ← A + (1 − A) · a`.
//!
//! **Exactness.** With termination off, a ray's segments in depth order composite to the
//! unpartitioned ray's value up to f32 rounding: *over* is associative, so splitting a
//! ray where it crosses a part boundary changes only the rounding (≤ a few ulps per
//! segment; tests/composite.rs bounds it by 1e-6 per segment). With termination on, a
//! part stops a segment at the threshold but the next segment still starts, so a pixel
//! differs from the unpartitioned one by at most `1 − threshold` (what is left behind a
//! terminated segment).

pub mod ownership;

use crate::gpu::layout::CameraUniform;
use crate::gpu::renderer::RaySegment;
use crate::gpu::twin::pixel_ray;

/// A pixel's composited value: premultiplied RGBA and the depth of its first segment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Composited {
    pub rgba: [f32; 4],
    /// `t_in` of the first segment (+∞ for none).
    pub depth: f32,
}

/// The order of one pixel's segments: by `t_in` (f32 total order), ties by part.
pub fn depth_order(a: &RaySegment, b: &RaySegment) -> std::cmp::Ordering {
    a.t_in.total_cmp(&b.t_in).then(a.part.cmp(&b.part))
}

/// Front-to-back *over* of one pixel's segments, already in [`depth_order`]; stops early
/// once the pixel is opaque (alpha exactly 1: nothing behind can show).
///
/// A segment that lies within another one ([`duplicated`]), or that ends where (or
/// before) the segments before it already reach, is the same stretch entered twice, and
/// is dropped. A ray within rounding of a vertex can have f32 Plücker signs that enter
/// two of the boundary faces around it (each edge has one sign, but near zero those
/// signs need not all agree with one line); in the mesh whole the march never
/// integrates a stretch twice (its `t_done`), and across parts this is the same rule
/// (stress case kuhn8-grazing-faces, 4 parts: part 3 enters its first cell twice at a
/// grid vertex, and the second walk runs on to t = 0.741 inside what part 2's segment,
/// starting a rounding later at 0.616, covers to 0.866). A part's own walk is
/// continuous in t, so no genuine segment lies inside another part's.
pub fn composite_sorted(segments: &[RaySegment]) -> Composited {
    let mut rgba = [0.0f32; 4];
    let mut depth = f32::INFINITY;
    let mut reach = f32::NEG_INFINITY;
    for (k, s) in segments.iter().enumerate() {
        if duplicated(segments, k) {
            continue;
        }
        if depth == f32::INFINITY {
            depth = s.t_in;
        } else if s.t_out <= reach {
            continue;
        }
        reach = reach.max(s.t_out);
        let keep = 1.0 - rgba[3];
        if keep <= 0.0 {
            break;
        }
        for (c, v) in rgba.iter_mut().zip(s.rgba) {
            *c += keep * v;
        }
    }
    Composited { rgba, depth }
}

/// Relative slack of [`duplicated`]'s start comparison: where two parts reach the same
/// point by different roundings (a face's plane, a crossing's weights), their t differ
/// by a few ulps.
pub const DUPLICATE_SLACK: f32 = 1e-6;

/// Whether segment `k` of a pixel's segments in [`depth_order`] lies within another:
/// one that starts no later (within [`DUPLICATE_SLACK`] of its t), ends no sooner and is
/// longer (or as long and earlier in the order). The same expression as
/// shaders/segments_composite.wgsl `duplicated`.
pub fn duplicated(segments: &[RaySegment], k: usize) -> bool {
    let s = &segments[k];
    let length = s.t_out - s.t_in;
    segments.iter().enumerate().any(|(m, r)| {
        let slack = DUPLICATE_SLACK * s.t_in.abs().max(r.t_in.abs());
        let longer = r.t_out - r.t_in;
        m != k
            && r.t_in <= s.t_in + slack
            && r.t_out >= s.t_out
            && (longer > length || (longer == length && m < k))
    })
}

/// Sorts one pixel's segments into [`depth_order`] and composites them.
pub fn composite_pixel(segments: &mut [RaySegment]) -> Composited {
    segments.sort_by(depth_order);
    composite_sorted(segments)
}

/// Composites segments of any pixels, in any order, into a `width` × `height` image:
/// premultiplied RGBA, depth +∞ where no segment lies.
pub fn composite_image(width: u32, height: u32, segments: &mut [RaySegment]) -> crate::film::Image {
    sort_segments(segments);
    composite_sorted_image(width, height, segments)
}

/// Turns composited depths (segments' t_in, in the rebased frame every part shares:
/// `CameraUniform::rebased`) into depths from the eye (or the view plane), as the
/// unpartitioned renderer writes them: each pixel's ray offset, as the march has it.
pub fn add_eye_offsets(image: &mut crate::film::Image, camera: &CameraUniform) {
    let width = image.width;
    for (p, depth) in image.depth.iter_mut().enumerate() {
        if depth.is_finite() {
            let (i, j) = (p as u32 % width, p as u32 / width);
            *depth += pixel_ray(camera, i, j).t_offset;
        }
    }
}

/// Sorts segments of any pixels by pixel, then [`depth_order`].
pub fn sort_segments(segments: &mut [RaySegment]) {
    segments.sort_unstable_by(|a, b| a.pixel.cmp(&b.pixel).then(depth_order(a, b)));
}

/// [`composite_image`] of segments already sorted by [`sort_segments`].
pub fn composite_sorted_image(
    width: u32,
    height: u32,
    segments: &[RaySegment],
) -> crate::film::Image {
    let mut image = crate::film::Image::new(width, height);
    for run in segments.chunk_by(|a, b| a.pixel == b.pixel) {
        let p = run[0].pixel as usize;
        let c = composite_sorted(run);
        image.rgba[p] = c.rgba;
        image.depth[p] = c.depth;
    }
    image
}

/// Of segments sorted by [`sort_segments`]: the pixels with segments, and the pixels whose
/// segments come from 3 or more parts with some part's segments not contiguous in depth
/// (interleaved: what no ordering of whole part images can composite).
pub fn count_pixels(sorted: &[RaySegment]) -> (u64, u64) {
    let (mut rays, mut interleaved) = (0, 0);
    for run in sorted.chunk_by(|a, b| a.pixel == b.pixel) {
        rays += 1;
        let mut seen: Vec<u32> = Vec::new();
        let mut broken = false;
        for (k, s) in run.iter().enumerate() {
            if k > 0 && run[k - 1].part != s.part && seen.contains(&s.part) {
                broken = true;
            }
            if !seen.contains(&s.part) {
                seen.push(s.part);
            }
        }
        interleaved += u64::from(broken && seen.len() >= 3);
    }
    (rays, interleaved)
}
