//! Entry lists, pass 3: one invocation per pixel sorts its list by t, ties by face id, so
//! the lists are the same on every run whatever order the fill's atomics gave (no two
//! entries of a list are equal: a face covers a pixel once). Short lists (the usual few
//! entries) by insertion sort, longer ones by heapsort, so the loop count stays within
//! llvmpipe's loop limit (raster_common.wgsl) up to `SORT_MAX_ENTRIES` entries: at most
//! 16·17/2 insertion steps, or ≈ 1.5 m (log2 m + 1) ≈ 18,000 heap steps for m = 1,024,
//! whatever lists share the invocation's SIMD batch. A longer list is not sorted:
//! entry_offsets.wgsl reported it and the host refused the frame before this pass.
//! CPU twin: the (insertion) sort in src/gpu/twin/entries.rs `rasterize` (the order is
//! total, so any correct sort gives the same lists).

//!include common.wgsl
//!include raster_common.wgsl

/// Lists up to this long are insertion-sorted.
const INSERTION_MAX: u32 = 16u;

/// Blocks over the pixels.
@group(0) @binding(0) var<uniform> params: BlockParams;
@group(0) @binding(1) var<storage, read> counts: array<u32>;
@group(0) @binding(2) var<storage, read> offsets: array<u32>;
@group(0) @binding(3) var<storage, read_write> entries: array<PixelEntry>;
/// Only this window's lists are in `entries`, from its entry_base on.
@group(0) @binding(4) var<uniform> window: EntryWindow;

/// Restores the max-heap (by `entry_before`) of `entries[start .. start + end]` below
/// heap index `root`.
fn sift_down(start: u32, root0: u32, end: u32) {
    let item = entries[start + root0];
    var root = root0;
    loop {
        var child = 2u * root + 1u;
        if child >= end {
            break;
        }
        if child + 1u < end && entry_before(entries[start + child], entries[start + child + 1u]) {
            child += 1u;
        }
        if !entry_before(item, entries[start + child]) {
            break;
        }
        entries[start + root] = entries[start + child];
        root = child;
    }
    entries[start + root] = item;
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn main(
    @builtin(workgroup_id) workgroup_id: vec3<u32>,
    @builtin(local_invocation_index) local: u32,
) {
    // The dispatch covers the window only: its blocks count from its first pixel.
    let pixel = window.pixel_begin + block_index(workgroup_id, params.workgroups_x) * WORKGROUP_SIZE + local;
    if pixel >= params.item_count || pixel < window.pixel_begin || pixel >= window.pixel_end {
        return;
    }
    let count = counts[pixel];
    let start = offsets[pixel] - window.entry_base;
    let end = start + count;
    if end > arrayLength(&entries) || count > SORT_MAX_ENTRIES {
        return;
    }
    if count <= INSERTION_MAX {
        for (var k = start + 1u; k < end; k++) {
            let item = entries[k];
            var m = k;
            while m > start && entry_before(item, entries[m - 1u]) {
                entries[m] = entries[m - 1u];
                m -= 1u;
            }
            entries[m] = item;
        }
        return;
    }
    for (var i = count / 2u; i > 0u; i--) {
        sift_down(start, i - 1u, count);
    }
    for (var last = count - 1u; last > 0u; last--) {
        let top = entries[start];
        entries[start] = entries[start + last];
        entries[start + last] = top;
        sift_down(start, 0u, last);
    }
}
