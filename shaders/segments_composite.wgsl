//! Deep compositing on the GPU, pass 3 of 3: one invocation per pixel sorts its segments
//! by (t_in, part, place) — insertion sort for short lists, heapsort up to
//! SORT_MAX_ENTRIES (the entry scan reported a longer one and the host composites that
//! frame on the CPU instead) — and composites them front to back with the optical
//! model's *over*, dropping a segment that ends inside the stretches before it (the same
//! stretch entered twice). CPU twin: src/composite/mod.rs `composite_sorted` (same order,
//! same arithmetic) and `count_pixels`.

//!include common.wgsl
//!include raster_common.wgsl
//!include segments_common.wgsl

const INSERTION_MAX: u32 = 16u;

/// Blocks over the image's pixels.
@group(0) @binding(0) var<uniform> params: BlockParams;
@group(0) @binding(1) var<storage, read> counts: array<u32>;
@group(0) @binding(2) var<storage, read> offsets: array<u32>;
@group(0) @binding(3) var<storage, read_write> sorted: array<FrameSegment>;
/// Premultiplied RGBA and the t_in of the first segment (f32::MAX for none; the host
/// adds each pixel's offset from the eye).
@group(0) @binding(4) var<storage, read_write> out_rgba: array<vec4<f32>>;
@group(0) @binding(5) var<storage, read_write> out_depth: array<f32>;
/// [0] pixels with a segment, [1] pixels whose segments come from 3 or more parts with
/// some part's not contiguous in depth, [2] pixels with a part id of 128 or more (not
/// judged for [1]).
@group(0) @binding(6) var<storage, read_write> tallies: array<atomic<u32>, 3>;

fn sift_down(start: u32, root0: u32, end: u32) {
    let item = sorted[start + root0];
    var root = root0;
    loop {
        var child = 2u * root + 1u;
        if child >= end {
            break;
        }
        if child + 1u < end && segment_before(sorted[start + child], sorted[start + child + 1u]) {
            child += 1u;
        }
        if !segment_before(item, sorted[start + child]) {
            break;
        }
        sorted[start + root] = sorted[start + child];
        root = child;
    }
    sorted[start + root] = item;
}

fn sort_range(start: u32, count: u32) {
    let end = start + count;
    if count <= INSERTION_MAX {
        for (var k = start + 1u; k < end; k++) {
            let item = sorted[k];
            var m = k;
            while m > start && segment_before(item, sorted[m - 1u]) {
                sorted[m] = sorted[m - 1u];
                m -= 1u;
            }
            sorted[m] = item;
        }
        return;
    }
    for (var i = count / 2u; i > 0u; i--) {
        sift_down(start, i - 1u, count);
    }
    for (var last = count - 1u; last > 0u; last--) {
        let top = sorted[start];
        sorted[start] = sorted[start + last];
        sorted[start + last] = top;
        sift_down(start, 0u, last);
    }
}

/// src/composite/mod.rs `DUPLICATE_SLACK`.
const DUPLICATE_SLACK: f32 = 1e-6;

/// Whether the pixel's sorted segment k lies within another (src/composite/mod.rs
/// `duplicated`, the same expression): the same stretch entered twice.
fn duplicated(start: u32, count: u32, k: u32) -> bool {
    let s = sorted[start + k];
    let length = s.t_out - s.t_in;
    var found = false;
    for (var m = 0u; m < count; m++) {
        let r = sorted[start + m];
        let slack = DUPLICATE_SLACK * max(abs(s.t_in), abs(r.t_in));
        let longer = r.t_out - r.t_in;
        found = found || (m != k && r.t_in <= s.t_in + slack && r.t_out >= s.t_out
            && (longer > length || (longer == length && m < k)));
    }
    return found;
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn main(
    @builtin(workgroup_id) workgroup_id: vec3<u32>,
    @builtin(local_invocation_index) local: u32,
) {
    let pixel = block_index(workgroup_id, params.workgroups_x) * WORKGROUP_SIZE + local;
    if pixel >= params.item_count {
        return;
    }
    let count = counts[pixel];
    let start = offsets[pixel];
    var rgba = vec4<f32>(0.0);
    var depth = 3.4028235e38;
    if count == 0u || count > SORT_MAX_ENTRIES || start + count > arrayLength(&sorted) {
        out_rgba[pixel] = rgba;
        out_depth[pixel] = depth;
        return;
    }
    sort_range(start, count);
    var reach = -3.4028235e38;
    // Parts seen (ids below 128), runs of one part, and whether an id was too large.
    var seen = vec4<u32>(0u);
    var distinct = 0u;
    var runs = 0u;
    var last_part = 0xffffffffu;
    var large = false;
    for (var k = 0u; k < count; k++) {
        let s = sorted[start + k];
        let part = s.key >> SEGMENT_SLOT_BITS;
        if part != last_part {
            runs++;
            last_part = part;
            if part < 128u {
                let word = part >> 5u;
                let bit = 1u << (part & 31u);
                if (seen[word] & bit) == 0u {
                    seen[word] |= bit;
                    distinct++;
                }
            } else {
                large = true;
            }
        }
        if duplicated(start, count, k) {
            continue;
        }
        if depth == 3.4028235e38 {
            depth = s.t_in;
        } else if s.t_out <= reach {
            continue;
        }
        reach = max(reach, s.t_out);
        let keep = 1.0 - rgba.w;
        if keep <= 0.0 {
            continue;
        }
        rgba = vec4<f32>(
            rgba.x + keep * s.rgba.x,
            rgba.y + keep * s.rgba.y,
            rgba.z + keep * s.rgba.z,
            rgba.w + keep * s.rgba.w,
        );
    }
    out_rgba[pixel] = rgba;
    out_depth[pixel] = depth;
    atomicAdd(&tallies[0], 1u);
    if large {
        atomicAdd(&tallies[2], 1u);
    } else if runs > distinct && distinct >= 3u {
        atomicAdd(&tallies[1], 1u);
    }
}
