//! Entry lists, pass 1: the faces too tall for one band (raster_grid.wgsl counted the
//! others itself) are drawn with the edge functions of raster_common.wgsl by one
//! invocation per band of rows of their pixel box, and each covered pixel centre is
//! counted (atomically). The grid is x × y workgroups over the drawn list and z row bands
//! (raster_dispatch.wgsl, dispatched indirect); the list's one-band faces, at its front,
//! return at once. Invocation z takes rows box.z + z, + Z, + 2Z, … (Z = the grid's z),
//! at most `raster_band_rows` of them, so the work of one invocation is bounded whatever
//! the face's size (the loop limit in raster_common.wgsl). The counts are then
//! prefix-summed (entry_blocks.wgsl, scan_blocks.wgsl, entry_offsets.wgsl). CPU twin:
//! src/gpu/twin/entries.rs `rasterize`, pass 1.

//!include common.wgsl
//!include raster_common.wgsl

@group(0) @binding(0) var<uniform> camera: Camera;
/// Blocks over the exterior faces: `item_count` is the drawn list's length.
@group(0) @binding(1) var<uniform> params: BlockParams;
/// [one-band faces drawn, taller faces, the most bands] (raster_grid.wgsl).
@group(0) @binding(2) var<storage, read> drawn_status: array<u32, 3>;
@group(0) @binding(3) var<storage, read> drawn: array<u32>;
@group(0) @binding(4) var<storage, read> faces: array<ExteriorFace>;
@group(0) @binding(5) var<storage, read> points: array<vec4<f32>>;
@group(0) @binding(6) var<storage, read_write> counts: array<atomic<u32>>;

@compute @workgroup_size(WORKGROUP_SIZE)
fn main(
    @builtin(workgroup_id) workgroup_id: vec3<u32>,
    @builtin(num_workgroups) groups: vec3<u32>,
    @builtin(local_invocation_index) local: u32,
) {
    let slot = block_index(workgroup_id, groups.x) * WORKGROUP_SIZE + local;
    let small = drawn_status[0];
    if slot < small || slot >= small + drawn_status[1] {
        return;
    }
    let f = faces[drawn[params.item_count - 1u - (slot - small)]];
    let ids = vec3<u32>(f.v0, f.v1, f.v2);
    if !raster_setup(camera, ids, points[f.v0].xyz, points[f.v1].xyz, points[f.v2].xyz) {
        return;
    }
    for (var j = raster_box.z + workgroup_id.z; j <= raster_box.w; j += groups.z) {
        for (var i = raster_box.x; i <= raster_box.y; i++) {
            if raster_candidate(camera, i, j) {
                atomicAdd(&counts[j * camera.width + i], 1u);
            }
        }
    }
}
