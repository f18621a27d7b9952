//! Entry lists, the grid of raster_count.wgsl and raster_fill.wgsl (dispatched
//! indirect), from raster_grid.wgsl's drawn list, with no readback: x × y workgroups
//! over the drawn faces (one-band and taller together, within the dispatch limit as
//! `BlockParams::new` splits it) and z = the most row bands a taller face needs (1 if
//! none). An empty list gives an empty grid.

//!include common.wgsl

/// Blocks over the exterior faces: `workgroups_x` caps x.
@group(0) @binding(0) var<uniform> params: BlockParams;
/// [one-band faces drawn, taller faces, the most bands of any] (raster_grid.wgsl).
@group(0) @binding(1) var<storage, read> drawn_status: array<u32, 3>;
/// Out: the workgroups (x, y, z) of `dispatch_workgroups_indirect`.
@group(0) @binding(2) var<storage, read_write> grid: array<u32, 3>;

// One workgroup of the common size (every tetcast pass has it); thread 0 writes.
@compute @workgroup_size(WORKGROUP_SIZE)
fn main(@builtin(local_invocation_index) local: u32) {
    if local != 0u {
        return;
    }
    let blocks = (drawn_status[0] + drawn_status[1] + WORKGROUP_SIZE - 1u) / WORKGROUP_SIZE;
    let x = min(blocks, max(params.workgroups_x, 1u));
    grid[0] = x;
    grid[1] = select(0u, (blocks + x - 1u) / x, x > 0u);
    grid[2] = max(drawn_status[2], 1u);
}
