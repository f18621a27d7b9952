//! Shared by the entry-list raster passes (raster_count.wgsl, raster_fill.wgsl): the
//! homogeneous projection, the oriented edge functions with their candidate margins, the
//! pixel bounds and the entry depth — each expression in the order of its CPU twin,
//! src/gpu/twin/entries.rs, so that the two agree wherever rounding cannot decide.
//!
//! A face is set up once per invocation (`raster_setup`) into private state, then
//! `raster_covers` tests pixel centres against it. No structs here: the setup lives in
//! private variables, the inputs come as arguments (the bindings belong to each pass).
//!
//! **Loop limit.** llvmpipe (lavapipe) silently ends all loops of one shader invocation
//! after 65,535 iterations in total (Mesa gallivm `LP_MAX_TGSI_LOOP_ITERATIONS`, one
//! counter per SIMD batch of invocations, shared by every loop), so no loop here may
//! depend on a face's size: a face is drawn by one invocation per band of at most
//! `raster_band_rows` rows of its box (raster_grid.wgsl sizes the dispatch), and a
//! pixel's list holds at most `SORT_MAX_ENTRIES` entries (entries_sort.wgsl).

//!include common.wgsl

/// The most loop iterations one raster invocation may run, all its loops together: half
/// of llvmpipe's limit (65,535), for margin.
const RASTER_LOOP_BUDGET: u32 = 32768u;

/// The most entries a pixel's list may hold: entries_sort.wgsl sorts that many within
/// the loop limit; entry_offsets.wgsl reports a longer list and the host refuses the
/// frame (src/gpu/entries.rs `MAX_PIXEL_ENTRIES`).
const SORT_MAX_ENTRIES: u32 = 1024u;

/// The rows of a face's box one count or fill invocation draws: each row loops over at
/// most `width` columns plus one test, so a band costs at most
/// `rows × (width + 2) ≤ RASTER_LOOP_BUDGET` iterations whatever the face (and whatever
/// faces share its SIMD batch); at least 1 (width ≤ 16,384: 16,386 iterations).
fn raster_band_rows(cam: Camera) -> u32 {
    return max(1u, RASTER_LOOP_BUDGET / (cam.width + 2u));
}

/// One entry of a pixel's list: an exterior face id and the ray parameter where the
/// pixel's ray crosses the face's plane. Keep in sync with src/gpu/layout.rs
/// `PixelEntryGpu` (twin: `Entry`).
struct PixelEntry {
    face: u32,
    t: f32,
}

/// A u32 whose unsigned order is f32 `total_cmp` order (the twin's sort key).
fn entry_key(t: f32) -> u32 {
    let bits = bitcast<u32>(t);
    if (bits & 0x80000000u) != 0u {
        return ~bits;
    }
    return bits | 0x80000000u;
}

/// Whether entry `a` goes before `b`: by t, ties by face id (twin: `before`).
fn entry_before(a: PixelEntry, b: PixelEntry) -> bool {
    let ka = entry_key(a.t);
    let kb = entry_key(b.t);
    return ka < kb || (ka == kb && a.face < b.face);
}

/// Per edge v0→v1, v1→v2, v2→v0: the oriented edge function F = a x + b y + c (inside
/// F ≥ 0 in either winding) and its candidate margin K (the twin's module notes: the
/// raster proposes, the march's Plücker signs decide).
var<private> raster_edges: array<vec3<f32>, 3>;
var<private> raster_margin: array<f32, 3>;
/// Inclusive pixel ranges of the face: columns (x, y) and rows (z, w).
var<private> raster_box: vec4<u32>;
/// The face's vertex ids and mesh-local points, and per edge twice the Plücker side's
/// error bound (`raster_signs_allow`).
var<private> raster_ids: vec3<u32>;
var<private> raster_points: array<vec3<f32>, 3>;
var<private> raster_side_reach: array<f32, 3>;

/// The factor of u in the raster's own error bound (twin: `RASTER_ERROR_ULPS`).
const RASTER_ERROR_ULPS: f32 = 8.0;

/// dot(a, b) summed left to right, as glam's `Vec3::dot` does.
fn raster_dot(a: vec3<f32>, b: vec3<f32>) -> f32 {
    return a.x * b.x + a.y * b.y + a.z * b.z;
}

/// a × b written out as march.wgsl's `cross3` (glam's order).
fn raster_cross(a: vec3<f32>, b: vec3<f32>) -> vec3<f32> {
    return vec3<f32>(a.y * b.z - b.y * a.z, a.z * b.x - b.z * a.x, a.x * b.y - b.x * a.y);
}

/// A vertex in homogeneous pixel coordinates (X, Y, W) (twin: `project`).
fn raster_project(cam: Camera, p: vec3<f32>) -> vec3<f32> {
    // From the rebased plane's centre (twin: `project`).
    let a = p - cam.ray_base;
    let half_w = 0.5 * f32(cam.width);
    let half_h = 0.5 * f32(cam.height);
    if cam.mode == MODE_ORTHOGRAPHIC {
        let h = cam.parallel_scale;
        let x = (raster_dot(a, cam.right) / (h * cam.aspect) + 1.0) * half_w;
        let y = (1.0 - raster_dot(a, cam.up) / h) * half_h;
        return vec3<f32>(x, y, 1.0);
    }
    let w = raster_dot(a, cam.forward) + cam.ray_shift;
    let tan = cam.tan_half;
    let x = (raster_dot(a, cam.right) / (tan * cam.aspect) + w) * half_w;
    let y = (w - raster_dot(a, cam.up) / tan) * half_h;
    return vec3<f32>(x, y, w);
}

/// `(A, B, C)` of E = det[P; Q; (x, y, 1)] (twin: `edge_coefficients`).
fn raster_edge_coefficients(p: vec3<f32>, q: vec3<f32>) -> vec3<f32> {
    return vec3<f32>(p.y * q.z - p.z * q.y, p.z * q.x - p.x * q.z, p.x * q.y - p.y * q.x);
}

/// E of the edge p → q (ids ip, iq) in its direction, from the canonical coefficients.
fn raster_directed(hp: vec3<f32>, hq: vec3<f32>, ip: u32, iq: u32) -> vec3<f32> {
    if ip < iq {
        return raster_edge_coefficients(hp, hq);
    }
    return -raster_edge_coefficients(hq, hp);
}

/// `|x| + |w| · s` per component (twin: `magnitudes`).
fn raster_magnitudes(h: vec3<f32>, s: f32) -> vec3<f32> {
    return vec3<f32>(abs(h.x) + abs(h.z) * s, abs(h.y) + abs(h.z) * s, abs(h.z));
}

/// The candidate margin of the edge P → Q (twin: `edge_margin`).
fn raster_edge_margin(cam: Camera, p: vec3<f32>, q: vec3<f32>, a: vec3<f32>, b: vec3<f32>) -> f32 {
    let s = f32(max(cam.width, cam.height));
    let mp = raster_magnitudes(p, s);
    let mq = raster_magnitudes(q, s);
    let abs_det = s * (mp.y * mq.z + mp.z * mq.y) + s * (mp.z * mq.x + mp.x * mq.z)
        + (mp.x * mq.y + mp.y * mq.x);
    return cam.raster_rho * raster_side_bound(cam, a, b) + RASTER_ERROR_ULPS * 5.9604645e-8 * abs_det;
}

/// The Plücker side's error bound of the edge a → b (twin: `side_error_bound` there).
fn raster_side_bound(cam: Camera, a: vec3<f32>, b: vec3<f32>) -> f32 {
    return plucker_error_bound(cam, max(raster_norm(a), raster_norm(b)), raster_norm(b - a));
}

fn raster_norm(p: vec3<f32>) -> f32 {
    return sqrt(p.x * p.x + p.y * p.y + p.z * p.z);
}

/// Inclusive pixel range of three projected coordinates, with one pixel of margin (the
/// edge functions decide, the range only bounds the loop); empty when lo > hi (twin:
/// `setup`'s `range`).
fn raster_range(v: vec3<f32>, n: u32) -> vec2<i32> {
    let lo = max(ceil(min(min(v.x, v.y), v.z) - 1.5), 0.0);
    let hi = min(floor(max(max(v.x, v.y), v.z) + 0.5), f32(n) - 1.0);
    if lo > hi {
        return vec2<i32>(1, 0);
    }
    return vec2<i32>(i32(lo), i32(hi));
}

/// The loop's box (columns x..y, rows z..w, inclusive; empty when x > y or z > w) for a
/// set-up face that reaches behind the eye: the image rectangle, one pixel larger each
/// way, clipped (Sutherland–Hodgman) by the three edge half-planes F ≥ −K, each relaxed
/// by one pixel's change of F more, so that rounding in the clip cannot lose a pixel
/// centre that `raster_covers` passes (twin: `clipped_box`). Without it such a face,
/// often one far to the side of an eye inside the mesh, tested every pixel.
fn raster_clipped_box(cam: Camera) -> vec4<i32> {
    let wf = f32(cam.width);
    let hf = f32(cam.height);
    var poly: array<vec2<f32>, 8>;
    poly[0] = vec2<f32>(-0.5, -0.5);
    poly[1] = vec2<f32>(wf + 0.5, -0.5);
    poly[2] = vec2<f32>(wf + 0.5, hf + 0.5);
    poly[3] = vec2<f32>(-0.5, hf + 0.5);
    var n = 4u;
    for (var k = 0u; k < 3u; k++) {
        let e = raster_edges[k];
        let relax = raster_margin[k] + abs(e.x) + abs(e.y);
        var out: array<vec2<f32>, 8>;
        var m = 0u;
        for (var i = 0u; i < n; i++) {
            let p = poly[i];
            let q = poly[(i + 1u) % n];
            let fp = e.x * p.x + e.y * p.y + e.z + relax;
            let fq = e.x * q.x + e.y * q.y + e.z + relax;
            if fp >= 0.0 {
                out[m] = p;
                m++;
            }
            if (fp >= 0.0) != (fq >= 0.0) {
                let s = fp / (fp - fq);
                out[m] = vec2<f32>(p.x + (q.x - p.x) * s, p.y + (q.y - p.y) * s);
                m++;
            }
        }
        poly = out;
        n = m;
        if n == 0u {
            return vec4<i32>(1, 0, 1, 0);
        }
    }
    var lo = poly[0];
    var hi = poly[0];
    for (var i = 1u; i < n; i++) {
        lo = min(lo, poly[i]);
        hi = max(hi, poly[i]);
    }
    // As `raster_range`: one pixel of margin, clamped to the image.
    let x0 = max(ceil(lo.x - 1.5), 0.0);
    let x1 = min(floor(hi.x + 0.5), wf - 1.0);
    let y0 = max(ceil(lo.y - 1.5), 0.0);
    let y1 = min(floor(hi.y + 0.5), hf - 1.0);
    if x0 > x1 || y0 > y1 {
        return vec4<i32>(1, 0, 1, 0);
    }
    return vec4<i32>(i32(x0), i32(x1), i32(y0), i32(y1));
}

/// Sets up the face with vertex ids `ids` at mesh-local positions p0, p1, p2; false if it
/// covers no pixel range (twin: `setup`).
fn raster_setup(cam: Camera, ids: vec3<u32>, p0: vec3<f32>, p1: vec3<f32>, p2: vec3<f32>) -> bool {
    let h0 = raster_project(cam, p0);
    let h1 = raster_project(cam, p1);
    let h2 = raster_project(cam, p2);
    let d0 = raster_directed(h0, h1, ids.x, ids.y);
    let d1 = raster_directed(h1, h2, ids.y, ids.z);
    let d2 = raster_directed(h2, h0, ids.z, ids.x);
    // det[h0; h1; h2] = E(v0→v1) at h2: negative for a face that faces the camera.
    let det = d0.x * h2.x + d0.y * h2.y + d0.z * h2.z;
    let sign = select(-1.0, 1.0, det > 0.0);
    raster_edges[0] = sign * d0;
    raster_edges[1] = sign * d1;
    raster_edges[2] = sign * d2;
    raster_margin[0] = raster_edge_margin(cam, h0, h1, p0, p1);
    raster_margin[1] = raster_edge_margin(cam, h1, h2, p1, p2);
    raster_margin[2] = raster_edge_margin(cam, h2, h0, p2, p0);
    raster_ids = ids;
    raster_points[0] = p0;
    raster_points[1] = p1;
    raster_points[2] = p2;
    raster_side_reach[0] = 2.0 * raster_side_bound(cam, p0, p1);
    raster_side_reach[1] = 2.0 * raster_side_bound(cam, p1, p2);
    raster_side_reach[2] = 2.0 * raster_side_bound(cam, p2, p0);
    if cam.width == 0u || cam.height == 0u {
        return false;
    }
    if h0.z > 0.0 && h1.z > 0.0 && h2.z > 0.0 {
        let cols = raster_range(vec3<f32>(h0.x / h0.z, h1.x / h1.z, h2.x / h2.z), cam.width);
        let rows = raster_range(vec3<f32>(h0.y / h0.z, h1.y / h1.z, h2.y / h2.z), cam.height);
        if cols.x > cols.y || rows.x > rows.y {
            return false;
        }
        raster_box = vec4<u32>(u32(cols.x), u32(cols.y), u32(rows.x), u32(rows.y));
    } else {
        // Reaches behind the eye: its projection is unbounded, so the box is where the
        // image meets the edges' half-planes.
        let clipped = raster_clipped_box(cam);
        if clipped.x > clipped.y || clipped.z > clipped.w {
            return false;
        }
        raster_box = vec4<u32>(clipped);
    }
    // Only the rows cast (a rank's share of a part's rows).
    raster_box.z = max(raster_box.z, cam.row_begin);
    if cam.row_end == 0u || raster_box.z > raster_box.w || raster_box.z >= cam.row_end {
        return false;
    }
    raster_box.w = min(raster_box.w, cam.row_end - 1u);
    return true;
}

/// Whether pixel (i, j)'s centre is a candidate of the set-up face: F ≥ −K on all three
/// edges (twin: `covers`).
fn raster_covers(i: u32, j: u32) -> bool {
    let x = f32(i) + 0.5;
    let y = f32(j) + 0.5;
    let e0 = raster_edges[0];
    let e1 = raster_edges[1];
    let e2 = raster_edges[2];
    return e0.x * x + e0.y * y + e0.z >= -raster_margin[0]
        && e1.x * x + e1.y * y + e1.z >= -raster_margin[1]
        && e2.x * x + e2.y * y + e2.z >= -raster_margin[2];
}

/// Pixel (i, j)'s ray as the march has it (twin: `pixel_ray`), origin on the rebased
/// plane; set by `raster_pixel_ray` (private variables: the shared module's structs are
/// the host's mirrors only).
var<private> raster_ray_origin: vec3<f32>;
var<private> raster_ray_dir: vec3<f32>;

fn raster_pixel_ray(cam: Camera, i: u32, j: u32) {
    let x = 2.0 * (f32(i) + 0.5) / f32(cam.width) - 1.0;
    let y = 1.0 - 2.0 * (f32(j) + 0.5) / f32(cam.height);
    raster_ray_origin = cam.ray_base + cam.right * (x * cam.base_x) + cam.up * (y * cam.base_y);
    raster_ray_dir = cam.forward;
    if cam.mode != MODE_ORTHOGRAPHIC {
        let tan = cam.tan_half;
        let d = cam.forward + cam.right * (x * tan * cam.aspect) + cam.up * (y * tan);
        // glam's normalize: times the reciprocal of the length.
        raster_ray_dir = d * (1.0 / sqrt(raster_dot(d, d)));
    }
}

/// The side of the edge p → q (ids ip, iq) as march.wgsl `edge_value` evaluates it, along
/// the smaller id first, then turned to p → q.
fn raster_directed_side(p: vec3<f32>, q: vec3<f32>, ip: u32, iq: u32) -> f32 {
    let forward = ip < iq;
    let a = select(q, p, forward);
    let b = select(p, q, forward);
    let v = raster_dot(raster_ray_dir, raster_cross(a - raster_ray_origin, b - a));
    return select(-v, v, forward);
}

/// Whether the march's signs could enter the set-up face along pixel (i, j)'s ray (twin:
/// `signs_allow`): entering needs every edge, in the face's outward order, on the line's
/// negative side; a side value above twice its error bound is positive for the march
/// too (both are within the bound of the exact value), so the march would skip the
/// candidate. This cuts what the margin K alone lets through at thin projected faces —
/// its half-planes reach far beyond an acute corner, and an edge-on facet of the
/// forebody's cavity proposed itself 0.3 px from its own projection (at 65², one pixel
/// gathered 1,119 such candidates, over the sort's limit).
fn raster_signs_allow(cam: Camera, i: u32, j: u32) -> bool {
    raster_pixel_ray(cam, i, j);
    let p = raster_points;
    let ids = raster_ids;
    return raster_directed_side(p[0], p[1], ids.x, ids.y) <= raster_side_reach[0]
        && raster_directed_side(p[1], p[2], ids.y, ids.z) <= raster_side_reach[1]
        && raster_directed_side(p[2], p[0], ids.z, ids.x) <= raster_side_reach[2];
}

/// Whether pixel (i, j) is a candidate of the set-up face: covered with margin, and not
/// ruled out by the signs (twin: `draw`'s test).
fn raster_candidate(cam: Camera, i: u32, j: u32) -> bool {
    return raster_covers(i, j) && raster_signs_allow(cam, i, j);
}

/// The ray parameter where pixel (i, j)'s ray meets `plane`, the set-up face's (twin:
/// `entry_t` with `pixel_ray`); for a ray parallel to it, `raster_in_plane_t`.
fn raster_entry_t(cam: Camera, plane: vec4<f32>, i: u32, j: u32) -> f32 {
    raster_pixel_ray(cam, i, j);
    let n = plane.xyz;
    let denom = raster_dot(n, raster_ray_dir);
    if denom == 0.0 {
        return raster_in_plane_t(n);
    }
    return (plane.w - raster_dot(n, raster_ray_origin)) / denom;
}

/// One edge a → b of raster_in_plane_t: the t where the line w = 0 meets it, folded into
/// `best` (the smallest so far); `hit` says whether it met any.
fn raster_in_plane_edge(w: vec3<f32>, a: vec3<f32>, b: vec3<f32>, best: ptr<function, f32>, hit: ptr<function, bool>) {
    let o = raster_ray_origin;
    let d = raster_ray_dir;
    let ta = raster_dot(a - o, d);
    let tb = raster_dot(b - o, d);
    let wa = raster_dot(a - o, w);
    let wb = raster_dot(b - o, w);
    if (wa <= 0.0 && wb >= 0.0) || (wa >= 0.0 && wb <= 0.0) {
        var t = min(ta, tb);
        if wa != wb {
            t = ta + (tb - ta) * (wa / (wa - wb));
        }
        *best = min(*best, t);
        *hit = true;
    }
}

/// The entry t of a ray parallel to the set-up face's plane (so lying in it, where the
/// signs enter the face): where the ray comes into the triangle within the plane, the
/// start of line ∩ triangle (twin: `in_plane_t`). The plane gives no t there, and 0 (the
/// rebased plane) would start the stretch before the mesh. In the mesh whole, the tet
/// across such a face was entered from a face across the same edge, whose crossing lies
/// on that edge at this t, so a part entered through a cut face that holds the ray starts
/// where the part before it stopped. Written out, no loop: llvmpipe's loop limit counts
/// every trip.
fn raster_in_plane_t(n: vec3<f32>) -> f32 {
    // In the plane, across the ray.
    let w = raster_cross(n, raster_ray_dir);
    var best = 3.4028235e38;
    var hit = false;
    raster_in_plane_edge(w, raster_points[0], raster_points[1], &best, &hit);
    raster_in_plane_edge(w, raster_points[1], raster_points[2], &best, &hit);
    raster_in_plane_edge(w, raster_points[2], raster_points[0], &best, &hit);
    if !hit {
        // Rounding put the triangle beside the line: its nearest t.
        let o = raster_ray_origin;
        let d = raster_ray_dir;
        best = min(min(raster_dot(raster_points[0] - o, d), raster_dot(raster_points[1] - o, d)), raster_dot(raster_points[2] - o, d));
    }
    return best;
}
