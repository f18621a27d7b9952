//! Entry-list scan, step 1 of 3: the sum of the per-pixel entry counts of each block of
//! WORKGROUP_SIZE pixels. Step 2 is scan_blocks.wgsl (block offsets and the total), step 3
//! entry_offsets.wgsl. CPU twin: the scan in src/gpu/twin/entries.rs `rasterize`.

//!include common.wgsl
//!include workgroup_scan.wgsl

/// Blocks over the pixels.
@group(0) @binding(0) var<uniform> params: BlockParams;
@group(0) @binding(1) var<storage, read> counts: array<u32>;
@group(0) @binding(2) var<storage, read_write> block_sums: array<u32>;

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
    // Every thread reaches the barriers inside the scan (uniform control flow).
    workgroup_inclusive_scan(local, count);
    let total = workgroup_scan_total();
    if local == 0u && block < params.block_count {
        block_sums[block] = total;
    }
}
