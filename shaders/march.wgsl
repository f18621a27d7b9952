//! The cell-to-cell march, one invocation per pixel: from the eye's tet (when a
//! perspective eye is in the mesh) and then each entry of the pixel's list front to back,
//! tet to tet through the neighbour array until the ray leaves the mesh, integrating only
//! over [t_near, t_far] and never a stretch twice, composited front to back with early
//! termination and a step cap. A line-by-line port of src/gpu/twin/march.rs (exit faces
//! by Plücker edge sides, src/gpu/twin/plucker.rs) and integrate.rs; read those for why.
//! Sums are written out (no dot()/cross()/normalize()) in the twin's order.

//!include common.wgsl
//!include march_common.wgsl

@group(0) @binding(0) var<uniform> camera: Camera;
@group(0) @binding(1) var<uniform> params: MarchParams;
@group(0) @binding(2) var<storage, read> points: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> scalars: array<f32>;
@group(0) @binding(4) var<storage, read> tets: array<vec4<u32>>;
@group(0) @binding(5) var<storage, read> neighbors: array<vec4<u32>>;
@group(0) @binding(6) var<storage, read> faces: array<ExteriorFace>;
/// The TF table: (r, g, b, τ) at breakpoint k in [k], breakpoint k's s in [tf_count + k].x.
@group(0) @binding(7) var<storage, read> tf: array<vec4<f32>>;
/// Per pixel p, its entries are entries[offsets[p] .. offsets[p + 1]] (W·H + 1 values).
@group(0) @binding(8) var<storage, read> offsets: array<u32>;
/// (exterior face id, bitcast t), sorted by t per pixel.
@group(0) @binding(9) var<storage, read> entries: array<vec2<u32>>;
@group(0) @binding(10) var<storage, read_write> out_rgba: array<vec4<f32>>;
/// t of the first point integrated, MARCH_F32_MAX for none.
@group(0) @binding(11) var<storage, read_write> out_depth: array<f32>;
/// tet steps, step-cap hits, fallback steps, starts, rays with a start.
@group(0) @binding(12) var<storage, read_write> counters: array<atomic<u32>, 5>;

const NO_LOCAL_FACE: u32 = 4u;
/// topology FACE_VERTICES, entry (f, k) in bits 2(3f + k) .. 2(3f + k) + 2.
const FACE_VERTICES_PACKED: u32 = 0x634b39u;

fn dot3(a: vec3<f32>, b: vec3<f32>) -> f32 {
    return a.x * b.x + a.y * b.y + a.z * b.z;
}

fn cross3(a: vec3<f32>, b: vec3<f32>) -> vec3<f32> {
    return vec3<f32>(a.y * b.z - b.y * a.z, a.z * b.x - b.z * a.x, a.x * b.y - b.x * a.y);
}

// ---- the transfer function (integrate.rs TfTable) ----

fn tf_s(k: u32) -> f32 {
    return tf[params.tf_count + k].x;
}

/// The first k with !(s[k] <= s) (`strict` false) or !(s[k] < s) (`strict` true).
fn tf_partition(s: f32, strict: bool) -> u32 {
    var lo = 0u;
    var hi = params.tf_count;
    while lo < hi {
        let mid = (lo + hi) / 2u;
        let x = tf_s(mid);
        let below = select(x <= s, x < s, strict);
        if below {
            lo = mid + 1u;
        } else {
            hi = mid;
        }
    }
    return lo;
}

fn tf_at(s: f32) -> vec4<f32> {
    let n = params.tf_count;
    if n == 0u {
        return vec4<f32>(0.0);
    }
    // Also NaN.
    if !(s > tf_s(0u)) {
        return tf[0];
    }
    if s >= tf_s(n - 1u) {
        return tf[n - 1u];
    }
    let k = tf_partition(s, false) - 1u;
    let w = (s - tf_s(k)) / (tf_s(k + 1u) - tf_s(k));
    let a = tf[k];
    let b = tf[k + 1u];
    return a + w * (b - a);
}

/// Exact: [t0, t1] with s running linearly s0 → s1, split at the TF breakpoints.
fn exact_segment(acc: ptr<function, MarchComposite>, t0: f32, t1: f32, s0: f32, s1: f32) {
    let length = t1 - t0;
    if !(length > 0.0) {
        return;
    }
    let ds = s1 - s0;
    var f_prev = 0.0;
    var q_prev = tf_at(s0);
    let n = params.tf_count;
    if ds > 0.0 {
        var k = tf_partition(s0, false);
        while k < n && tf_s(k) < s1 {
            let f = clamp((tf_s(k) - s0) / ds, 0.0, 1.0);
            let q = tf[k];
            march_piece(acc, length * (f - f_prev), q_prev, q);
            f_prev = f;
            q_prev = q;
            k++;
        }
    } else if ds < 0.0 {
        var k = tf_partition(s0, true);
        while k > 0u && tf_s(k - 1u) > s1 {
            k--;
            let f = clamp((tf_s(k) - s0) / ds, 0.0, 1.0);
            let q = tf[k];
            march_piece(acc, length * (f - f_prev), q_prev, q);
            f_prev = f;
            q_prev = q;
        }
    }
    march_piece(acc, length * (1.0 - f_prev), q_prev, tf_at(s1));
}

/// Fixed: samples at the ends, at the lattice points k·dt inside, the midpoint when none.
fn fixed_segment(acc: ptr<function, MarchComposite>, t0: f32, t1: f32, s0: f32, s1: f32) {
    let length = t1 - t0;
    if !(length > 0.0) {
        return;
    }
    let dt = params.dt;
    var t_prev = t0;
    var q_prev = tf_at(s0);
    var k = floor(t0 / dt) + 1.0;
    if k * dt <= t0 {
        k = k + 1.0;
    }
    if k * dt >= t1 {
        let mid = 0.5 * (t0 + t1);
        let q = tf_at(s0 + (s1 - s0) * ((mid - t0) / length));
        march_trapezoid(acc, mid - t0, q_prev, q);
        t_prev = mid;
        q_prev = q;
    }
    while k * dt < t1 {
        let t = k * dt;
        let q = tf_at(s0 + (s1 - s0) * ((t - t0) / length));
        march_trapezoid(acc, t - t_prev, q_prev, q);
        t_prev = t;
        q_prev = q;
        k = k + 1.0;
    }
    march_trapezoid(acc, t1 - t_prev, q_prev, tf_at(s1));
}

// ---- the ray and its decision line (twin/mod.rs pixel_ray, plucker.rs) ----

struct Ray {
    origin: vec3<f32>,
    dir: vec3<f32>,
    t_near: f32,
    t_far: f32,
    moment: vec3<f32>,
    /// (w, v) of the four tie-break orders.
    tie_w: array<vec3<f32>, 4>,
    tie_v: array<vec3<f32>, 4>,
}

fn pixel_ray(i: u32, j: u32) -> Ray {
    let x = 2.0 * (f32(i) + 0.5) / f32(camera.width) - 1.0;
    let y = 1.0 - 2.0 * (f32(j) + 0.5) / f32(camera.height);
    let f = camera.forward;
    let r = camera.right;
    let u = camera.up;
    var ray: Ray;
    let zero = vec3<f32>(0.0);
    if camera.mode == MODE_ORTHOGRAPHIC {
        let h = camera.parallel_scale;
        let o = camera.origin + r * (x * h * camera.aspect) + u * (y * h);
        ray.origin = o;
        ray.dir = f;
        ray.t_near = camera.near;
        ray.t_far = camera.far;
        ray.tie_w = array<vec3<f32>, 4>(zero, zero, u, zero);
        ray.tie_v = array<vec3<f32>, 4>(cross3(r, f), -cross3(u, f), cross3(o, u), cross3(r, u));
    } else {
        let tan = camera.tan_half;
        let d0 = f + r * (x * tan * camera.aspect) + u * (y * tan);
        let d = d0 * (1.0 / sqrt(dot3(d0, d0)));
        let cos = dot3(d, f);
        let o = camera.origin;
        ray.origin = o;
        ray.dir = d;
        ray.t_near = camera.near / cos;
        ray.t_far = camera.far / cos;
        ray.tie_w = array<vec3<f32>, 4>(r, -u, zero, zero);
        ray.tie_v = array<vec3<f32>, 4>(cross3(o, r), -cross3(o, u), cross3(u, d), cross3(u, r));
    }
    ray.moment = cross3(ray.origin, ray.dir);
    return ray;
}

/// The side of the ray against the edge a → b (a the smaller id): value and decided sign.
fn edge_side(
    ray: ptr<function, Ray>,
    a: vec3<f32>,
    b: vec3<f32>,
    value: ptr<function, f32>,
) -> bool {
    let ab = cross3(a, b);
    let e = b - a;
    let v = dot3((*ray).dir, ab) + dot3((*ray).moment, e);
    *value = v;
    if v != 0.0 {
        return v > 0.0;
    }
    for (var k = 0u; k < 4u; k++) {
        let term = dot3((*ray).tie_w[k], ab) + dot3((*ray).tie_v[k], e);
        if term != 0.0 {
            return term > 0.0;
        }
    }
    return true;
}

// ---- one tet as the march sees it (march.rs TetView) ----

struct TetView {
    ids: vec4<u32>,
    p: array<vec3<f32>, 4>,
    /// Side values of the six edges in EDGES order, canonical direction i < j (local).
    value: array<f32, 6>,
    /// Bit k: edge k (i → j, local i < j) has the line on its positive side.
    positive: u32,
}

fn tet_view(ray: ptr<function, Ray>, tet: u32) -> TetView {
    var view: TetView;
    let ids = tets[tet];
    view.ids = ids;
    for (var k = 0u; k < 4u; k++) {
        view.p[k] = points[ids[k]].xyz;
    }
    // EDGES of march.rs: local pairs (0,1) (0,2) (0,3) (1,2) (1,3) (2,3).
    var ei = array<u32, 6>(0u, 0u, 0u, 1u, 1u, 2u);
    var ej = array<u32, 6>(1u, 2u, 3u, 2u, 3u, 3u);
    view.positive = 0u;
    for (var k = 0u; k < 6u; k++) {
        let i = ei[k];
        let j = ej[k];
        var v: f32;
        var pos: bool;
        if ids[i] < ids[j] {
            pos = edge_side(ray, view.p[i], view.p[j], &v);
        } else {
            pos = !edge_side(ray, view.p[j], view.p[i], &v);
            v = -v;
        }
        view.value[k] = v;
        view.positive |= select(0u, 1u << k, pos);
    }
    return view;
}

/// The directed side of local edge i → j: its value, and whether positive in `pos`.
fn side(view: ptr<function, TetView>, i: u32, j: u32, pos: ptr<function, bool>) -> f32 {
    // The index of the pair {i, j} in EDGES (march.rs EDGE_OF).
    let lo = min(i, j);
    let k = lo + max(i, j) - 1u + select(0u, 1u, lo > 0u);
    let p = (((*view).positive >> k) & 1u) == 1u;
    let v = (*view).value[k];
    if i < j {
        *pos = p;
        return v;
    }
    *pos = !p;
    return -v;
}

/// topology FACE_VERTICES: local vertices of local face f, outward.
fn face_vertex(f: u32, k: u32) -> u32 {
    // (1,2,3) (0,3,2) (0,1,3) (0,2,1), two bits each.
    return (FACE_VERTICES_PACKED >> (2u * (f * 3u + k))) & 3u;
}

/// The sides of face f's edges v0→v1, v1→v2, v2→v0 in xyz; all positive in w (1 or 0).
fn face_sides(view: ptr<function, TetView>, f: u32) -> vec4<f32> {
    let a = face_vertex(f, 0u);
    let b = face_vertex(f, 1u);
    let c = face_vertex(f, 2u);
    var p0: bool;
    var p1: bool;
    var p2: bool;
    let s01 = side(view, a, b, &p0);
    let s12 = side(view, b, c, &p1);
    let s20 = side(view, c, a, &p2);
    return vec4<f32>(s01, s12, s20, select(0.0, 1.0, p0 && p1 && p2));
}

/// The exit face (never `entry`); `fallback` set when no face is all positive.
fn exit_face(view: ptr<function, TetView>, entry: u32, fallback: ptr<function, bool>) -> u32 {
    var best = NO_LOCAL_FACE;
    var best_worst = -MARCH_F32_MAX;
    for (var f = 0u; f < 4u; f++) {
        if f == entry {
            continue;
        }
        let s = face_sides(view, f);
        if s.w == 1.0 {
            *fallback = false;
            return f;
        }
        let worst = min(min(s.x, s.y), s.z);
        if worst > best_worst || best == NO_LOCAL_FACE {
            best = f;
            best_worst = worst;
        }
    }
    *fallback = true;
    return best;
}

/// Where the line crosses local face f: (t, s, valid); sign +1 exit, −1 entry.
fn crossing(view: ptr<function, TetView>, ray: ptr<function, Ray>, f: u32, sign: f32) -> vec3<f32> {
    let s = face_sides(view, f);
    // The weight of a vertex is the side of the edge opposite it.
    let w = array<f32, 3>(max(s.y * sign, 0.0), max(s.z * sign, 0.0), max(s.x * sign, 0.0));
    let sum = w[0] + w[1] + w[2];
    if !(sum > 0.0) {
        return vec3<f32>(0.0, 0.0, 0.0);
    }
    var t = 0.0;
    var sc = 0.0;
    for (var k = 0u; k < 3u; k++) {
        let v = face_vertex(f, k);
        t = t + w[k] * dot3((*view).p[v] - (*ray).origin, (*ray).dir);
        sc = sc + w[k] * scalars[(*view).ids[v]];
    }
    return vec3<f32>(t / sum, sc / sum, 1.0);
}

fn face_towards(tet: u32, previous: u32) -> u32 {
    let n = neighbors[tet];
    for (var f = 0u; f < 4u; f++) {
        if n[f] == previous {
            return f;
        }
    }
    return NO_LOCAL_FACE;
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
}

fn segment(px: ptr<function, Pixel>, ray: ptr<function, Ray>, t0: f32, t1: f32, s0: f32, s1: f32) {
    let a = max(t0, (*px).t_done);
    let b = min(t1, (*ray).t_far);
    if !(b > a) {
        return;
    }
    var sa = s0;
    var sb = s0;
    if t1 > t0 {
        sa = s0 + (s1 - s0) * ((a - t0) / (t1 - t0));
        sb = s0 + (s1 - s0) * ((b - t0) / (t1 - t0));
    }
    if !(*px).has_depth {
        (*px).has_depth = true;
        (*px).depth = a;
    }
    // A whole variable to point at (WGSL passes no pointers into structs).
    var acc = (*px).acc;
    if params.integrator == MARCH_FIXED {
        fixed_segment(&acc, a, b, sa, sb);
    } else {
        exact_segment(&acc, a, b, sa, sb);
    }
    (*px).acc = acc;
    (*px).t_done = b;
    if march_alpha((*px).acc) >= params.termination {
        (*px).done = true;
    }
}

fn march_stretch(
    px: ptr<function, Pixel>,
    ray: ptr<function, Ray>,
    start_tet: u32,
    start_entry: u32,
    start_t: f32,
    start_s: f32,
) {
    var tet = start_tet;
    var entry = start_entry;
    var t = start_t;
    var s = start_s;
    loop {
        if (*px).steps >= params.step_cap {
            (*px).cap_hit = true;
            (*px).done = true;
            return;
        }
        (*px).steps++;
        var view = tet_view(ray, tet);
        var fallback = false;
        let exit = exit_face(&view, entry, &fallback);
        (*px).fallback_steps += select(0u, 1u, fallback);
        var c = crossing(&view, ray, exit, 1.0);
        if c.z == 0.0 {
            c = vec3<f32>(t, s, 1.0);
        }
        // t never goes back (f32::max: a NaN crossing keeps t).
        var t_exit = t;
        if c.x > t {
            t_exit = c.x;
        }
        segment(px, ray, t, t_exit, s, c.y);
        if (*px).done || t_exit >= (*ray).t_far {
            (*px).done = true;
            return;
        }
        let next = neighbors[tet][exit];
        if next == MARCH_NO_TET {
            return;
        }
        entry = face_towards(next, tet);
        tet = next;
        t = t_exit;
        s = c.y;
    }
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn main(@builtin(workgroup_id) wg: vec3<u32>, @builtin(local_invocation_index) lid: u32) {
    let pixel = block_index(wg, params.workgroups_x) * WORKGROUP_SIZE + lid;
    let count = camera.width * camera.height;
    if pixel >= count {
        return;
    }
    let i = pixel % camera.width;
    let j = pixel / camera.width;
    var ray = pixel_ray(i, j);
    var px: Pixel;
    px.acc = MarchComposite(vec3<f32>(0.0), 0.0);
    px.t_done = ray.t_near;
    px.depth = MARCH_F32_MAX;
    px.has_depth = false;
    // Also refuses NaN ranges.
    px.done = !(ray.t_near <= ray.t_far);
    px.steps = 0u;
    px.fallback_steps = 0u;
    px.cap_hit = false;
    var starts = 0u;
    if params.eye_tet != MARCH_NO_TET && !px.done {
        starts++;
        march_stretch(&px, &ray, params.eye_tet, NO_LOCAL_FACE, 0.0, params.eye_s);
    }
    let end = offsets[pixel + 1u];
    for (var e = offsets[pixel]; e < end; e++) {
        let entry = entries[e];
        let entry_t = bitcast<f32>(entry.y);
        if px.done || entry_t >= ray.t_far {
            break;
        }
        starts++;
        let face = faces[entry.x];
        let tet = face.tet_face >> 2u;
        let local = face.tet_face & 3u;
        var view = tet_view(&ray, tet);
        // The field where the line crosses the entry face; its t is the entry's.
        let c = crossing(&view, &ray, local, -1.0);
        var s = c.y;
        if c.z == 0.0 {
            let ids = view.ids;
            s = (scalars[ids[face_vertex(local, 0u)]] + scalars[ids[face_vertex(local, 1u)]]
                + scalars[ids[face_vertex(local, 2u)]]) / 3.0;
        }
        march_stretch(&px, &ray, tet, local, entry_t, s);
    }
    out_rgba[pixel] = vec4<f32>(px.acc.rgb, march_alpha(px.acc));
    out_depth[pixel] = px.depth;
    if starts > 0u {
        atomicAdd(&counters[0], px.steps);
        atomicAdd(&counters[1], select(0u, 1u, px.cap_hit));
        atomicAdd(&counters[2], px.fallback_steps);
        atomicAdd(&counters[3], starts);
        atomicAdd(&counters[4], 1u);
    }
}
