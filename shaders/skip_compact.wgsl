//! Empty-space skipping, step 3 of 3 (src/gpu/skip.rs): every locally exterior face of
//! the active sub-mesh (skip_common.wgsl's rule, evaluated again: no flag array is kept)
//! is written at its block's offset plus its rank in the block, so the faces come out in
//! slot order (tet, then local face), the twin's order, with their vertices outward
//! (src/topology.rs FACE_VERTICES). Slots past the count are never read: the visible-face
//! pass is sized to the count (skip_dispatch.wgsl).

//!include common.wgsl
//!include workgroup_scan.wgsl
//!include skip_common.wgsl

@group(0) @binding(0) var<uniform> params: BlockParams;
/// Exclusive offsets of the blocks (scan_blocks.wgsl).
@group(0) @binding(3) var<storage, read> block_offsets: array<u32>;
@group(0) @binding(4) var<storage, read> tets: array<vec4<u32>>;
@group(0) @binding(5) var<storage, read_write> faces: array<ExteriorFace>;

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
        flag = select(0u, 1u, sides.x && !sides.y);
    }
    let inclusive = workgroup_inclusive_scan(local, flag);
    if flag == 1u {
        let ids = tets[slot / 4u];
        let f = slot % 4u;
        // FACE_VERTICES: (1,2,3) (0,3,2) (0,1,3) (0,2,1).
        var v = vec3<u32>(ids.y, ids.z, ids.w);
        if f == 1u {
            v = vec3<u32>(ids.x, ids.w, ids.z);
        } else if f == 2u {
            v = vec3<u32>(ids.x, ids.y, ids.w);
        } else if f == 3u {
            v = vec3<u32>(ids.x, ids.z, ids.y);
        }
        faces[block_offsets[block] + inclusive - 1u] = ExteriorFace(slot, v.x, v.y, v.z);
    }
}
