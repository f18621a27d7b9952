//! Experimental, not used by the renderer: pass 1 of the entry lists (the per-pixel
//! counts of raster_count.wgsl) on the hardware rasterizer instead of in compute, to
//! measure the two against each other (src/gpu/raster_hw.rs, benches/raster_compare.rs).
//!
//! `vs_main` pulls the visible faces' corners from the same storage buffers the compute
//! raster reads — visible slot k = instance_index + vertex_index / 3, corner =
//! vertex_index % 3 — so one shader serves both draws of src/gpu/raster_hw.rs: instanced
//! (3 vertices × visible-count instances, from the GPU's count via draw_indirect) and
//! flat (3 × exterior-face-count vertices, slots past the visible count degenerate, the
//! way the compute raster's grid covers every exterior face). It projects with
//! raster_common.wgsl's `raster_project` and maps the homogeneous pixel coordinates
//! (X, Y, W) to clip space (2X/width − W, W − 2Y/height, W/2, W), so the hardware's
//! pixel is the compute raster's X/W, Y/W and clipping keeps W ≥ 0 (in front of the eye).
//! `fs_main` counts each covered pixel centre with one atomicAdd (fragment-stage storage
//! writes); its colour output only satisfies the pass's dummy attachment (writes masked
//! off). Coverage follows the hardware's own snapping and top-left rule, not the compute
//! raster's edge functions, so pixels whose centre lies on or very near an edge may differ.

//!include common.wgsl
//!include raster_common.wgsl

@group(0) @binding(0) var<uniform> camera: Camera;
/// [0]: how many faces are visible (visible-face pass).
@group(0) @binding(1) var<storage, read> visible_total: array<u32>;
@group(0) @binding(2) var<storage, read> visible_ids: array<u32>;
@group(0) @binding(3) var<storage, read> faces: array<ExteriorFace>;
@group(0) @binding(4) var<storage, read> points: array<vec4<f32>>;
@group(0) @binding(5) var<storage, read_write> counts: array<atomic<u32>>;

@vertex
fn vs_main(
    @builtin(vertex_index) vertex_index: u32,
    @builtin(instance_index) instance_index: u32,
) -> @builtin(position) vec4<f32> {
    let slot = instance_index + vertex_index / 3u;
    if slot >= visible_total[0] {
        // Outside the clip volume at every corner: the triangle is dropped.
        return vec4<f32>(2.0, 2.0, 2.0, 1.0);
    }
    let f = faces[visible_ids[slot]];
    var v = f.v0;
    switch vertex_index % 3u {
        case 1u: {
            v = f.v1;
        }
        case 2u: {
            v = f.v2;
        }
        default: {}
    }
    let h = raster_project(camera, points[v].xyz);
    let x = 2.0 * h.x / f32(camera.width) - h.z;
    let y = h.z - 2.0 * h.y / f32(camera.height);
    return vec4<f32>(x, y, 0.5 * h.z, h.z);
}

@fragment
fn fs_main(@builtin(position) position: vec4<f32>) -> @location(0) vec4<f32> {
    // position.xy is the pixel centre (i + 0.5, j + 0.5).
    let i = u32(position.x);
    let j = u32(position.y);
    if i < camera.width && j < camera.height {
        atomicAdd(&counts[j * camera.width + i], 1u);
    }
    return vec4<f32>(0.0);
}
