//! Shared by the deep-compositing passes of a partitioned frame on the GPU
//! (segments_gather.wgsl → the entry scan → segments_fill.wgsl → segments_composite.wgsl;
//! host: src/gpu/composite.rs; CPU twin: src/composite/mod.rs): one ray segment as the
//! frame holds it, and the order of a pixel's segments.

/// One segment of one part (src/gpu/layout.rs `FrameSegmentGpu`): premultiplied RGBA,
/// t of its first and last points integrated (in the rebased frame every part shares),
/// its pixel, and `key` = part << 11 | its start's place in the part's list for the
/// pixel (eye start first, then entries in t order), so that the order is total.
struct FrameSegment {
    rgba: vec4<f32>,
    t_in: f32,
    t_out: f32,
    pixel: u32,
    key: u32,
}

/// What segments_gather.wgsl appends from (src/gpu/layout.rs `SegmentGatherGpu`): the
/// part's id, and whether its slots hold an eye segment per window pixel from
/// `eye_base` on.
struct SegmentGather {
    part: u32,
    has_eye: u32,
    eye_base: u32,
    _pad: u32,
}

/// Bits of `key` below the part id: a pixel's list holds at most 1,024 entries
/// (SORT_MAX_ENTRIES) and the eye start.
const SEGMENT_SLOT_BITS: u32 = 11u;

/// A u32 whose unsigned order is f32 `total_cmp` order.
fn segment_t_key(t: f32) -> u32 {
    let bits = bitcast<u32>(t);
    if (bits & 0x80000000u) != 0u {
        return ~bits;
    }
    return bits | 0x80000000u;
}

/// Whether `a` goes before `b`: by t_in, ties by part, then by place (twin: the sort on
/// (t_in, part) of src/composite/mod.rs `depth_order`, a part's list already in order).
fn segment_before(a: FrameSegment, b: FrameSegment) -> bool {
    let ka = segment_t_key(a.t_in);
    let kb = segment_t_key(b.t_in);
    return ka < kb || (ka == kb && a.key < b.key);
}
