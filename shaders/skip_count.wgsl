//! Empty-space skipping, step 2 of 3 (src/gpu/skip.rs): per tet face (slot
//! tet · 4 + face), the neighbour the march may step into — the mesh's neighbour when
//! both tets are active, else none, so a ray leaves the active sub-mesh there — and
//! whether the face is *locally exterior* to the active sub-mesh (skip_common.wgsl, the
//! rule that also makes a part's cut faces). Counts those faces per block for the compaction (scan_blocks.wgsl,
//! then skip_compact.wgsl). Twin: src/gpu/twin/skip.rs `active_arrays`.

//!include common.wgsl
//!include workgroup_scan.wgsl
//!include skip_common.wgsl

@group(0) @binding(0) var<uniform> params: BlockParams;
/// Out: the neighbours the march uses.
@group(0) @binding(3) var<storage, read_write> masked: array<u32>;
@group(0) @binding(4) var<storage, read_write> block_sums: array<u32>;

@compute @workgroup_size(WORKGROUP_SIZE)
fn main(
    @builtin(workgroup_id) workgroup_id: vec3<u32>,
    @builtin(local_invocation_index) local: u32,
) {
    let block = block_index(workgroup_id, params.workgroups_x);
    let slot = block * WORKGROUP_SIZE + local;
    var flag = 0u;
    if slot < params.item_count {
        let sides = slot_sides(slot);
        masked[slot] = select(NO_NEIGHBOR, neighbors[slot], sides.x && sides.y);
        flag = select(0u, 1u, sides.x && !sides.y);
    }
    // Every thread reaches the barriers inside the scan (uniform control flow).
    workgroup_inclusive_scan(local, flag);
    let total = workgroup_scan_total();
    if local == 0u && block < params.block_count {
        block_sums[block] = total;
    }
}
