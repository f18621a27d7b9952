//! Entry lists, pass 0: the indirect dispatch grid of raster_count.wgsl and
//! raster_fill.wgsl for this frame, on the GPU (no readback): x × y workgroups over the
//! visible faces, and z = the most row bands any visible face needs, ⌈rows of its pixel
//! box / `raster_band_rows`⌉, at least 1 (an atomicMax). So every count or fill invocation
//! draws at most `raster_band_rows` rows (the loop limit in raster_common.wgsl); with
//! only small faces z = 1 and each face is drawn by one invocation, as in a plain
//! dispatch. One invocation per visible face; the boxes are `raster_setup`'s, exactly as
//! count and fill compute them.

//!include common.wgsl
//!include raster_common.wgsl

@group(0) @binding(0) var<uniform> camera: Camera;
/// Blocks over the exterior faces (the most that can be visible).
@group(0) @binding(1) var<uniform> params: BlockParams;
/// [0]: how many faces are visible (visible-face pass).
@group(0) @binding(2) var<storage, read> visible_total: array<u32>;
@group(0) @binding(3) var<storage, read> visible_ids: array<u32>;
@group(0) @binding(4) var<storage, read> faces: array<ExteriorFace>;
@group(0) @binding(5) var<storage, read> points: array<vec4<f32>>;
/// Out: the workgroups (x, y, z) of `dispatch_workgroups_indirect`; zeroed before, so
/// with no visible face the grid is empty.
@group(0) @binding(6) var<storage, read_write> grid: array<atomic<u32>, 3>;

@compute @workgroup_size(WORKGROUP_SIZE)
fn main(
    @builtin(workgroup_id) workgroup_id: vec3<u32>,
    @builtin(local_invocation_index) local: u32,
) {
    let slot = block_index(workgroup_id, params.workgroups_x) * WORKGROUP_SIZE + local;
    let visible = min(visible_total[0], params.item_count);
    if slot >= visible {
        return;
    }
    if slot == 0u {
        // The visible faces' blocks on at most `workgroups_x` columns: within the
        // dispatch limit, as the grid over all exterior faces is.
        let blocks = (visible + WORKGROUP_SIZE - 1u) / WORKGROUP_SIZE;
        let x = min(blocks, params.workgroups_x);
        atomicStore(&grid[0], x);
        atomicStore(&grid[1], (blocks + x - 1u) / x);
        atomicMax(&grid[2], 1u);
    }
    let f = faces[visible_ids[slot]];
    let ids = vec3<u32>(f.v0, f.v1, f.v2);
    if !raster_setup(camera, ids, points[f.v0].xyz, points[f.v1].xyz, points[f.v2].xyz) {
        return;
    }
    let band = raster_band_rows(camera);
    let bands = (raster_box.w - raster_box.z + band) / band;
    // Most faces need one band: skip the atomic once the grid already has enough.
    if bands > atomicLoad(&grid[2]) {
        atomicMax(&grid[2], bands);
    }
}
