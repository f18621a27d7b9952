//! View-dependent preprocessing, step 1 of 3: flag the exterior faces that face the
//! camera, and count the flags of each block of WORKGROUP_SIZE faces (Ma 1996, §3.3).
//! Steps 2 and 3 (scan_blocks.wgsl, compact.wgsl) turn the flags into the list of
//! visible face ids in ascending order. CPU twin: src/gpu/visible_faces.rs `cpu_flags`.
//!
//! A face faces the camera when, in f32 and mesh-local coordinates,
//!   perspective:  s = dot(n, eye) − d > 0   (the eye is in front of the face's plane),
//!   orthographic: s = −dot(n, forward) > 0,
//! with the tet's outward plane (n, d), and a face is a candidate when
//! s > −(EDGE_ON_EPS · scale + slack): the march's Plücker signs decide which candidates a
//! ray enters, and they may take a face that turns away by up to `slack` (see
//! src/gpu/visible_faces.rs). No clipping at `near` (rays may start inside).
//! Faces with |s| ≤ EDGE_ON_EPS · scale are "edge-on": their facing may differ between
//! this shader and its twin.

//!include common.wgsl
//!include workgroup_scan.wgsl

@group(0) @binding(0) var<uniform> camera: Camera;
@group(0) @binding(1) var<uniform> params: BlockParams;
@group(0) @binding(2) var<storage, read> faces: array<ExteriorFace>;
@group(0) @binding(3) var<storage, read_write> flags: array<u32>;
@group(0) @binding(4) var<storage, read_write> block_sums: array<u32>;
/// x, y, z relative to the mesh origin; w the field.
@group(0) @binding(5) var<storage, read> points: array<vec4<f32>>;

/// Relative width of the edge-on band (src/gpu/visible_faces.rs EDGE_ON_EPS).
const EDGE_ON_EPS: f32 = 1e-5;

fn norm3(p: vec3<f32>) -> f32 {
    return sqrt(p.x * p.x + p.y * p.y + p.z * p.z);
}

/// How far the facing may be below zero while the march can still enter the face (twin:
/// `facing_slack`, the same expression).
fn facing_slack(p0: vec3<f32>, p1: vec3<f32>, p2: vec3<f32>) -> f32 {
    let n0 = norm3(p0);
    let n1 = norm3(p1);
    let n2 = norm3(p2);
    let err = plucker_error_bound(camera, max(n0, n1), norm3(p1 - p0))
        + plucker_error_bound(camera, max(n1, n2), norm3(p2 - p1))
        + plucker_error_bound(camera, max(n2, n0), norm3(p0 - p2));
    let e1 = p1 - p0;
    let e2 = p2 - p0;
    // glam's cross, term by term.
    let c = vec3<f32>(e1.y * e2.z - e2.y * e1.z, e1.z * e2.x - e2.z * e1.x, e1.x * e2.y - e2.x * e1.y);
    let two_area = norm3(c);
    var reach = 1.0;
    if camera.mode != MODE_ORTHOGRAPHIC {
        reach = camera.ray_shift + camera.origin_bound + max(max(n0, n1), n2);
    }
    if two_area > 0.0 {
        return err / two_area * reach;
    }
    return 3.4028235e38;
}

/// The magnitude the facing is relative to (twin: `facing_scale`).
fn facing_scale(plane: vec4<f32>) -> f32 {
    if camera.mode == MODE_ORTHOGRAPHIC {
        return 1.0;
    }
    return norm3(camera.ray_base) + camera.ray_shift + abs(plane.w);
}

/// The signed facing measure s of a plane (see the file's header).
fn facing(plane: vec4<f32>) -> f32 {
    if camera.mode == MODE_ORTHOGRAPHIC {
        return -dot(plane.xyz, camera.forward);
    }
    // The eye as the rebased plane's centre minus the shift (twin: `facing`).
    let n = plane.xyz;
    let b = camera.ray_base;
    let f = camera.forward;
    return (n.x * b.x + n.y * b.y + n.z * b.z - plane.w) - camera.ray_shift * (n.x * f.x + n.y * f.y + n.z * f.z);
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
        let f = faces[face];
        let p0 = points[f.v0].xyz;
        let p1 = points[f.v1].xyz;
        let p2 = points[f.v2].xyz;
        let plane = face_plane(vec3<u32>(f.v0, f.v1, f.v2), p0, p1, p2);
        let slack = facing_slack(p0, p1, p2);
        if facing(plane) > -(EDGE_ON_EPS * facing_scale(plane) + slack) {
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
