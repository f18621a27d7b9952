//! Entry lists, pass 0: each visible face is set up once (`raster_setup`) and sorted
//! into the faces the later passes draw, with no readback:
//! - a face whose pixel box fits one band of `raster_band_rows` rows (at preview sizes
//!   every face, at 512² all but the tallest) is counted here, whole, by this one
//!   invocation (the loop limit in raster_common.wgsl holds: a band is within the
//!   budget). Only if it covers a candidate pixel centre does it go on the drawn list,
//!   from the front, for the fill;
//! - a taller face goes on the list from the back, for raster_count.wgsl and the fill,
//!   which draw it by one invocation per band of rows, and raises the band count (an
//!   atomicMax).
//! Before, count and fill each set up every visible face again: with skipping most of
//! them (faces between active and inactive tets) cover no pixel centre of a small image.
//! Dispatched indirect over the visible faces only (skip_dispatch.wgsl on the
//! selection's total): with skipping the exterior face slots are every face of the mesh,
//! and a dispatch over all of them cost more than the faces drawn at a preview's size.
//! The order of the list depends on the atomics; the fill's sort (by t, ties by face)
//! makes the lists independent of it. raster_dispatch.wgsl then sizes the grid of count
//! and fill from the list. CPU twin: src/gpu/twin/entries.rs `rasterize` (the same
//! coverage and counts; the lists are bookkeeping).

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
@group(0) @binding(6) var<storage, read_write> counts: array<atomic<u32>>;
/// Out: exterior face ids, one-band faces from the front, taller ones from the back
/// (`params.item_count` slots: at most every exterior face is visible).
@group(0) @binding(7) var<storage, read_write> drawn: array<u32>;
/// Out, zeroed before: [one-band faces drawn, taller faces, the most bands of any].
@group(0) @binding(8) var<storage, read_write> drawn_status: array<atomic<u32>, 3>;

@compute @workgroup_size(WORKGROUP_SIZE)
fn main(
    @builtin(workgroup_id) workgroup_id: vec3<u32>,
    @builtin(num_workgroups) groups: vec3<u32>,
    @builtin(local_invocation_index) local: u32,
) {
    let slot = block_index(workgroup_id, groups.x) * WORKGROUP_SIZE + local;
    let visible = min(visible_total[0], params.item_count);
    if slot >= visible {
        return;
    }
    let face = visible_ids[slot];
    let f = faces[face];
    let ids = vec3<u32>(f.v0, f.v1, f.v2);
    if !raster_setup(camera, ids, points[f.v0].xyz, points[f.v1].xyz, points[f.v2].xyz) {
        return;
    }
    let band = raster_band_rows(camera);
    let bands = (raster_box.w - raster_box.z + band) / band;
    if bands > 1u {
        let k = atomicAdd(&drawn_status[1], 1u);
        drawn[params.item_count - 1u - k] = face;
        // Most faces need fewer: skip the atomic once the count already has enough.
        if bands > atomicLoad(&drawn_status[2]) {
            atomicMax(&drawn_status[2], bands);
        }
        return;
    }
    var covered = false;
    for (var j = raster_box.z; j <= raster_box.w; j++) {
        for (var i = raster_box.x; i <= raster_box.y; i++) {
            if raster_candidate(camera, i, j) {
                atomicAdd(&counts[j * camera.width + i], 1u);
                covered = true;
            }
        }
    }
    if covered {
        drawn[atomicAdd(&drawn_status[0], 1u)] = face;
    }
}
