//! Shared definitions of every tetcast compute shader: the workgroup size, the uniform
//! and record structs, and the 2-D dispatch helper.
//!
//! Keep in sync with src/gpu/layout.rs: every struct here has exactly one Rust mirror
//! there, and tests/gpu_shaders.rs compares their sizes and member offsets via naga.
//! Uniforms never leave a `vec3<f32>` with implicit padding: each is followed by a
//! 4-byte scalar that fills its 16-byte slot.

/// Threads per workgroup of the 1-D passes (src/gpu/layout.rs: WORKGROUP_SIZE).
const WORKGROUP_SIZE: u32 = 256u;

/// `Camera.mode` of a perspective camera.
const MODE_PERSPECTIVE: u32 = 0u;
/// `Camera.mode` of an orthographic (parallel) camera.
const MODE_ORTHOGRAPHIC: u32 = 1u;

/// The view, in mesh-local coordinates (world minus the mesh origin), f32.
/// Keep in sync with src/gpu/layout.rs `CameraUniform`.
struct Camera {
    /// Eye position (perspective) or the centre of the view plane (orthographic).
    origin: vec3<f32>,
    /// MODE_PERSPECTIVE or MODE_ORTHOGRAPHIC.
    mode: u32,
    /// Unit view direction, towards the focal point.
    forward: vec3<f32>,
    /// tan(view_angle / 2) (perspective).
    tan_half: f32,
    /// Unit right vector of the image.
    right: vec3<f32>,
    /// Width / height.
    aspect: f32,
    /// Unit up vector of the image (re-orthogonalised).
    up: vec3<f32>,
    /// Half the view height in world units (orthographic).
    parallel_scale: f32,
    /// Near and far plane distances along `forward`; far is f32::MAX for "none".
    near: f32,
    far: f32,
    /// Image size in pixels.
    width: u32,
    height: u32,
    /// |F| / |π| at most over the image (raster_common.wgsl, the candidate margin).
    raster_rho: f32,
    /// A bound on |ray origin| over the image's rays (`plucker_error_bound`).
    origin_bound: f32,
    /// Rays start on a plane near the mesh (src/gpu/layout.rs `CameraUniform::rebased`):
    /// its distance along forward; t runs from it, depths get it back.
    ray_shift: f32,
    _pad0: u32,
    /// A pixel's origin: ray_base + right · x · base_x + up · y · base_y (NDC x, y).
    ray_base: vec3<f32>,
    base_x: f32,
    base_y: f32,
    /// The rows cast, row_begin..row_end (the whole image unless a rank casts some rows
    /// of a part): the raster clips face boxes to them, the march skips other pixels.
    row_begin: u32,
    row_end: u32,
    _pad3: u32,
}

/// A bound on the f32 rounding error of a Plücker side value π = d·((a − o) × (b − a))
/// (march.wgsl `edge_value`) for an edge from a (|a| = na) of length `len` and a ray
/// origin of norm ≤ cam.origin_bound (|d| = 1): ~9u·(|a| + |o|)·len by a forward
/// analysis, times PLUCKER_ERROR_ULPS / 9 (u = 2⁻²⁴). Twin: src/gpu/twin/plucker.rs
/// `side_error_bound`, the same expression.
fn plucker_error_bound(cam: Camera, na: f32, len: f32) -> f32 {
    return PLUCKER_ERROR_ULPS * 5.9604645e-8 * ((na + cam.origin_bound) * len);
}

/// The factor of u in `plucker_error_bound` (src/gpu/twin/plucker.rs `PLUCKER_ERROR_ULPS`).
const PLUCKER_ERROR_ULPS: f32 = 24.0;

/// Sizes of a pass over `item_count` items in blocks of WORKGROUP_SIZE.
/// Keep in sync with src/gpu/layout.rs `BlockParams`.
struct BlockParams {
    item_count: u32,
    /// ceil(item_count / WORKGROUP_SIZE), at least 1.
    block_count: u32,
    /// Workgroups along x of the 2-D dispatch (the grid is x × y ≥ block_count).
    workgroups_x: u32,
    _pad0: u32,
}

/// An exterior face: `tet_face = tet * 4 + local face`, and its three vertex ids,
/// counter-clockwise seen from outside.
/// Keep in sync with src/gpu/layout.rs `ExteriorFaceGpu`.
struct ExteriorFace {
    tet_face: u32,
    v0: u32,
    v1: u32,
    v2: u32,
}

/// The outward plane of a face with vertex ids `ids` at p0, p1, p2, counter-clockwise
/// seen from outside (local coordinates): (unit normal, n · p), the normal 0 for a face
/// of no area. Computed with the vertices in ascending id order and negated when the
/// face runs the other way round, so that the two tets (or parts) of a face get exact
/// negations of one plane, and so the same entry t from either side. Derived from the
/// vertices every pass that needs it loads anyway: no per-tet plane array is kept (it
/// would be the mesh's largest, 64 B per tet). The one face plane of the raster and the
/// visible-face pass; twin: src/gpu/twin/entries.rs `face_plane`, the same operations in
/// the same order.
fn face_plane(ids: vec3<u32>, p0: vec3<f32>, p1: vec3<f32>, p2: vec3<f32>) -> vec4<f32> {
    // Sorting the three by id; each swap flips the orientation.
    var ia = ids.x;
    var ib = ids.y;
    var ic = ids.z;
    var a = p0;
    var b = p1;
    var c = p2;
    var flipped = false;
    if ia > ib {
        let t = ia; ia = ib; ib = t;
        let q = a; a = b; b = q;
        flipped = !flipped;
    }
    if ib > ic {
        let t = ib; ib = ic; ic = t;
        let q = b; b = c; c = q;
        flipped = !flipped;
    }
    if ia > ib {
        let q = a; a = b; b = q;
        flipped = !flipped;
    }
    let e1 = b - a;
    let e2 = c - a;
    let x = vec3<f32>(e1.y * e2.z - e2.y * e1.z, e1.z * e2.x - e2.z * e1.x, e1.x * e2.y - e2.x * e1.y);
    let len = sqrt(x.x * x.x + x.y * x.y + x.z * x.z);
    var n = vec3<f32>(0.0);
    if len > 0.0 {
        n = x / len;
    }
    let plane = vec4<f32>(n, n.x * a.x + n.y * a.y + n.z * a.z);
    return select(plane, -plane, flipped);
}

/// The linear block index of a 2-D dispatch (dispatches are 2-D so that more than
/// 65,535 blocks fit the per-dimension limit).
/// The pixels whose entry lists are on the device at once, [pixel_begin, pixel_end),
/// and the global offset of their first entry: list entries sit at (offset −
/// entry_base) in the entry buffer. One window covers the image unless its lists
/// exceed one storage binding (src/gpu/entries.rs, tiles).
struct EntryWindow {
    pixel_begin: u32,
    pixel_end: u32,
    entry_base: u32,
    _pad: u32,
}

fn block_index(workgroup_id: vec3<u32>, workgroups_x: u32) -> u32 {
    return workgroup_id.y * workgroups_x + workgroup_id.x;
}
