//! Compaction, step 3 of 3: every item whose flag is 1 writes its id at its block's
//! offset plus its rank within the block, so the ids come out in ascending order, the
//! same on every run and every device. CPU twin: src/gpu/visible_faces.rs `cpu_compact`.

//!include common.wgsl
//!include workgroup_scan.wgsl

@group(0) @binding(0) var<uniform> params: BlockParams;
@group(0) @binding(1) var<storage, read> flags: array<u32>;
/// Exclusive offsets of the blocks (scan_blocks.wgsl).
@group(0) @binding(2) var<storage, read> block_offsets: array<u32>;
@group(0) @binding(3) var<storage, read_write> ids: array<u32>;

@compute @workgroup_size(WORKGROUP_SIZE)
fn main(
    @builtin(workgroup_id) workgroup_id: vec3<u32>,
    @builtin(local_invocation_index) local: u32,
) {
    let block = block_index(workgroup_id, params.workgroups_x);
    let item = block * WORKGROUP_SIZE + local;
    var flag = 0u;
    if item < params.item_count {
        flag = flags[item];
    }
    let inclusive = workgroup_inclusive_scan(local, flag);
    if flag == 1u {
        ids[block_offsets[block] + inclusive - 1u] = item;
    }
}
