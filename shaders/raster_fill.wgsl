//! Entry lists, pass 2: each visible face is drawn again exactly as in raster_count.wgsl
//! (the same grid, the same bands of rows) and writes (face, t) into every covered
//! pixel's slot range through the pixel's atomic cursor (set to its offset by
//! entry_offsets.wgsl); t is recomputed from the pixel's ray and the face's plane. The
//! order within a list is then fixed by entries_sort.wgsl. CPU twin:
//! src/gpu/twin/entries.rs `rasterize`, pass 2.

//!include common.wgsl
//!include raster_common.wgsl

@group(0) @binding(0) var<uniform> camera: Camera;
@group(0) @binding(1) var<uniform> params: BlockParams;
@group(0) @binding(2) var<storage, read> visible_total: array<u32>;
@group(0) @binding(3) var<storage, read> visible_ids: array<u32>;
@group(0) @binding(4) var<storage, read> faces: array<ExteriorFace>;
@group(0) @binding(5) var<storage, read> points: array<vec4<f32>>;
@group(0) @binding(6) var<storage, read> planes: array<vec4<f32>>;
@group(0) @binding(7) var<storage, read_write> cursors: array<atomic<u32>>;
@group(0) @binding(8) var<storage, read_write> entries: array<PixelEntry>;
/// Only this window's pixels are filled (the entry buffer holds its lists).
@group(0) @binding(9) var<uniform> window: EntryWindow;

@compute @workgroup_size(WORKGROUP_SIZE)
fn main(
    @builtin(workgroup_id) workgroup_id: vec3<u32>,
    @builtin(num_workgroups) groups: vec3<u32>,
    @builtin(local_invocation_index) local: u32,
) {
    let slot = block_index(workgroup_id, groups.x) * WORKGROUP_SIZE + local;
    if slot >= visible_total[0] || slot >= params.item_count {
        return;
    }
    let face = visible_ids[slot];
    let f = faces[face];
    let ids = vec3<u32>(f.v0, f.v1, f.v2);
    if !raster_setup(camera, ids, points[f.v0].xyz, points[f.v1].xyz, points[f.v2].xyz) {
        return;
    }
    let plane = planes[f.tet_face];
    let capacity = arrayLength(&entries);
    // The rows of this invocation's band, as in raster_count.wgsl.
    for (var j = raster_box.z + workgroup_id.z; j <= raster_box.w; j += groups.z) {
        for (var i = raster_box.x; i <= raster_box.y; i++) {
            let pixel = j * camera.width + i;
            if raster_candidate(camera, i, j) && pixel >= window.pixel_begin && pixel < window.pixel_end {
                let at = atomicAdd(&cursors[pixel], 1u) - window.entry_base;
                // The host sized the buffer from the counts; the guard only keeps a
                // mismatch from writing out of bounds.
                if at < capacity {
                    entries[at] = PixelEntry(face, raster_entry_t(camera, plane, i, j));
                }
            }
        }
    }
}
