//! Entry lists, pass 2: each face of the drawn list (raster_grid.wgsl) is drawn again
//! with the same edge functions — a one-band face whole by the invocation of grid layer
//! z = 0, a taller one in the bands of raster_count.wgsl — and writes (face, t) into
//! every covered pixel's slot range through the pixel's atomic cursor (set to its
//! offset by entry_offsets.wgsl); t is recomputed from the pixel's ray and the face's
//! plane (common.wgsl `face_plane`). The order within a list is then fixed by entries_sort.wgsl. CPU twin:
//! src/gpu/twin/entries.rs `rasterize`, pass 2.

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
@group(0) @binding(6) var<storage, read_write> cursors: array<atomic<u32>>;
@group(0) @binding(7) var<storage, read_write> entries: array<PixelEntry>;
/// Only this window's pixels are filled (the entry buffer holds its lists).
@group(0) @binding(8) var<uniform> window: EntryWindow;

@compute @workgroup_size(WORKGROUP_SIZE)
fn main(
    @builtin(workgroup_id) workgroup_id: vec3<u32>,
    @builtin(num_workgroups) groups: vec3<u32>,
    @builtin(local_invocation_index) local: u32,
) {
    let slot = block_index(workgroup_id, groups.x) * WORKGROUP_SIZE + local;
    let small = drawn_status[0];
    if slot >= small + drawn_status[1] || (slot < small && workgroup_id.z != 0u) {
        return;
    }
    // A one-band face: every row of its box here; a taller one: this layer's band.
    var face: u32;
    let first_row = workgroup_id.z;
    var row_step = groups.z;
    if slot < small {
        face = drawn[slot];
        row_step = 1u;
    } else {
        face = drawn[params.item_count - 1u - (slot - small)];
    }
    let f = faces[face];
    let ids = vec3<u32>(f.v0, f.v1, f.v2);
    let p0 = points[f.v0].xyz;
    let p1 = points[f.v1].xyz;
    let p2 = points[f.v2].xyz;
    if !raster_setup(camera, ids, p0, p1, p2) {
        return;
    }
    let plane = face_plane(ids, p0, p1, p2);
    let capacity = arrayLength(&entries);
    // The rows of this invocation, as raster_grid.wgsl or raster_count.wgsl counted them.
    for (var j = raster_box.z + first_row; j <= raster_box.w; j += row_step) {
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
