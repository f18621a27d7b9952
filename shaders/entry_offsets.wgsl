//! Entry-list scan, step 3 of 3: each pixel's exclusive offset, its block's offset (from
//! scan_blocks.wgsl) plus the counts of the pixels before it in the block; also the fill
//! pass's cursor, which starts at the offset. CPU twin: the scan in
//! src/gpu/twin/entries.rs `rasterize`.

//!include common.wgsl
//!include workgroup_scan.wgsl

@group(0) @binding(0) var<uniform> params: BlockParams;
@group(0) @binding(1) var<storage, read> counts: array<u32>;
@group(0) @binding(2) var<storage, read> block_offsets: array<u32>;
@group(0) @binding(3) var<storage, read_write> offsets: array<u32>;
@group(0) @binding(4) var<storage, read_write> cursors: array<u32>;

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
        let offset = block_offsets[block] + inclusive - count;
        offsets[pixel] = offset;
        cursors[pixel] = offset;
    }
}
