//! View-dependent preprocessing, step 1 of 3: flag the exterior faces that face the
//! camera, and count the flags of each block of WORKGROUP_SIZE faces (Ma 1996, §3.3).
//! Steps 2 and 3 (scan_blocks.wgsl, compact.wgsl) turn the flags into the list of
//! visible face ids in ascending order. CPU twin: src/gpu/visible_faces.rs `cpu_flags`.
//!
//! A face faces the camera when, in f32 and mesh-local coordinates,
//!   perspective:  s = dot(n, eye) − d > 0   (the eye is in front of the face's plane),
//!   orthographic: s = −dot(n, forward) > 0,
//! with the tet's outward plane (n, d). No clipping at `near` (rays may start inside).
//! Faces with |s| ≤ EDGE_ON_EPS · scale (src/gpu/visible_faces.rs) are "edge-on": their
//! flag may differ between this shader and its twin.

//!include common.wgsl
//!include workgroup_scan.wgsl

@group(0) @binding(0) var<uniform> camera: Camera;
@group(0) @binding(1) var<uniform> params: BlockParams;
@group(0) @binding(2) var<storage, read> faces: array<ExteriorFace>;
/// Outward planes (normal, offset) of every tet's 4 faces, index tet * 4 + face.
@group(0) @binding(3) var<storage, read> planes: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read_write> flags: array<u32>;
@group(0) @binding(5) var<storage, read_write> block_sums: array<u32>;

/// The signed facing measure s of a plane (see the file's header).
fn facing(plane: vec4<f32>) -> f32 {
    if camera.mode == MODE_ORTHOGRAPHIC {
        return -dot(plane.xyz, camera.forward);
    }
    return dot(plane.xyz, camera.origin) - plane.w;
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn main(
    @builtin(workgroup_id) workgroup_id: vec3<u32>,
    @builtin(local_invocation_index) local: u32,
) {
    let block = block_index(workgroup_id, params.workgroups_x);
    let face = block * WORKGROUP_SIZE + local;
    var flag = 0u;
    if face < params.item_count {
        if facing(planes[faces[face].tet_face]) > 0.0 {
            flag = 1u;
        }
        flags[face] = flag;
    }
    // Every thread reaches the barriers inside the scan (uniform control flow).
    workgroup_inclusive_scan(local, flag);
    let total = workgroup_scan_total();
    if local == 0u && block < params.block_count {
        block_sums[block] = total;
    }
}
