//! Adaptive refinement, the second march's size (src/gpu/refine.rs): its indirect
//! dispatch from the count refine_decide.wgsl listed, in the march's 2-D grid (the
//! arithmetic of src/gpu/entries.rs `window_grid`), so that no count goes to the host.

//!include common.wgsl

/// [0] the pixels listed.
@group(0) @binding(0) var<storage, read> list: array<u32>;
/// Out: the workgroups x, y, z of the second march.
@group(0) @binding(1) var<storage, read_write> dispatch: array<u32>;
/// x: the march's workgroups along x (`MarchParams.workgroups_x`).
@group(0) @binding(2) var<uniform> grid: vec4<u32>;

// One workgroup of the common size; thread 0 writes.
@compute @workgroup_size(WORKGROUP_SIZE)
fn main(@builtin(local_invocation_index) local: u32) {
    if local != 0u {
        return;
    }
    let blocks = (list[0] + WORKGROUP_SIZE - 1u) / WORKGROUP_SIZE;
    let x = min(blocks, max(grid.x, 1u));
    dispatch[0] = x;
    dispatch[1] = select(0u, (blocks + x - 1u) / x, x > 0u);
    dispatch[2] = 1u;
}
