//! Entry lists, pass 3: one invocation per pixel insertion-sorts its list by t, ties by
//! face id, so the lists are the same on every run whatever order the fill's atomics
//! gave (lists are short: a few entries per pixel). CPU twin: the sort in
//! src/gpu/twin/entries.rs `rasterize`.

//!include common.wgsl
//!include raster_common.wgsl

/// Blocks over the pixels.
@group(0) @binding(0) var<uniform> params: BlockParams;
@group(0) @binding(1) var<storage, read> counts: array<u32>;
@group(0) @binding(2) var<storage, read> offsets: array<u32>;
@group(0) @binding(3) var<storage, read_write> entries: array<PixelEntry>;

@compute @workgroup_size(WORKGROUP_SIZE)
fn main(
    @builtin(workgroup_id) workgroup_id: vec3<u32>,
    @builtin(local_invocation_index) local: u32,
) {
    let pixel = block_index(workgroup_id, params.workgroups_x) * WORKGROUP_SIZE + local;
    if pixel >= params.item_count {
        return;
    }
    let start = offsets[pixel];
    let end = start + counts[pixel];
    if end > arrayLength(&entries) {
        return;
    }
    for (var k = start + 1u; k < end; k++) {
        let item = entries[k];
        var m = k;
        while m > start && entry_before(item, entries[m - 1u]) {
            entries[m] = entries[m - 1u];
            m -= 1u;
        }
        entries[m] = item;
    }
}
