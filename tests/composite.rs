//! The deep compositing function (src/composite/mod.rs): front-to-back *over* of depth-
//! sorted segments — order, empty pixels, the opaque early-out, and associativity within
//! f32 (a ray split into segments composites to the unsplit value within 1e-6 per
//! segment), against an f64 evaluation.

use tetcast::composite::{composite_image, composite_pixel, composite_sorted};
use tetcast::gpu::renderer::RaySegment;

fn seg(pixel: u32, part: u32, t_in: f32, rgba: [f32; 4]) -> RaySegment {
    RaySegment {
        pixel,
        part,
        t_in,
        t_out: t_in + 0.5,
        rgba,
    }
}

/// f64 front-to-back over, in the given order.
fn over64(segments: &[RaySegment]) -> [f64; 4] {
    let mut acc = [0.0f64; 4];
    for s in segments {
        let keep = 1.0 - acc[3];
        for (a, v) in acc.iter_mut().zip(s.rgba) {
            *a += keep * v as f64;
        }
    }
    acc
}

#[test]
fn segments_are_composited_front_to_back_whatever_order_they_arrive_in() {
    let red = seg(0, 1, 2.0, [0.5, 0.0, 0.0, 0.5]);
    let blue = seg(0, 0, 1.0, [0.0, 0.0, 0.25, 0.25]);
    let mut a = [red, blue];
    let mut b = [blue, red];
    let (ca, cb) = (composite_pixel(&mut a), composite_pixel(&mut b));
    assert_eq!(ca, cb);
    // Blue is in front: red shows through 1 − 0.25 of it.
    assert_eq!(ca.rgba, [0.375, 0.0, 0.25, 0.625]);
    assert_eq!(ca.depth, 1.0);
    // Equal t_in: the part id decides, so the result does not depend on arrival.
    let x = seg(0, 3, 1.0, [0.2, 0.0, 0.0, 0.2]);
    let y = seg(0, 2, 1.0, [0.0, 0.4, 0.0, 0.4]);
    let (mut p, mut q) = ([x, y], [y, x]);
    assert_eq!(composite_pixel(&mut p), composite_pixel(&mut q));
    assert_eq!(p[0].part, 2);
}

#[test]
fn an_empty_pixel_is_transparent_at_infinite_depth() {
    let c = composite_sorted(&[]);
    assert_eq!(c.rgba, [0.0; 4]);
    assert_eq!(c.depth, f32::INFINITY);
    let mut segments = vec![seg(3, 0, 1.0, [0.1, 0.1, 0.1, 0.1])];
    let image = composite_image(2, 2, &mut segments);
    for p in 0..3 {
        assert_eq!(image.rgba[p], [0.0; 4]);
        assert_eq!(image.depth[p], f32::INFINITY);
    }
    assert_eq!(image.rgba[3], [0.1; 4]);
}

#[test]
fn an_opaque_segment_hides_everything_behind_it() {
    let front = seg(0, 0, 1.0, [0.3, 0.2, 0.1, 1.0]);
    let behind = seg(0, 1, 2.0, [1.0, 1.0, 1.0, 1.0]);
    let c = composite_sorted(&[front, behind]);
    assert_eq!(c.rgba, [0.3, 0.2, 0.1, 1.0]);
}

/// A ray's segments split at arbitrary points: the pieces of a uniform medium of optical
/// depth τ·L composite to its unsplit alpha and colour within 1e-6 per piece.
#[test]
fn splitting_a_ray_changes_its_value_by_rounding_only() {
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let mut next = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((state >> 40) as f64) / (1u64 << 24) as f64
    };
    for _ in 0..200 {
        let pieces = 2 + (next() * 30.0) as usize;
        let depths: Vec<f64> = (0..pieces).map(|_| next() * 0.5).collect();
        let colour = [next(), next(), next()];
        // A piece of optical depth d and colour c: alpha 1 − e^{−d}, premultiplied c·alpha.
        let segments: Vec<RaySegment> = depths
            .iter()
            .enumerate()
            .map(|(k, &d)| {
                let a = -(-d).exp_m1();
                seg(
                    0,
                    k as u32,
                    k as f32,
                    [
                        (colour[0] * a) as f32,
                        (colour[1] * a) as f32,
                        (colour[2] * a) as f32,
                        a as f32,
                    ],
                )
            })
            .collect();
        let total: f64 = depths.iter().sum();
        let whole_alpha = -(-total).exp_m1();
        let c = composite_sorted(&segments);
        let exact = over64(&segments);
        for k in 0..4 {
            let bound = 1e-6 * pieces as f64;
            assert!(
                (c.rgba[k] as f64 - exact[k]).abs() <= bound,
                "{k}: {c:?} vs {exact:?}"
            );
        }
        assert!((c.rgba[3] as f64 - whole_alpha).abs() <= 1e-6 * pieces as f64);
        assert!((c.rgba[0] as f64 - colour[0] * whole_alpha).abs() <= 1e-6 * pieces as f64);
    }
}

/// A stretch entered twice (two parts' signs both taking a vertex's boundary faces) is
/// composited once, as the unpartitioned march's `t_done` does; what reaches past the
/// stretches before it (the next part's) still counts, and so does the first segment.
#[test]
fn a_segment_inside_the_stretches_before_it_is_dropped() {
    let whole = RaySegment {
        pixel: 0,
        part: 0,
        t_in: 1.0,
        t_out: 2.0,
        rgba: [0.4, 0.4, 0.4, 0.4],
    };
    let duplicate = RaySegment {
        part: 1,
        t_out: 1.25,
        rgba: [0.1, 0.1, 0.1, 0.1],
        ..whole
    };
    let next = RaySegment {
        part: 1,
        t_in: 2.0,
        t_out: 3.0,
        rgba: [0.5, 0.5, 0.5, 0.5],
        ..whole
    };
    let mut with = [duplicate, next, whole];
    let mut without = [next, whole];
    assert_eq!(composite_pixel(&mut with), composite_pixel(&mut without));
    // 0.4 + 0.6 · 0.5.
    let c = composite_pixel(&mut without).rgba;
    assert!(c.iter().all(|v| (v - 0.7).abs() < 1e-6), "{c:?}");
    // A lone segment is never dropped, whatever its extent.
    let point = RaySegment {
        t_out: 1.0,
        ..whole
    };
    assert_eq!(composite_sorted(&[point]).rgba, [0.4; 4]);
}

/// The duplicate may also come first in depth order, a rounding before the genuine
/// segment that holds it (kuhn8-grazing-faces in 4 parts: part 3's second walk from
/// 0.616025388 to 0.741, part 2's segment from 0.616025448 to 0.866): it lies within
/// the longer one and is dropped; two genuine segments that only abut both count.
#[test]
fn a_segment_within_a_later_starting_longer_one_is_dropped() {
    let genuine = RaySegment {
        pixel: 0,
        part: 2,
        t_in: 0.616_025_45,
        t_out: 0.866_025_4,
        rgba: [0.2, 0.2, 0.2, 0.2],
    };
    let duplicate = RaySegment {
        part: 3,
        t_in: 0.616_025_4,
        t_out: 0.741_025_4,
        rgba: [0.1, 0.1, 0.1, 0.1],
        ..genuine
    };
    let before = RaySegment {
        part: 3,
        t_in: 0.366_025_4,
        t_out: 0.616_025_4,
        rgba: [0.2, 0.2, 0.2, 0.2],
        ..genuine
    };
    let mut with = [genuine, duplicate, before];
    let mut without = [genuine, before];
    assert!(duplicate.t_in < genuine.t_in, "the duplicate sorts first");
    assert_eq!(composite_pixel(&mut with), composite_pixel(&mut without));
    // 0.2 + 0.8 · 0.2: both genuine segments, abutting at 0.616.
    let c = composite_pixel(&mut without).rgba;
    assert!(c.iter().all(|v| (v - 0.36).abs() < 1e-6), "{c:?}");
    // Beyond the slack it is not a duplicate: a segment starting clearly earlier counts.
    let earlier = RaySegment {
        t_in: 0.5,
        ..duplicate
    };
    let mut apart = [genuine, earlier, before];
    assert_ne!(composite_pixel(&mut apart), composite_pixel(&mut without));
}
