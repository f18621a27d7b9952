//! Entry-list scan, step 3 of 3: each pixel's exclusive offset, its block's offset (from
//! scan_blocks.wgsl) plus the counts of the pixels before it in the block; also the fill
//! pass's cursor, which starts at the offset. Reports what the host must refuse before
//! the fill (it reads these words with the total, in the same readback): a pixel with
//! more than `SORT_MAX_ENTRIES` entries (entries_sort.wgsl could not sort it within the
//! loop limit), and a total past u32 (the offsets wrapped). CPU twin: the scan in
//! src/gpu/twin/entries.rs `rasterize`.

//!include common.wgsl
//!include workgroup_scan.wgsl
//!include raster_common.wgsl

@group(0) @binding(0) var<uniform> params: BlockParams;
@group(0) @binding(1) var<storage, read> counts: array<u32>;
@group(0) @binding(2) var<storage, read> block_offsets: array<u32>;
@group(0) @binding(3) var<storage, read_write> offsets: array<u32>;
@group(0) @binding(4) var<storage, read_write> cursors: array<u32>;
/// [0]: the total (scan_blocks.wgsl writes it, not touched here). Out, zeroed before:
/// [1] the largest count above `SORT_MAX_ENTRIES` (0: none), [2] 1 if the running sum
/// passed u32::MAX.
@group(0) @binding(5) var<storage, read_write> status: array<atomic<u32>, 3>;

@compute @workgroup_size(WORKGROUP_SIZE)
fn main(
    @builtin(workgroup_id) workgroup_id: vec3<u32>,
    @builtin(local_invocation_index) local: u32,
) {
    let block = block_index(workgroup_id, params.workgroups_x);
    let pixel = block * WORKGROUP_SIZE + local;
    var count = 0u;
    if pixel < params.item_count {
        count = counts[pixel];
    }
    let inclusive = workgroup_inclusive_scan(local, count);
    if pixel < params.item_count {
        let base = block_offsets[block];
        let offset = base + inclusive - count;
        offsets[pixel] = offset;
        cursors[pixel] = offset;
        // The block where the running sum passes 2^32 sees its end wrap below its start.
        if base + inclusive < base {
            atomicStore(&status[2], 1u);
        }
        if count > SORT_MAX_ENTRIES {
            atomicMax(&status[1], count);
        }
    }
}
