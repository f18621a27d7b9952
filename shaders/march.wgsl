//! The cell-to-cell march, one invocation per pixel: from the eye's tet (when a
//! perspective eye is in the mesh) and then each entry of the pixel's list front to back,
//! tet to tet through the neighbour array until the ray leaves the mesh, integrating only
//! over [t_near, t_far] and never a stretch twice, composited front to back with early
//! termination and a step cap. A line-by-line port of src/gpu/twin/march.rs (exit faces
//! by Plücker edge sides, src/gpu/twin/plucker.rs) and integrate.rs; read those for why.
//! Sums are written out (no dot()/cross()/normalize()) in the twin's order.

//!include common.wgsl
//!include march_common.wgsl
//!include tf_exact.wgsl
//!include march_sampled.wgsl

@group(0) @binding(0) var<uniform> camera: Camera;
@group(0) @binding(1) var<uniform> params: MarchParams;
/// x, y, z relative to the mesh origin; w the field (src/gpu/mesh_buffers.rs).
@group(0) @binding(2) var<storage, read> points: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> tets: array<vec4<u32>>;
@group(0) @binding(4) var<storage, read> neighbors: array<vec4<u32>>;
@group(0) @binding(5) var<storage, read> faces: array<ExteriorFace>;
/// The TF table: (r, g, b, τ) at breakpoint k in [k], breakpoint k's s in [tf_count + k].x.
@group(0) @binding(6) var<storage, read> tf: array<vec4<f32>>;
/// Per pixel p, its entries are entries[offsets[p] .. offsets[p + 1]] (W·H + 1 values).
@group(0) @binding(7) var<storage, read> offsets: array<u32>;
/// (exterior face id, bitcast t), sorted by t per pixel.
@group(0) @binding(8) var<storage, read> entries: array<vec2<u32>>;
@group(0) @binding(9) var<storage, read_write> out_rgba: array<vec4<f32>>;
/// t of the first point integrated, MARCH_F32_MAX for none.
@group(0) @binding(10) var<storage, read_write> out_depth: array<f32>;
/// tet steps, step-cap hits, fallback steps, starts, rays with a start.
@group(0) @binding(11) var<storage, read_write> counters: array<atomic<u32>, MARCH_COUNTER_WORDS>;
/// Only this window's pixels are marched; their lists sit at offset − entry_base.
@group(0) @binding(12) var<uniform> window: EntryWindow;
/// Segment mode: one segment per start, two vec4 per slot — (r, g, b, alpha)
/// premultiplied, and (t_in, t_out, optical depth, 1 if anything was integrated).
/// Entry e's slot is e − entry_base, the eye start's params.segment_eye_base + p −
/// pixel_begin; slots of entries not marched keep the cleared zeros (not live).
/// A 32-byte dummy when not in segment mode.
@group(0) @binding(13) var<storage, read_write> out_segments: array<vec4<f32>>;
/// Texture copies of `points`, `tets` and `neighbors`, element i at texel
/// (i mod 2^MESH_TEXTURE_SHIFT, i >> MESH_TEXTURE_SHIFT) (src/gpu/mesh_textures.rs): the
/// tet steps read these when MARCH_TEXTURE_FETCH, 1 × 1 placeholders otherwise.
@group(0) @binding(14) var points_texture: texture_2d<f32>;
@group(0) @binding(15) var tets_texture: texture_2d<u32>;
@group(0) @binding(16) var neighbors_texture: texture_2d<u32>;
/// MARCH_PREINTEGRATED's table (preintegrate.wgsl builds it); a 1 × 1 × 1 placeholder
/// for the other integrators.
@group(0) @binding(17) var preint_table: texture_3d<f32>;
/// The sampling integrators' TF lookup table (src/gpu/march.rs GpuTf): its entries, then
/// Adaptive's variation W in .x of as many more, texel k at (k % 4096, k / 4096). A texel
/// fetch, because llvmpipe turns a storage-buffer load with per-lane indices into a loop
/// over the lanes (src/gpu/mesh_textures.rs).
@group(0) @binding(18) var tf_lut_texture: texture_2d<f32>;
/// MARCH_PIXELS_LISTED: the pixels to march, [2 ..] (refine_decide.wgsl appends them;
/// [0] their count, [1] the pixels interpolated). A 16-byte placeholder otherwise.
@group(0) @binding(19) var<storage, read> refine_pixels: array<u32>;

/// Whether this pipeline writes segments (src/gpu/march.rs rewrites this line): each
/// start composites from zero into its own segment, termination is per segment, and
/// nothing is merged across starts — a part cannot know what another part puts between
/// them (src/composite/mod.rs merges them, sorted by depth).
const MARCH_SEGMENTS: bool = false;

/// The integrator this pipeline is built for: MARCH_EXACT, MARCH_FIXED, MARCH_ADAPTIVE
/// or MARCH_PREINTEGRATED, or MARCH_ANY_INTEGRATOR for `params.integrator`'s. src/gpu/march.rs
/// rewrites this line per pipeline, so that only one integrator's code is compiled in
/// (llvmpipe runs both sides of a branch, uniform or not).
const MARCH_PIPELINE_INTEGRATOR: u32 = 15u;
const MARCH_ANY_INTEGRATOR: u32 = 15u;

/// Whether the mesh is read by texel fetches (src/gpu/march.rs rewrites this line per
/// pipeline; the branch not taken is compiled out): llvmpipe turns a storage-buffer
/// load with per-lane indices into a loop over the lanes (src/gpu/mesh_textures.rs).
const MARCH_TEXTURE_FETCH: bool = false;
/// log2 of src/gpu/mesh_textures.rs MESH_TEXTURE_WIDTH.
const MESH_TEXTURE_SHIFT: u32 = 12u;

fn mesh_texel(i: u32) -> vec2<u32> {
    return vec2<u32>(i & ((1u << MESH_TEXTURE_SHIFT) - 1u), i >> MESH_TEXTURE_SHIFT);
}

/// Point i: position relative to the mesh origin, field in w.
fn mesh_point(i: u32) -> vec4<f32> {
    if MARCH_TEXTURE_FETCH {
        return textureLoad(points_texture, mesh_texel(i), 0);
    }
    return points[i];
}

/// Tet i's vertex ids.
fn mesh_tet(i: u32) -> vec4<u32> {
    if MARCH_TEXTURE_FETCH {
        return textureLoad(tets_texture, mesh_texel(i), 0);
    }
    return tets[i];
}

/// Tet i's neighbours across its four faces (MARCH_NO_TET for none).
fn mesh_neighbors(i: u32) -> vec4<u32> {
    if MARCH_TEXTURE_FETCH {
        return textureLoad(neighbors_texture, mesh_texel(i), 0);
    }
    return neighbors[i];
}

const NO_LOCAL_FACE: u32 = 4u;
/// topology FACE_VERTICES, entry (f, k) in bits 2(3f + k) .. 2(3f + k) + 2.
const FACE_VERTICES_PACKED: u32 = 0x634b39u;

fn dot3(a: vec3<f32>, b: vec3<f32>) -> f32 {
    return a.x * b.x + a.y * b.y + a.z * b.z;
}

fn cross3(a: vec3<f32>, b: vec3<f32>) -> vec3<f32> {
    return vec3<f32>(a.y * b.z - b.y * a.z, a.z * b.x - b.z * a.x, a.x * b.y - b.x * a.y);
}

// ---- the ray and its decision line (twin/mod.rs pixel_ray, plucker.rs) ----
// No function-local arrays indexed at run time below: llvmpipe lowers those to scratch
// memory; fields and switches keep everything in registers, with the same arithmetic.

struct Ray {
    origin: vec3<f32>,
    dir: vec3<f32>,
    t_near: f32,
    t_far: f32,
    /// t from the eye (or view plane) to the origin: added back to the depth.
    t_offset: f32,
    /// (w, v) of the four tie-break orders, in order.
    tie_w0: vec3<f32>,
    tie_v0: vec3<f32>,
    tie_w1: vec3<f32>,
    tie_v1: vec3<f32>,
    tie_w2: vec3<f32>,
    tie_v2: vec3<f32>,
    tie_w3: vec3<f32>,
    tie_v3: vec3<f32>,
}

fn pixel_ray(i: u32, j: u32) -> Ray {
    let x = 2.0 * (f32(i) + 0.5) / f32(camera.width) - 1.0;
    let y = 1.0 - 2.0 * (f32(j) + 0.5) / f32(camera.height);
    let f = camera.forward;
    let r = camera.right;
    let u = camera.up;
    var ray: Ray;
    let zero = vec3<f32>(0.0);
    // The origin on the rebased plane (src/gpu/layout.rs CameraUniform::rebased).
    let o = camera.ray_base + r * (x * camera.base_x) + u * (y * camera.base_y);
    let shift = camera.ray_shift;
    if camera.mode == MODE_ORTHOGRAPHIC {
        ray.origin = o;
        ray.dir = f;
        ray.t_near = camera.near - shift;
        ray.t_far = camera.far - shift;
        ray.t_offset = shift;
        ray.tie_w0 = zero;
        ray.tie_w1 = zero;
        ray.tie_w2 = u;
        ray.tie_w3 = zero;
        ray.tie_v0 = cross3(r, f);
        ray.tie_v1 = -cross3(u, f);
        ray.tie_v2 = cross3(o, u);
        ray.tie_v3 = cross3(r, u);
    } else {
        let tan = camera.tan_half;
        let d0 = f + r * (x * tan * camera.aspect) + u * (y * tan);
        let d = d0 * (1.0 / sqrt(dot3(d0, d0)));
        let cos = dot3(d, f);
        ray.origin = o;
        ray.dir = d;
        ray.t_near = (camera.near - shift) / cos;
        ray.t_far = (camera.far - shift) / cos;
        ray.t_offset = shift / cos;
        ray.tie_w0 = r;
        ray.tie_w1 = -u;
        ray.tie_w2 = zero;
        ray.tie_w3 = zero;
        ray.tie_v0 = cross3(o, r);
        ray.tie_v1 = -cross3(o, u);
        ray.tie_v2 = cross3(u, d);
        ray.tie_v3 = cross3(u, r);
    }
    return ray;
}

/// The side value of the ray against the edge a → b (a the smaller id); its sign
/// decides unless 0, then edge_tie does.
fn edge_value(ray: ptr<function, Ray>, a: vec3<f32>, b: vec3<f32>) -> f32 {
    // d · ((a − o) × (b − a)): rounding relative to |a − o| |b − a| (plucker.rs).
    return dot3((*ray).dir, cross3(a - (*ray).origin, b - a));
}

/// The decided sign of an edge a → b (a the smaller id) whose side value is 0.
fn edge_tie(ray: ptr<function, Ray>, a: vec3<f32>, b: vec3<f32>) -> bool {
    let ab = cross3(a, b);
    let e = b - a;
    let t0 = dot3((*ray).tie_w0, ab) + dot3((*ray).tie_v0, e);
    if t0 != 0.0 {
        return t0 > 0.0;
    }
    let t1 = dot3((*ray).tie_w1, ab) + dot3((*ray).tie_v1, e);
    if t1 != 0.0 {
        return t1 > 0.0;
    }
    let t2 = dot3((*ray).tie_w2, ab) + dot3((*ray).tie_v2, e);
    if t2 != 0.0 {
        return t2 > 0.0;
    }
    let t3 = dot3((*ray).tie_w3, ab) + dot3((*ray).tie_v3, e);
    if t3 != 0.0 {
        return t3 > 0.0;
    }
    return true;
}

// ---- one tet as the march sees it (march.rs TetView) ----

struct TetView {
    ids: vec4<u32>,
    p0: vec3<f32>,
    p1: vec3<f32>,
    p2: vec3<f32>,
    p3: vec3<f32>,
    /// The field at the four vertices.
    field: vec4<f32>,
    /// Side values of the six edges in EDGES order, canonical direction i < j (local):
    /// (0,1) (0,2) (0,3) in xyz of `va`, (1,2) (1,3) (2,3) in xyz of `vb`.
    va: vec3<f32>,
    vb: vec3<f32>,
    /// Bit k: edge k (i → j, local i < j) has the line on its positive side.
    positive: u32,
    /// Bit k: edge k's side value is 0 and `positive` has yet to take resolve_ties'.
    zeros: u32,
}

/// The side value of local edge i → j (i < j, global ids ia, ib): evaluated along the
/// smaller id first as the twin does, then turned to i → j.
/// Whether positive in `pos` as the value's sign says (the tie-break orders aside).
fn directed_value(
    ray: ptr<function, Ray>,
    ia: u32,
    ib: u32,
    pa: vec3<f32>,
    pb: vec3<f32>,
    pos: ptr<function, bool>,
) -> f32 {
    let forward = ia < ib;
    let v = edge_value(ray, select(pb, pa, forward), select(pa, pb, forward));
    *pos = select(!(v > 0.0), v > 0.0, forward);
    return select(-v, v, forward);
}

fn select_point(view: ptr<function, TetView>, i: u32) -> vec3<f32> {
    return select(select(select((*view).p0, (*view).p1, i == 1u), (*view).p2, i == 2u), (*view).p3, i == 3u);
}

/// The tet as the march sees it, the tie-break orders applied.
fn tet_view(ray: ptr<function, Ray>, tet: u32) -> TetView {
    var view = tet_view_signs(ray, tet);
    resolve_ties(ray, &view);
    return view;
}

/// The tet with each edge's sign as its value says; `zeros` marks the edges whose value
/// is 0 (rare), which resolve_ties decides.
fn tet_view_signs(ray: ptr<function, Ray>, tet: u32) -> TetView {
    let ids = mesh_tet(tet);
    return tet_view_signs_at(ray, ids, mesh_point(ids.x), mesh_point(ids.y), mesh_point(ids.z), mesh_point(ids.w));
}

/// tet_view_signs from the tet's vertex ids and points (position, field in w).
fn tet_view_signs_at(
    ray: ptr<function, Ray>,
    ids: vec4<u32>,
    v0: vec4<f32>,
    v1: vec4<f32>,
    v2: vec4<f32>,
    v3: vec4<f32>,
) -> TetView {
    var view: TetView;
    view.ids = ids;
    view.field = vec4<f32>(v0.w, v1.w, v2.w, v3.w);
    let p0 = v0.xyz;
    let p1 = v1.xyz;
    let p2 = v2.xyz;
    let p3 = v3.xyz;
    view.p0 = p0;
    view.p1 = p1;
    view.p2 = p2;
    view.p3 = p3;
    // EDGES of march.rs: local pairs (0,1) (0,2) (0,3) (1,2) (1,3) (2,3).
    var q0: bool;
    var q1: bool;
    var q2: bool;
    var q3: bool;
    var q4: bool;
    var q5: bool;
    let va = vec3<f32>(
        directed_value(ray, ids.x, ids.y, p0, p1, &q0),
        directed_value(ray, ids.x, ids.z, p0, p2, &q1),
        directed_value(ray, ids.x, ids.w, p0, p3, &q2),
    );
    let vb = vec3<f32>(
        directed_value(ray, ids.y, ids.z, p1, p2, &q3),
        directed_value(ray, ids.y, ids.w, p1, p3, &q4),
        directed_value(ray, ids.z, ids.w, p2, p3, &q5),
    );
    view.va = va;
    view.vb = vb;
    var positive = select(0u, 1u, q0) | select(0u, 2u, q1) | select(0u, 4u, q2)
        | select(0u, 8u, q3) | select(0u, 16u, q4) | select(0u, 32u, q5);
    let za = va == vec3<f32>(0.0);
    let zb = vb == vec3<f32>(0.0);
    view.zeros = select(0u, 1u, za.x) | select(0u, 2u, za.y) | select(0u, 4u, za.z)
        | select(0u, 8u, zb.x) | select(0u, 16u, zb.y) | select(0u, 32u, zb.z);
    view.positive = positive;
    return view;
}

/// Edges of value 0: the tie-break orders decide, one edge per trip.
fn resolve_ties(ray: ptr<function, Ray>, view: ptr<function, TetView>) {
    var zeros = (*view).zeros;
    var positive = (*view).positive;
    let ids = (*view).ids;
    while zeros != 0u {
        let k = firstTrailingBit(zeros);
        zeros &= zeros - 1u;
        let i = select(select(0u, 1u, k >= 3u), 2u, k == 5u);
        let j = select(select(select(1u, 2u, k == 1u || k == 3u), 3u, k == 2u || k == 4u), 3u, k == 5u);
        let ia = ids[i];
        let ib = ids[j];
        let a = select_point(view, i);
        let b = select_point(view, j);
        let forward = ia < ib;
        let p = edge_tie(ray, select(b, a, forward), select(a, b, forward));
        positive = (positive & ~(1u << k)) | select(0u, 1u << k, select(!p, p, forward));
    }
    (*view).positive = positive;
    (*view).zeros = 0u;
}

/// topology FACE_VERTICES: local vertices of local face f, outward.
fn face_vertex(f: u32, k: u32) -> u32 {
    // (1,2,3) (0,3,2) (0,1,3) (0,2,1), two bits each.
    return (FACE_VERTICES_PACKED >> (2u * (f * 3u + k))) & 3u;
}

/// The sides of face f's edges v0→v1, v1→v2, v2→v0 (FACE_VERTICES[f] order; an edge
/// against EDGES order is negated): (1,2,3) 1→2, 2→3, 3→1; (0,3,2) 0→3, 3→2, 2→0;
/// (0,1,3) 0→1, 1→3, 3→0; (0,2,1) 0→2, 2→1, 1→0. Selects, not a switch: llvmpipe would
/// run every case.
fn face_sides(view: ptr<function, TetView>, f: u32) -> vec3<f32> {
    let va = (*view).va;
    let vb = (*view).vb;
    let s0 = vec3<f32>(vb.x, vb.z, -vb.y);
    let s1 = vec3<f32>(va.z, -vb.z, -va.y);
    let s2 = vec3<f32>(va.x, vb.y, -va.z);
    let s3 = vec3<f32>(va.y, -vb.x, -va.x);
    return select(select(select(s3, s2, f == 2u), s1, f == 1u), s0, f == 0u);
}

/// Whether all three edges of face f have the line on their positive side, from the
/// sign bits: the bits the face runs along EDGES order set, the others clear.
fn face_all_positive(positive: u32, f: u32) -> bool {
    // Per face: (bits that must be set) | (bits that must be clear) << 8.
    let masks = vec4<u32>(0x1028u, 0x2204u, 0x0411u, 0x0902u);
    let m = select(select(select(masks.w, masks.z, f == 2u), masks.y, f == 1u), masks.x, f == 0u);
    let must_set = m & 0xffu;
    let must_clear = m >> 8u;
    return (positive & must_set) == must_set && (positive & must_clear) == 0u;
}

/// Whether the line enters through face f: its three edges, in the face's outward order,
/// all have the line on their negative side (twin: `enters_through`). The one decision
/// of which entries start a stretch: the raster only proposes candidates.
fn face_all_negative(positive: u32, f: u32) -> bool {
    let masks = vec4<u32>(0x1028u, 0x2204u, 0x0411u, 0x0902u);
    let m = select(select(select(masks.w, masks.z, f == 2u), masks.y, f == 1u), masks.x, f == 0u);
    let must_clear = m & 0xffu;
    let must_set = m >> 8u;
    return (positive & must_set) == must_set && (positive & must_clear) == 0u;
}

/// One face of exit_face, taken in the order 3, 2, 1, 0 so that the first in order
/// wins: `found` the all-positive one, `best` the largest smallest side.
fn exit_consider(
    f: u32,
    entry: u32,
    positive: u32,
    worst: f32,
    found: ptr<function, u32>,
    best: ptr<function, u32>,
    best_worst: ptr<function, f32>,
) {
    let candidate = f != entry;
    *found = select(*found, f, candidate && face_all_positive(positive, f));
    let better = candidate && (worst >= *best_worst || *best == NO_LOCAL_FACE);
    *best = select(*best, f, better);
    *best_worst = select(*best_worst, worst, better);
}

/// The exit face (never `entry`): the first all-positive face in order, else (the
/// `fallback`) the one whose smallest side is largest, ties to the first. Written out
/// face by face (no loop: llvmpipe counts every loop trip against its limit).
fn exit_face(view: ptr<function, TetView>, entry: u32, fallback: ptr<function, bool>) -> u32 {
    let p = (*view).positive;
    let va = (*view).va;
    let vb = (*view).vb;
    var best = NO_LOCAL_FACE;
    var best_worst = -MARCH_F32_MAX;
    var found = NO_LOCAL_FACE;
    exit_consider(3u, entry, p, min(min(va.y, -vb.x), -va.x), &found, &best, &best_worst);
    exit_consider(2u, entry, p, min(min(va.x, vb.y), -va.z), &found, &best, &best_worst);
    exit_consider(1u, entry, p, min(min(va.z, -vb.z), -va.y), &found, &best, &best_worst);
    exit_consider(0u, entry, p, min(min(vb.x, vb.z), -vb.y), &found, &best, &best_worst);
    *fallback = found == NO_LOCAL_FACE;
    return select(found, best, found == NO_LOCAL_FACE);
}

/// Where the line crosses local face f: (t, s, valid); sign +1 exit, −1 entry.
fn crossing(view: ptr<function, TetView>, ray: ptr<function, Ray>, f: u32, sign: f32) -> vec3<f32> {
    let s = face_sides(view, f);
    // The weight of a vertex is the side of the edge opposite it.
    let w0 = max(s.y * sign, 0.0);
    let w1 = max(s.z * sign, 0.0);
    let w2 = max(s.x * sign, 0.0);
    let sum = w0 + w1 + w2;
    if !(sum > 0.0) {
        return vec3<f32>(0.0, 0.0, 0.0);
    }
    // Face f's vertices FACE_VERTICES[f]: (1,2,3) (0,3,2) (0,1,3) (0,2,1), by selects.
    let field = (*view).field;
    let p0 = (*view).p0;
    let p1 = (*view).p1;
    let p2 = (*view).p2;
    let p3 = (*view).p3;
    let a = select(p0, p1, f == 0u);
    let b = select(select(select(p2, p1, f == 2u), p3, f == 1u), p2, f == 0u);
    let c = select(select(select(p1, p3, f == 2u), p2, f == 1u), p3, f == 0u);
    let ia = select(field.x, field.y, f == 0u);
    let ib = select(select(select(field.z, field.y, f == 2u), field.w, f == 1u), field.z, f == 0u);
    let ic = select(select(select(field.y, field.w, f == 2u), field.z, f == 1u), field.w, f == 0u);
    let o = (*ray).origin;
    let d = (*ray).dir;
    var t = 0.0;
    var sc = 0.0;
    t = t + w0 * dot3(a - o, d);
    sc = sc + w0 * ia;
    t = t + w1 * dot3(b - o, d);
    sc = sc + w1 * ib;
    t = t + w2 * dot3(c - o, d);
    sc = sc + w2 * ic;
    return vec3<f32>(t / sum, sc / sum, 1.0);
}

/// The local face of a tet with neighbour row `n` across which `previous` lies.
fn face_towards(n: vec4<u32>, previous: u32) -> u32 {
    // The first f with n[f] == previous.
    var f = NO_LOCAL_FACE;
    f = select(f, 3u, n.w == previous);
    f = select(f, 2u, n.z == previous);
    f = select(f, 1u, n.y == previous);
    f = select(f, 0u, n.x == previous);
    return f;
}

// ---- one pixel (march.rs PixelState, march_stretch, march_pixel) ----

struct Pixel {
    acc: MarchComposite,
    t_done: f32,
    depth: f32,
    has_depth: bool,
    done: bool,
    steps: u32,
    fallback_steps: u32,
    cap_hit: bool,
    /// The TF cursor at the field where the ray is (exact only).
    cursor: TfCursor,
    /// t of the first point integrated since the segment began, if any (segment mode).
    seg_t_in: f32,
    seg_live: bool,
    /// The ray reached t_far (or has an empty range): no start may integrate more.
    at_far: bool,
}

fn segment(px: ptr<function, Pixel>, ray: ptr<function, Ray>, t0: f32, t1: f32, s0: f32, s1: f32) {
    let a = max(t0, (*px).t_done);
    let b = min(t1, (*ray).t_far);
    let live = b > a;
    if live && !(*px).has_depth {
        (*px).has_depth = true;
        (*px).depth = a;
    }
    if live && !(*px).seg_live {
        (*px).seg_live = true;
        (*px).seg_t_in = a;
    }
    // Whole variables to point at (WGSL passes no pointers into structs).
    var acc = (*px).acc;
    let integrator = select(
        params.integrator,
        MARCH_PIPELINE_INTEGRATOR,
        MARCH_PIPELINE_INTEGRATOR != MARCH_ANY_INTEGRATOR,
    );
    if integrator == MARCH_FIXED || integrator == MARCH_ADAPTIVE || integrator == MARCH_PREINTEGRATED {
        if live {
            var sa = s0;
            var sb = s0;
            if t1 > t0 {
                // Unclipped ends keep their s exactly.
                sa = select(s0 + (s1 - s0) * ((a - t0) / (t1 - t0)), s0, a == t0);
                sb = select(s0 + (s1 - s0) * ((b - t0) / (t1 - t0)), s1, b == t1);
            }
            if integrator == MARCH_FIXED {
                fixed_segment(&acc, a, b, sa, sb);
            } else if integrator == MARCH_ADAPTIVE {
                adaptive_segment(&acc, a, b, sa, sb);
            } else {
                preintegrated_segment(&acc, a, b, sa, sb);
            }
        }
    } else {
        var cursor = (*px).cursor;
        exact_segment(&acc, &cursor, t0, t1, s0, s1, a, b);
        (*px).cursor = cursor;
    }
    (*px).acc = acc;
    if live {
        (*px).t_done = b;
    }
    if (*px).acc.depth >= params.termination_depth {
        (*px).done = true;
    }
}

/// Where a stretch's march is: the tet, the local face it came in by, t and s there.
struct Walk {
    tet: u32,
    entry: u32,
    t: f32,
    s: f32,
    /// mesh_neighbors(tet), loaded once per step (face_towards needs it for the next tet).
    nbr: vec4<u32>,
    /// mesh_tet(tet) and its points (position, field in w): a step loads only the one
    /// vertex the next tet does not share (its `entry` vertex), the loads being what
    /// the march spends most on.
    ids: vec4<u32>,
    v0: vec4<f32>,
    v1: vec4<f32>,
    v2: vec4<f32>,
    v3: vec4<f32>,
}

/// The point of global vertex `g` of the next tet: `fresh` when it is the new vertex,
/// else the current tet's vertex with that id.
fn shared_point(walk: ptr<function, Walk>, g: u32, is_new: bool, fresh: vec4<f32>) -> vec4<f32> {
    let ids = (*walk).ids;
    let old = select(select(select((*walk).v3, (*walk).v2, g == ids.z), (*walk).v1, g == ids.y), (*walk).v0, g == ids.x);
    return select(old, fresh, is_new);
}

/// One tet step from a resolved view: exit face, crossing, segment, the next tet.
/// False when the stretch ends (left the mesh, t_far, terminated).
fn march_step(px: ptr<function, Pixel>, ray: ptr<function, Ray>, walk: ptr<function, Walk>, view: ptr<function, TetView>) -> bool {
    let t = (*walk).t;
    let s = (*walk).s;
    (*px).steps++;
    var fallback = false;
    let exit = exit_face(view, (*walk).entry, &fallback);
    (*px).fallback_steps += select(0u, 1u, fallback);
    var c = crossing(view, ray, exit, 1.0);
    if c.z == 0.0 {
        c = vec3<f32>(t, s, 1.0);
    }
    // t never goes back (f32::max: a NaN crossing keeps t).
    var t_exit = t;
    if c.x > t {
        t_exit = c.x;
    }
    segment(px, ray, t, t_exit, s, c.y);
    if t_exit >= (*ray).t_far {
        (*px).at_far = true;
    }
    if (*px).done || (*px).at_far {
        (*px).done = true;
        return false;
    }
    let tet = (*walk).tet;
    let next = (*walk).nbr[exit];
    if next == MARCH_NO_TET {
        return false;
    }
    let nbr = mesh_neighbors(next);
    let entry = face_towards(nbr, tet);
    let ids = mesh_tet(next);
    // Face `entry` is opposite local vertex `entry`: the only vertex not shared.
    let fresh = mesh_point(ids[min(entry, 3u)]);
    let v0 = shared_point(walk, ids.x, entry == 0u, fresh);
    let v1 = shared_point(walk, ids.y, entry == 1u, fresh);
    let v2 = shared_point(walk, ids.z, entry == 2u, fresh);
    let v3 = shared_point(walk, ids.w, entry == 3u, fresh);
    (*walk).v0 = v0;
    (*walk).v1 = v1;
    (*walk).v2 = v2;
    (*walk).v3 = v3;
    (*walk).ids = ids;
    (*walk).entry = entry;
    (*walk).nbr = nbr;
    (*walk).tet = next;
    (*walk).t = t_exit;
    (*walk).s = c.y;
    return true;
}

fn march_stretch(
    px: ptr<function, Pixel>,
    ray: ptr<function, Ray>,
    start_tet: u32,
    start_entry: u32,
    start_t: f32,
    start_s: f32,
) {
    let ids = mesh_tet(start_tet);
    var walk = Walk(
        start_tet,
        start_entry,
        start_t,
        start_s,
        mesh_neighbors(start_tet),
        ids,
        mesh_point(ids.x),
        mesh_point(ids.y),
        mesh_point(ids.z),
        mesh_point(ids.w),
    );
    if MARCH_PIPELINE_INTEGRATOR == MARCH_EXACT || MARCH_PIPELINE_INTEGRATOR == MARCH_ANY_INTEGRATOR {
        (*px).cursor = tf_cursor(start_s);
    }
    // The steps run without the tie-break code (llvmpipe would run it every step, it
    // runs both sides of every branch and every loop's first trip): a tet with an edge
    // of value 0 leaves the inner loop, is resolved and stepped in the outer one.
    var view: TetView;
    loop {
        var tie = false;
        loop {
            if (*px).steps >= params.step_cap {
                break;
            }
            view = tet_view_signs_at(ray, walk.ids, walk.v0, walk.v1, walk.v2, walk.v3);
            if view.zeros != 0u {
                tie = true;
                break;
            }
            if !march_step(px, ray, &walk, &view) {
                return;
            }
        }
        if !tie {
            (*px).cap_hit = true;
            (*px).done = true;
            return;
        }
        resolve_ties(ray, &view);
        if !march_step(px, ray, &walk, &view) {
            return;
        }
    }
}

/// Writes the segment of the start just marched into `slot` and begins the next one from
/// zero (termination is per segment: only t_far ends the pixel).
fn write_segment(px: ptr<function, Pixel>, slot: u32) {
    let acc = (*px).acc;
    out_segments[2u * slot] = vec4<f32>(acc.rgb, march_alpha(acc));
    out_segments[2u * slot + 1u] = vec4<f32>(
        (*px).seg_t_in,
        (*px).t_done,
        acc.depth,
        select(0.0, 1.0, (*px).seg_live),
    );
    (*px).acc = MarchComposite(vec3<f32>(0.0), 0.0, 1.0);
    (*px).seg_live = false;
    (*px).seg_t_in = MARCH_F32_MAX;
    (*px).done = (*px).at_far;
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn main(@builtin(workgroup_id) wg: vec3<u32>, @builtin(local_invocation_index) lid: u32) {
    // The dispatch covers the window only: its blocks count from its first pixel; or
    // the refinement's anchors, or its list (src/gpu/refine.rs).
    let invocation = block_index(wg, params.workgroups_x) * WORKGROUP_SIZE + lid;
    var pixel = window.pixel_begin + invocation;
    if params.pixel_mode == MARCH_PIXELS_ANCHORS {
        let across = (camera.width + 1u) / 2u;
        let down = (camera.height + 1u) / 2u;
        if invocation >= across * down {
            return;
        }
        pixel = 2u * (invocation % across) + 2u * (invocation / across) * camera.width;
    } else if params.pixel_mode == MARCH_PIXELS_LISTED {
        if invocation >= refine_pixels[0] {
            return;
        }
        pixel = refine_pixels[2u + invocation];
    }
    let count = camera.width * camera.height;
    if pixel >= count || pixel < window.pixel_begin || pixel >= window.pixel_end {
        return;
    }
    let i = pixel % camera.width;
    let j = pixel / camera.width;
    var ray = pixel_ray(i, j);
    var px: Pixel;
    px.acc = MarchComposite(vec3<f32>(0.0), 0.0, 1.0);
    px.t_done = ray.t_near;
    px.depth = MARCH_F32_MAX;
    px.has_depth = false;
    // Also refuses NaN ranges.
    px.done = !(ray.t_near <= ray.t_far);
    px.at_far = px.done;
    px.seg_live = false;
    px.seg_t_in = MARCH_F32_MAX;
    px.steps = 0u;
    px.fallback_steps = 0u;
    px.cap_hit = false;
    // Rows outside the cast ones have no entries (the raster clips them) and no eye
    // start; their eye slot still gets a dead segment, since every slot is read back.
    px.done = px.done || j < camera.row_begin || j >= camera.row_end;
    var starts = 0u;
    if params.eye_tet != MARCH_NO_TET {
        if !px.done {
            starts++;
            march_stretch(&px, &ray, params.eye_tet, NO_LOCAL_FACE, 0.0, params.eye_s);
        }
        if MARCH_SEGMENTS {
            write_segment(&px, params.segment_eye_base + pixel - window.pixel_begin);
        }
    }
    let end = offsets[pixel + 1u];
    for (var e = offsets[pixel]; e < end; e++) {
        let entry = entries[e - window.entry_base];
        let entry_t = bitcast<f32>(entry.y);
        if px.done || entry_t >= ray.t_far {
            break;
        }
        let face = faces[entry.x];
        let tet = face.tet_face >> 2u;
        let local = face.tet_face & 3u;
        var view = tet_view(&ray, tet);
        // The raster proposes, the edge signs decide (src/gpu/twin/entries.rs).
        if !face_all_negative(view.positive, local) {
            continue;
        }
        starts++;
        // The field where the line crosses the entry face; its t is the entry's.
        let c = crossing(&view, &ray, local, -1.0);
        var s = c.y;
        if c.z == 0.0 {
            let field = view.field;
            s = (field[face_vertex(local, 0u)] + field[face_vertex(local, 1u)]
                + field[face_vertex(local, 2u)]) / 3.0;
        }
        march_stretch(&px, &ray, tet, local, entry_t, s);
        if MARCH_SEGMENTS {
            write_segment(&px, e - window.entry_base);
        }
    }
    out_rgba[pixel] = vec4<f32>(px.acc.rgb, march_alpha(px.acc));
    out_depth[pixel] = select(MARCH_F32_MAX, px.depth + ray.t_offset, px.has_depth);
    if starts > 0u {
        atomicAdd(&counters[0], px.steps);
        atomicAdd(&counters[1], select(0u, 1u, px.cap_hit));
        atomicAdd(&counters[2], px.fallback_steps);
        atomicAdd(&counters[3], starts);
        atomicAdd(&counters[4], 1u);
        // Steps by band of rows: the balancer's cost of casting those rows of this part.
        atomicAdd(&counters[MARCH_SCALAR_COUNTERS + j * MARCH_STEP_BANDS / camera.height], px.steps);
    }
}
