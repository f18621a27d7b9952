//! Shared by the entry-list raster passes (raster_count.wgsl, raster_fill.wgsl): the
//! homogeneous projection, the edge functions with the top-left rule, the pixel bounds
//! and the entry depth — each expression in the order of its CPU twin,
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

/// `(A, B, C)` of each of the face's three edges, in canonical order (smaller vertex id
/// first), and whether the face runs the edge the other way.
var<private> raster_edges: array<vec3<f32>, 3>;
var<private> raster_flip: array<bool, 3>;
/// Inclusive pixel ranges of the face: columns (x, y) and rows (z, w).
var<private> raster_box: vec4<u32>;

/// dot(a, b) summed left to right, as glam's `Vec3::dot` does.
fn raster_dot(a: vec3<f32>, b: vec3<f32>) -> f32 {
    return a.x * b.x + a.y * b.y + a.z * b.z;
}

/// A vertex in homogeneous pixel coordinates (X, Y, W) (twin: `project`).
fn raster_project(cam: Camera, p: vec3<f32>) -> vec3<f32> {
    let a = p - cam.origin;
    let half_w = 0.5 * f32(cam.width);
    let half_h = 0.5 * f32(cam.height);
    if cam.mode == MODE_ORTHOGRAPHIC {
        let h = cam.parallel_scale;
        let x = (raster_dot(a, cam.right) / (h * cam.aspect) + 1.0) * half_w;
        let y = (1.0 - raster_dot(a, cam.up) / h) * half_h;
        return vec3<f32>(x, y, 1.0);
    }
    let w = raster_dot(a, cam.forward);
    let tan = cam.tan_half;
    let x = (raster_dot(a, cam.right) / (tan * cam.aspect) + w) * half_w;
    let y = (w - raster_dot(a, cam.up) / tan) * half_h;
    return vec3<f32>(x, y, w);
}

/// `(A, B, C)` of E = det[P; Q; (x, y, 1)] (twin: `edge_coefficients`).
fn raster_edge_coefficients(p: vec3<f32>, q: vec3<f32>) -> vec3<f32> {
    return vec3<f32>(p.y * q.z - p.z * q.y, p.z * q.x - p.x * q.z, p.x * q.y - p.y * q.x);
}

/// Sets edge `k` of the face from its homogeneous vertices and ids.
fn raster_set_edge(k: u32, hp: vec3<f32>, hq: vec3<f32>, ip: u32, iq: u32) {
    if ip < iq {
        raster_edges[k] = raster_edge_coefficients(hp, hq);
        raster_flip[k] = false;
    } else {
        raster_edges[k] = raster_edge_coefficients(hq, hp);
        raster_flip[k] = true;
    }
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

/// Sets up the face with vertex ids `ids` at mesh-local positions p0, p1, p2; false if it
/// covers no pixel range (twin: `setup`).
fn raster_setup(cam: Camera, ids: vec3<u32>, p0: vec3<f32>, p1: vec3<f32>, p2: vec3<f32>) -> bool {
    let h0 = raster_project(cam, p0);
    let h1 = raster_project(cam, p1);
    let h2 = raster_project(cam, p2);
    raster_set_edge(0u, h0, h1, ids.x, ids.y);
    raster_set_edge(1u, h1, h2, ids.y, ids.z);
    raster_set_edge(2u, h2, h0, ids.z, ids.x);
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
        // Reaches behind the eye: the whole image, the edge functions clip.
        raster_box = vec4<u32>(0u, cam.width - 1u, 0u, cam.height - 1u);
    }
    return true;
}

/// The inside test of edge `k` at (x, y): F = −E, top-left rule on ties (twin:
/// `inside_edge`).
fn raster_inside_edge(k: u32, x: f32, y: f32) -> bool {
    let abc = raster_edges[k];
    let e = abc.x * x + abc.y * y + abc.z;
    var f = -e;
    var fa = -abc.x;
    var fb = -abc.y;
    if raster_flip[k] {
        f = e;
        fa = abc.x;
        fb = abc.y;
    }
    return f > 0.0 || (f == 0.0 && (fa > 0.0 || (fa == 0.0 && fb > 0.0)));
}

/// Whether the set-up face covers pixel (i, j)'s centre.
fn raster_covers(i: u32, j: u32) -> bool {
    let x = f32(i) + 0.5;
    let y = f32(j) + 0.5;
    return raster_inside_edge(0u, x, y) && raster_inside_edge(1u, x, y)
        && raster_inside_edge(2u, x, y);
}

/// The ray parameter where pixel (i, j)'s ray meets `plane` (twin: `entry_t` with
/// `pixel_ray`); 0 for a ray parallel to it.
fn raster_entry_t(cam: Camera, plane: vec4<f32>, i: u32, j: u32) -> f32 {
    let x = 2.0 * (f32(i) + 0.5) / f32(cam.width) - 1.0;
    let y = 1.0 - 2.0 * (f32(j) + 0.5) / f32(cam.height);
    var origin: vec3<f32>;
    var dir: vec3<f32>;
    if cam.mode == MODE_ORTHOGRAPHIC {
        let h = cam.parallel_scale;
        origin = cam.origin + cam.right * (x * h * cam.aspect) + cam.up * (y * h);
        dir = cam.forward;
    } else {
        let tan = cam.tan_half;
        let d = cam.forward + cam.right * (x * tan * cam.aspect) + cam.up * (y * tan);
        // glam's normalize: times the reciprocal of the length.
        dir = d * (1.0 / sqrt(raster_dot(d, d)));
        origin = cam.origin;
    }
    let n = plane.xyz;
    let denom = raster_dot(n, dir);
    if denom == 0.0 {
        return 0.0;
    }
    return (plane.w - raster_dot(n, origin)) / denom;
}
