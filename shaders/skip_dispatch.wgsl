//! Empty-space skipping, the sizes that follow the count (src/gpu/skip.rs): from the
//! number of active exterior faces (scan_blocks.wgsl's total), the visible-face pass's
//! `BlockParams` and its indirect dispatch, so that it runs over the active faces only,
//! not every slot a TF could fill, and no count goes back to the host. The same
//! arithmetic as src/gpu/layout.rs `BlockParams::new`.

//!include common.wgsl

@group(0) @binding(0) var<storage, read> total: array<u32>;
/// Out: item_count, block_count, workgroups_x, 0 (read as a uniform BlockParams later).
@group(0) @binding(1) var<storage, read_write> block_params: array<u32>;
/// Out: the workgroups x, y, z of the visible-face dispatches.
@group(0) @binding(2) var<storage, read_write> dispatch: array<u32>;
/// x: the device's max_compute_workgroups_per_dimension.
@group(0) @binding(3) var<uniform> limits: vec4<u32>;

// One workgroup of the common size (every tetcast pass has it); thread 0 writes.
@compute @workgroup_size(WORKGROUP_SIZE)
fn main(@builtin(local_invocation_index) local: u32) {
    if local != 0u {
        return;
    }
    let count = total[0];
    let blocks = max((count + WORKGROUP_SIZE - 1u) / WORKGROUP_SIZE, 1u);
    let x = min(blocks, max(limits.x, 1u));
    block_params[0] = count;
    block_params[1] = blocks;
    block_params[2] = x;
    block_params[3] = 0u;
    dispatch[0] = x;
    dispatch[1] = (blocks + x - 1u) / x;
    dispatch[2] = 1u;
}
