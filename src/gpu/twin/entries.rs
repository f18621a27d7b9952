//! CPU twin of the raster stage: the visible exterior faces drawn into per-pixel entry
//! lists (face, t), in the count → prefix-sum → fill → sort layout the GPU uses, and the
//! perspective eye's tet (the one start that no face gives).
//!
//! **Projection.** Each vertex goes to homogeneous pixel coordinates `(X, Y, W)`: `W` its
//! depth along `forward` and `(X / W, Y / W)` its pixel position (column, row from the
//! top, pixel centres at `k + ½`); orthographic `W = 1`. The edge function of the edge
//! `P → Q` at pixel `(x, y)` is `E = det[P; Q; (x, y, 1)] = A x + B y + C` (Olano & Greer
//! 1997): it needs no clipping, so a face that reaches behind a perspective eye is drawn
//! exactly where rays in front of the eye cross it, and nothing is culled at `near`.
//! A face's three edge functions are oriented by the sign of `det[h0; h1; h2]` (negative
//! for a face that faces the camera, positive for one drawn from the edge-on band of the
//! visible-face pass), so that `F ≥ 0` on all three is inside, in either winding.
//!
//! **Watertightness: the raster proposes, the march decides.** Which face a ray enters
//! the mesh by is decided in one place only: the march's Plücker edge signs
//! (`plucker.rs`; march.rs `enters_through`), the same bits that decide every tet-to-tet
//! step. A shared edge gets one sign, from one canonical evaluation, in every face and
//! tet that has it, so of two boundary faces across an edge at most one can be entered,
//! and a ray that crosses the boundary near their edge is entered by the one its signs
//! say — the face the march then steps out of is the same bit for bit. The raster only
//! has to propose a superset: a pixel centre is a *candidate* of a face when
//! `F ≥ −K` on each edge, where the margin `K` bounds everything by which the two
//! computations can differ:
//! - `ρ · side_error_bound(max(|a|, |b|), |b − a|)`: the Plücker value's f32 error for the edge, scaled
//!   to edge-function units by `ρ = |F| / |π|` at most over the image
//!   (`CameraUniform::raster_rho`: `half_w · half_h · |d0| / (T² · aspect)`, `T` the
//!   parallel scale or tan of half the view angle);
//! - `RASTER_ERROR_ULPS · u · |det|`: the raster's own rounding, its projected vertices'
//!   included, bounded by the same determinant in absolute values (each homogeneous
//!   component taken as `|x| + |w| · s`, `s` the image's larger side);
//!
//! and, since an acute corner lets those half-planes reach far past a thin projected face
//! (an edge-on facet of the forebody's cavity proposed itself 0.3 px away, and 1,119 of
//! them met at one pixel of a 65² axis view), no edge's side value, evaluated as the
//! march does, may exceed twice its error bound ([`signs_allow`]): both evaluations lie
//! within the bound of the exact value, so such an edge is positive for the march too.
//!
//! A candidate the signs do not take is skipped by the march (a few per face edge);
//! no top-left rule is needed, since no centre has to be given to exactly one face here.
//! Before this rule the raster decided entries by its own top-left rule, and rays that
//! graze the forebody's cavity lost their re-entry (stress case `fb-axis-x-256`).
//!
//! **Entry depth.** `t` is recomputed from the pixel's ray and the face's plane, not
//! interpolated; each pixel's entries are sorted by `t`, ties by face id.
//!
//! **Starts inside the mesh.** Faces are drawn at every depth (orthographic) or every
//! depth in front of the eye (perspective), so every stretch of a ray through the mesh in
//! front of the eye has an entry, even where `near` cuts the mesh: the march walks from
//! an entry before `near` and integrates only from `t_near` (steps before `near` are
//! counted work, no point location at `near` is needed, on the GPU either). What no face
//! gives is the stretch from a perspective eye inside the mesh: its tet is found once per
//! frame ([`locate_eye`], brute force, here; [`EyeLocator`], the same answer through a
//! BVH, on the host for the GPU) and every ray starts there too, counted as an entry.

use super::plucker::side_error_bound;
use super::plucker::DecisionLine;
use super::{pixel_ray, v3};
use crate::gpu::layout::CameraUniform;
use crate::gpu::mesh_buffers::MeshArrays;
use glam::{Vec3, Vec3A};
use obvhs::aabb::Aabb;
use obvhs::bvh2::builder::build_bvh2;
use obvhs::bvh2::Bvh2;
use obvhs::BvhBuildParams;
use std::time::Duration;

/// One entry: an exterior face id (index into [`MeshArrays::exterior_faces`]) and the
/// ray parameter where the pixel's ray crosses the face's plane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Entry {
    pub face: u32,
    pub t: f32,
}

/// The entry lists of one frame as the GPU lays them out: per-pixel counts (pass 1), their
/// exclusive prefix sum (the 4-byte total is the one readback), then the entries of pixel
/// `p` at `entries[offsets[p] .. offsets[p] + counts[p]]` (pass 2), each list sorted.
#[derive(Debug, Clone, PartialEq)]
pub struct EntryLists {
    pub width: u32,
    pub height: u32,
    /// Pixel `p = j · width + i`.
    pub counts: Vec<u32>,
    pub offsets: Vec<u32>,
    pub total: u32,
    pub entries: Vec<Entry>,
}

impl EntryLists {
    /// The sorted entries of pixel (i, j), row j from the top.
    pub fn pixel(&self, i: u32, j: u32) -> &[Entry] {
        let p = (j * self.width + i) as usize;
        let start = self.offsets[p] as usize;
        &self.entries[start..start + self.counts[p] as usize]
    }
}

/// A vertex in homogeneous pixel coordinates `(X, Y, W)`.
pub fn project(camera: &CameraUniform, p: Vec3) -> [f32; 3] {
    // From the rebased plane's centre (CameraUniform::rebased): an eye far away in f32 is
    // off by its own rounding; the plane's centre and the shift are exact enough.
    let a = p - v3(camera.ray_base);
    let (f, r, u) = (v3(camera.forward), v3(camera.right), v3(camera.up));
    let (half_w, half_h) = (0.5 * camera.width as f32, 0.5 * camera.height as f32);
    if camera.is_orthographic() {
        let h = camera.parallel_scale;
        let x = (a.dot(r) / (h * camera.aspect) + 1.0) * half_w;
        let y = (1.0 - a.dot(u) / h) * half_h;
        [x, y, 1.0]
    } else {
        let w = a.dot(f) + camera.ray_shift;
        let tan = camera.tan_half;
        let x = (a.dot(r) / (tan * camera.aspect) + w) * half_w;
        let y = (w - a.dot(u) / tan) * half_h;
        [x, y, w]
    }
}

/// For tests and benches that judge pixels near edges: the lines `(A, B, C)` of exterior
/// face `face`'s three projected edges (v0→v1, v1→v2, v2→v0), in f64 from the f32
/// homogeneous vertices, and its vertex ids.
pub fn projected_edge_lines(
    camera: &CameraUniform,
    mesh: &MeshArrays,
    face: u32,
) -> ([u32; 3], [[f64; 3]; 3]) {
    let f = mesh.exterior_faces[face as usize];
    let ids = [f.v0, f.v1, f.v2];
    let h = ids.map(|v| project(camera, v3(mesh.points[v as usize])).map(f64::from));
    let line = |p: [f64; 3], q: [f64; 3]| {
        [
            p[1] * q[2] - p[2] * q[1],
            p[2] * q[0] - p[0] * q[2],
            p[0] * q[1] - p[1] * q[0],
        ]
    };
    (ids, [line(h[0], h[1]), line(h[1], h[2]), line(h[2], h[0])])
}

/// The distance in pixels from `(x, y)` to the line `(A, B, C)` (0 for a degenerate line).
pub fn line_distance(l: [f64; 3], x: f64, y: f64) -> f64 {
    let norm = l[0].hypot(l[1]);
    if norm == 0.0 {
        return 0.0;
    }
    (l[0] * x + l[1] * y + l[2]).abs() / norm
}

/// The smallest distance in pixels from `(x, y)` to a projected edge of the `visible`
/// exterior faces.
pub fn distance_to_projected_edges(
    camera: &CameraUniform,
    mesh: &MeshArrays,
    visible: &[u32],
    x: f64,
    y: f64,
) -> f64 {
    visible
        .iter()
        .flat_map(|&f| projected_edge_lines(camera, mesh, f).1)
        .map(|l| line_distance(l, x, y))
        .fold(f64::INFINITY, f64::min)
}

/// `(A, B, C)` of `E = det[P; Q; (x, y, 1)]`.
fn edge_coefficients(p: [f32; 3], q: [f32; 3]) -> [f32; 3] {
    [
        p[1] * q[2] - p[2] * q[1],
        p[2] * q[0] - p[0] * q[2],
        p[0] * q[1] - p[1] * q[0],
    ]
}

/// The factor of the unit roundoff in the raster's own error bound (shaders/raster_common.wgsl
/// `RASTER_ERROR_ULPS`): the edge function's rounding, its projected vertices' included,
/// is at most a few u times the same expression in absolute values.
pub const RASTER_ERROR_ULPS: f32 = 8.0;

/// A visible face ready to draw: per edge v0→v1, v1→v2, v2→v0 the oriented edge
/// function `F = a x + b y + c` (inside `F ≥ 0`) and its margin `K`, and the pixel bounds.
struct Raster {
    edges: [([f32; 3], f32); 3],
    /// The face's vertex ids and points, and per edge twice the side's error bound
    /// ([`signs_allow`]).
    ids: [u32; 3],
    points: [Vec3; 3],
    side_reach: [f32; 3],
    /// Inclusive pixel ranges (columns, rows).
    cols: (u32, u32),
    rows: (u32, u32),
}

/// |p|, summed in the shaders' order.
pub fn norm(p: Vec3) -> f32 {
    (p.x * p.x + p.y * p.y + p.z * p.z).sqrt()
}

/// `|x| + |w| · s` per homogeneous component: a bound on its magnitude and on what its
/// rounding is relative to (the projection's terms cancel near the image's middle).
fn magnitudes(h: [f32; 3], s: f32) -> [f32; 3] {
    [
        h[0].abs() + h[2].abs() * s,
        h[1].abs() + h[2].abs() * s,
        h[2].abs(),
    ]
}

/// The candidate margin of the edge P → Q in edge-function units (see the module notes):
/// the Plücker side's error bound scaled by ρ, plus the raster's own.
fn edge_margin(camera: &CameraUniform, p: [f32; 3], q: [f32; 3], a: Vec3, b: Vec3) -> f32 {
    let s = camera.width.max(camera.height) as f32;
    let mp = magnitudes(p, s);
    let mq = magnitudes(q, s);
    // det[P; Q; (x, y, 1)] in absolute values, |x|, |y| ≤ s.
    let abs_det = s * (mp[1] * mq[2] + mp[2] * mq[1])
        + s * (mp[2] * mq[0] + mp[0] * mq[2])
        + (mp[0] * mq[1] + mp[1] * mq[0]);
    camera.raster_rho * edge_side_bound(camera, a, b) + RASTER_ERROR_ULPS * 5.960_464_5e-8 * abs_det
}

/// The Plücker side's error bound of the edge a → b.
fn edge_side_bound(camera: &CameraUniform, a: Vec3, b: Vec3) -> f32 {
    side_error_bound(camera.origin_bound, norm(a).max(norm(b)), norm(b - a))
}

/// The side of the edge p → q (ids ip, iq) as the march evaluates it
/// (`plucker::edge_side`'s value, along the smaller id first), turned to p → q.
fn directed_side(line: &DecisionLine, p: Vec3, q: Vec3, ip: u32, iq: u32) -> f32 {
    let (a, b) = if ip < iq { (p, q) } else { (q, p) };
    let v = line.dir.dot((a - line.origin).cross(b - a));
    if ip < iq {
        v
    } else {
        -v
    }
}

/// Whether the march's signs could enter the face along pixel (i, j)'s ray: no edge, in
/// the face's outward order, has a side value above twice its error bound (the march's
/// value and this one are both within the bound of the exact one, so such an edge is
/// positive for the march too, and entering needs all three negative). It cuts the
/// margin's reach beyond the acute corners of thin projected faces (GPU:
/// raster_common.wgsl `raster_signs_allow`).
fn signs_allow(camera: &CameraUniform, raster: &Raster, i: u32, j: u32) -> bool {
    let line = pixel_ray(camera, i, j).decision_line();
    (0..3).all(|k| {
        let l = (k + 1) % 3;
        directed_side(
            &line,
            raster.points[k],
            raster.points[l],
            raster.ids[k],
            raster.ids[l],
        ) <= raster.side_reach[k]
    })
}

fn setup(camera: &CameraUniform, mesh: &MeshArrays, face: u32) -> Option<Raster> {
    let f = mesh.exterior_faces[face as usize];
    let ids = [f.v0, f.v1, f.v2];
    let p = ids.map(|v| v3(mesh.points[v as usize]));
    let h = p.map(|q| project(camera, q));
    // E of each edge in its direction, from the canonical (smaller id first) coefficients.
    let directed = [0usize, 1, 2].map(|k| {
        let (i, j) = (k, (k + 1) % 3);
        if ids[i] < ids[j] {
            edge_coefficients(h[i], h[j])
        } else {
            edge_coefficients(h[j], h[i]).map(|c| -c)
        }
    });
    // det[h0; h1; h2] = E(v0→v1) at h2: negative for a face that faces the camera.
    let [a, b, c] = directed[0];
    let det = a * h[2][0] + b * h[2][1] + c * h[2][2];
    let sign = if det > 0.0 { 1.0 } else { -1.0 };
    let edges = [0usize, 1, 2].map(|k| {
        let (i, j) = (k, (k + 1) % 3);
        (
            directed[k].map(|c| sign * c),
            edge_margin(camera, h[i], h[j], p[i], p[j]),
        )
    });
    let (w, hgt) = (camera.width, camera.height);
    if w == 0 || hgt == 0 {
        return None;
    }
    let (cols, rows) = if h.iter().all(|p| p[2] > 0.0) {
        let xs = h.map(|p| p[0] / p[2]);
        let ys = h.map(|p| p[1] / p[2]);
        // One pixel of margin (beyond any edge margin that matters): the edge functions
        // decide, the box only bounds the loop.
        let range = |v: [f32; 3], n: u32| -> Option<(u32, u32)> {
            let lo = (v[0].min(v[1]).min(v[2]) - 1.5).ceil().max(0.0);
            let hi = (v[0].max(v[1]).max(v[2]) + 0.5).floor().min(n as f32 - 1.0);
            (lo <= hi).then_some((lo as u32, hi as u32))
        };
        (range(xs, w)?, range(ys, hgt)?)
    } else {
        // Reaches behind the eye: its projection is unbounded, so the box is where the
        // image meets the edges' half-planes.
        clipped_box(&edges, w, hgt)?
    };
    // Only the rows cast (a rank's share of a part's rows).
    let rows = (
        rows.0.max(camera.row_begin),
        rows.1.min(camera.row_end.checked_sub(1)?),
    );
    if rows.0 > rows.1 {
        return None;
    }
    let side_reach = [0usize, 1, 2].map(|k| 2.0 * edge_side_bound(camera, p[k], p[(k + 1) % 3]));
    Some(Raster {
        edges,
        ids,
        points: p,
        side_reach,
        cols,
        rows,
    })
}

/// The loop's box for a face that reaches behind the eye (raster_common.wgsl
/// `raster_clipped_box`): the image rectangle, one pixel larger each way, clipped
/// (Sutherland–Hodgman) by the three edge half-planes `F ≥ −K`, each relaxed by one
/// pixel's change of F more, so that rounding in the clip cannot lose a pixel centre
/// that [`covers`] passes; inclusive (columns, rows), `None` when nothing is left.
/// Without it such a face, often one far to the side of an eye inside the mesh, tested
/// every pixel of the image.
fn clipped_box(edges: &[([f32; 3], f32); 3], w: u32, h: u32) -> Option<((u32, u32), (u32, u32))> {
    let (wf, hf) = (w as f32, h as f32);
    let mut poly = [[0.0f32; 2]; 8];
    poly[..4].copy_from_slice(&[
        [-0.5, -0.5],
        [wf + 0.5, -0.5],
        [wf + 0.5, hf + 0.5],
        [-0.5, hf + 0.5],
    ]);
    let mut n = 4;
    for &([a, b, c], k) in edges {
        let relax = k + a.abs() + b.abs();
        let f = |v: [f32; 2]| a * v[0] + b * v[1] + c + relax;
        let mut out = [[0.0f32; 2]; 8];
        let mut m = 0;
        for i in 0..n {
            let (p, q) = (poly[i], poly[(i + 1) % n]);
            let (fp, fq) = (f(p), f(q));
            if fp >= 0.0 {
                out[m] = p;
                m += 1;
            }
            if (fp >= 0.0) != (fq >= 0.0) {
                let s = fp / (fp - fq);
                out[m] = [p[0] + (q[0] - p[0]) * s, p[1] + (q[1] - p[1]) * s];
                m += 1;
            }
        }
        poly = out;
        n = m;
        if n == 0 {
            return None;
        }
    }
    let mut lo = [f32::MAX; 2];
    let mut hi = [f32::MIN; 2];
    for v in &poly[..n] {
        for axis in 0..2 {
            lo[axis] = lo[axis].min(v[axis]);
            hi[axis] = hi[axis].max(v[axis]);
        }
    }
    // As `setup`'s `range`: one pixel of margin, clamped to the image.
    let range = |lo: f32, hi: f32, n: f32| -> Option<(u32, u32)> {
        let lo = (lo - 1.5).ceil().max(0.0);
        let hi = (hi + 0.5).floor().min(n - 1.0);
        (lo <= hi).then_some((lo as u32, hi as u32))
    };
    Some((range(lo[0], hi[0], wf)?, range(lo[1], hi[1], hf)?))
}

/// Whether the pixel centre (x, y) is a candidate of the face: `F ≥ −K` on all three edges.
fn covers(raster: &Raster, x: f32, y: f32) -> bool {
    raster
        .edges
        .iter()
        .all(|&([a, b, c], k)| a * x + b * y + c >= -k)
}

/// Calls `hit(pixel)` for each pixel centre that is a candidate of the face.
fn draw(camera: &CameraUniform, raster: &Raster, mut hit: impl FnMut(usize)) {
    let width = camera.width;
    for j in raster.rows.0..=raster.rows.1 {
        let y = j as f32 + 0.5;
        for i in raster.cols.0..=raster.cols.1 {
            let x = i as f32 + 0.5;
            if covers(raster, x, y) && signs_allow(camera, raster, i, j) {
                hit((j * width + i) as usize);
            }
        }
    }
}

/// The outward plane of a face with vertex ids `ids` at `p` (counter-clockwise seen from
/// outside): (unit normal, n · p), the normal 0 for a face of no area; computed with the
/// vertices in ascending id order and negated when the face runs the other way round,
/// so that the two sides of a face get exact negations of one plane. The twin of
/// shaders/common.wgsl `face_plane` (the same operations in the same order), the one
/// face plane of the raster and the visible-face pass: derived from the vertices they
/// load, so that no per-tet plane array is kept.
pub fn face_plane(ids: [u32; 3], p: [Vec3; 3]) -> [f32; 4] {
    let (mut ids, mut p, mut flipped) = (ids, p, false);
    for (i, j) in [(0, 1), (1, 2), (0, 1)] {
        if ids[i] > ids[j] {
            ids.swap(i, j);
            p.swap(i, j);
            flipped = !flipped;
        }
    }
    let [a, b, c] = p;
    let (e1, e2) = (b - a, c - a);
    let x = Vec3::new(
        e1.y * e2.z - e2.y * e1.z,
        e1.z * e2.x - e2.z * e1.x,
        e1.x * e2.y - e2.x * e1.y,
    );
    let len = (x.x * x.x + x.y * x.y + x.z * x.z).sqrt();
    let n = if len > 0.0 { x / len } else { Vec3::ZERO };
    let plane = [n.x, n.y, n.z, n.x * a.x + n.y * a.y + n.z * a.z];
    if flipped {
        plane.map(|v| -v)
    } else {
        plane
    }
}

/// The ray parameter where pixel (i, j)'s ray meets the plane of exterior face `face`.
pub fn entry_t(camera: &CameraUniform, mesh: &MeshArrays, face: u32, i: u32, j: u32) -> f32 {
    let ray = pixel_ray(camera, i, j);
    let f = mesh.exterior_faces[face as usize];
    let p = [f.v0, f.v1, f.v2].map(|v| v3(mesh.points[v as usize]));
    let plane = face_plane([f.v0, f.v1, f.v2], p);
    let n = Vec3::new(plane[0], plane[1], plane[2]);
    let denom = n.dot(ray.dir);
    if denom == 0.0 {
        return in_plane_t(ray.origin, ray.dir, n, p);
    }
    (plane[3] - n.dot(ray.origin)) / denom
}

/// The entry t of a ray parallel to a face's plane (so lying in it, where the signs enter
/// the face): where the ray comes into the triangle `p` within the plane, the start of
/// line ∩ triangle. The plane gives no t there, and 0 (the rebased plane) would start the
/// stretch before the mesh. In the mesh whole, the tet across such a face was entered
/// from a face across the same edge, whose crossing lies on that edge at this t, so a
/// part entered through a cut face that holds the ray starts where the part before it
/// stopped. GPU: `raster_in_plane_t`.
fn in_plane_t(o: Vec3, d: Vec3, n: Vec3, p: [Vec3; 3]) -> f32 {
    // In the plane, across the ray.
    let w = n.cross(d);
    let mut best = f32::MAX;
    let mut hit = false;
    for k in 0..3 {
        let (a, b) = (p[k], p[(k + 1) % 3]);
        let (ta, tb) = ((a - o).dot(d), (b - o).dot(d));
        let (wa, wb) = ((a - o).dot(w), (b - o).dot(w));
        if (wa <= 0.0 && wb >= 0.0) || (wa >= 0.0 && wb <= 0.0) {
            let t = if wa != wb {
                ta + (tb - ta) * (wa / (wa - wb))
            } else {
                ta.min(tb)
            };
            best = best.min(t);
            hit = true;
        }
    }
    if !hit {
        // Rounding put the triangle beside the line: its nearest t.
        best = p.iter().map(|q| (*q - o).dot(d)).fold(f32::MAX, f32::min);
    }
    best
}

/// Draws the `visible` faces (ascending ids, as the selection pass writes them) into
/// entry lists: count, scan, fill, then each pixel's list sorted by (t, face).
pub fn rasterize(camera: &CameraUniform, mesh: &MeshArrays, visible: &[u32]) -> EntryLists {
    let (width, height) = (camera.width, camera.height);
    let pixels = width as usize * height as usize;
    let rasters: Vec<(u32, Raster)> = visible
        .iter()
        .filter_map(|&f| setup(camera, mesh, f).map(|r| (f, r)))
        .collect();
    // Pass 1: counts.
    let mut counts = vec![0u32; pixels];
    for (_, r) in &rasters {
        draw(camera, r, |p| counts[p] += 1);
    }
    // The scan.
    let mut offsets = Vec::with_capacity(pixels);
    let mut total = 0u32;
    for &c in &counts {
        offsets.push(total);
        total += c;
    }
    // Pass 2: fill through per-pixel cursors (the GPU's atomics), then sort each list.
    let mut cursor = offsets.clone();
    let mut entries = vec![Entry { face: 0, t: 0.0 }; total as usize];
    for (face, r) in &rasters {
        draw(camera, r, |p| {
            let (i, j) = (p as u32 % width, p as u32 / width);
            entries[cursor[p] as usize] = Entry {
                face: *face,
                t: entry_t(camera, mesh, *face, i, j),
            };
            cursor[p] += 1;
        });
    }
    for p in 0..pixels {
        let list = &mut entries[offsets[p] as usize..(offsets[p] + counts[p]) as usize];
        // Insertion sort, as a thread sorts its short list on the GPU.
        for k in 1..list.len() {
            let mut m = k;
            while m > 0 && before(list[m], list[m - 1]) {
                list.swap(m, m - 1);
                m -= 1;
            }
        }
    }
    EntryLists {
        width,
        height,
        counts,
        offsets,
        total,
        entries,
    }
}

/// The entry order: by t, ties by face id.
fn before(a: Entry, b: Entry) -> bool {
    match a.t.total_cmp(&b.t) {
        std::cmp::Ordering::Less => true,
        std::cmp::Ordering::Equal => a.face < b.face,
        std::cmp::Ordering::Greater => false,
    }
}

/// The tet a perspective eye lies in, and the field there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EyeStart {
    pub tet: u32,
    pub s: f32,
}

/// How far outside its tet (in barycentric weight) an eye on a face may round to.
const EYE_TOLERANCE: f32 = 1e-6;

/// Tet `t`'s first vertex, its edges from there and their determinant (6 × its volume
/// in f32, positive for a tet in the right sense).
#[inline]
fn tet_edges(mesh: &MeshArrays, t: usize) -> (Vec3, [Vec3; 3], f32) {
    let p = mesh.tets[t].map(|v| v3(mesh.points[v as usize]));
    let a = [p[1] - p[0], p[2] - p[0], p[3] - p[0]];
    (p[0], a, det(a[0], a[1], a[2]))
}

#[inline]
fn det(p: Vec3, q: Vec3, r: Vec3) -> f32 {
    p.dot(q.cross(r))
}

/// The smallest barycentric weight of `eye` in tet `t` and all four, or `None` for a
/// flat, inverted or NaN tet. One formula for the brute force and the BVH, so that they
/// agree bit for bit. Cramer's rule on the edges from vertex 0: the weights' rounding
/// grows only linearly with the eye's distance. (Volumes of the tet with each vertex
/// replaced by the eye, from eye-relative vertices, grow cubically: an eye 16 forebody
/// sizes away found tets with exact weights ~−10⁴.)
#[inline]
fn eye_weights(mesh: &MeshArrays, t: usize, eye: Vec3) -> Option<(f32, [f32; 4])> {
    let (p0, a, volume) = tet_edges(mesh, t);
    if volume.is_nan() || volume <= 0.0 {
        return None;
    }
    let e = eye - p0;
    let (w1, w2, w3) = (det(e, a[1], a[2]), det(a[0], e, a[2]), det(a[0], a[1], e));
    let w = [volume - w1 - w2 - w3, w1, w2, w3];
    let lambda = w.map(|x| x / volume);
    // A NaN or infinite eye: `f32::min` would skip the NaN weights.
    if lambda.iter().any(|l| l.is_nan()) {
        return None;
    }
    let min = lambda.iter().copied().fold(f32::INFINITY, f32::min);
    Some((min, lambda))
}

/// The best candidate so far: largest smallest weight, ties to the lowest tet (what a
/// scan in tet order keeps).
type EyeBest = Option<(f32, u32, [f32; 4])>;

#[inline]
fn consider(best: &mut EyeBest, mesh: &MeshArrays, t: u32, eye: Vec3) {
    let Some((min, lambda)) = eye_weights(mesh, t as usize, eye) else {
        return;
    };
    if best.is_none_or(|(m, bt, _)| min > m || (min == m && t < bt)) {
        *best = Some((min, t, lambda));
    }
}

/// The start of the best candidate, when it is within [`EYE_TOLERANCE`].
fn eye_start(mesh: &MeshArrays, best: EyeBest) -> Option<EyeStart> {
    let (min, tet, lambda) = best?;
    if min < -EYE_TOLERANCE {
        return None;
    }
    let lambda = lambda.map(|l| l.max(0.0));
    let sum: f32 = lambda.iter().sum();
    let ids = mesh.tets[tet as usize];
    let s = (0..4)
        .map(|k| lambda[k] * mesh.scalars[ids[k] as usize])
        .sum::<f32>()
        / sum;
    Some(EyeStart { tet, s })
}

/// The tet containing the eye `eye` (mesh-local), if any: the tet whose smallest
/// barycentric weight is largest, taken when that weight is ≥ −[`EYE_TOLERANCE`]. Brute
/// force over every tet: the oracle of [`EyeLocator`], which the renderer uses.
pub fn locate_eye(mesh: &MeshArrays, eye: Vec3) -> Option<EyeStart> {
    let mut best = None;
    for t in 0..mesh.tets.len() {
        consider(&mut best, mesh, t as u32, eye);
    }
    eye_start(mesh, best)
}

/// Tets with 6V below this × extent³ get no box: their weights' rounding (∝ 1/6V) is
/// too large to bound by a pad, so [`EyeLocator`] tests them at every query (61 of the
/// forebody's 263,035).
const EYE_FLAT: f32 = 1e-3;

/// Outward padding of a tet's box, relative to its largest extent. Exact weights all
/// ≥ −ε put the eye within 3ε · extent of the box, and one x · extent outside has an
/// exact weight ≤ −x/3 (p − lo = Σ λ_k (v_k − lo), at most three λ_k < 0). The f32
/// weights of a tet with 6V ≥ [`EYE_FLAT`] · extent³ are off by at most ~7e-3 · (1 + x)
/// (w₀ sums three determinants, each within ~7 ulps of |eye − v₀| · 3 extent², over 6V),
/// so an eye outside the padded box keeps a computed weight < −[`EYE_TOLERANCE`] once
/// x/3 > 1e-6 + 7e-3 (1 + x): x > 0.021. Over twice that; the query stays local.
const EYE_PAD_TET: f32 = 0.05;

/// Outward padding relative to the coordinate, for the f32 rounding of the edges, of
/// the eye's offset and of the padded box itself (8 to 16 ulps).
const EYE_PAD_COORD: f32 = 1e-6;

/// Point location of a perspective eye through a BVH over the tets' boxes, built once
/// (view-independent): [`locate_eye`]'s answer bit for bit, from only the tets whose
/// padded boxes contain the eye (and their leaf mates) and the few flat ones.
pub struct EyeLocator {
    bvh: Option<Bvh2>,
    /// The tet of each BVH primitive.
    boxed: Vec<u32>,
    /// Tets tested at every query (see [`EYE_FLAT`]).
    flat: Vec<u32>,
}

impl EyeLocator {
    pub fn new(mesh: &MeshArrays) -> Self {
        let mut boxed = Vec::new();
        let mut boxes = Vec::new();
        let mut flat = Vec::new();
        for t in 0..mesh.tets.len() {
            let (_, _, volume) = tet_edges(mesh, t);
            // Inverted, flat or NaN: `eye_weights` never takes it, whatever the eye.
            if volume.is_nan() || volume <= 0.0 {
                continue;
            }
            let p = mesh.tets[t].map(|v| v3(mesh.points[v as usize]));
            let lo = p[0].min(p[1]).min(p[2]).min(p[3]);
            let hi = p[0].max(p[1]).max(p[2]).max(p[3]);
            let extent = (hi - lo).max_element();
            if volume < EYE_FLAT * extent * extent * extent {
                flat.push(t as u32);
                continue;
            }
            let pad = EYE_PAD_TET * extent + EYE_PAD_COORD * lo.abs().max(hi.abs());
            boxed.push(t as u32);
            boxes.push(Aabb::new(Vec3A::from(lo - pad), Vec3A::from(hi + pad)));
        }
        let bvh = (!boxes.is_empty()).then(|| {
            build_bvh2(
                &boxes,
                BvhBuildParams::fast_build(),
                &mut Duration::default(),
            )
        });
        Self { bvh, boxed, flat }
    }

    /// [`locate_eye`]'s answer for `eye` (mesh-local).
    pub fn locate(&self, mesh: &MeshArrays, eye: Vec3) -> Option<EyeStart> {
        self.locate_counting(mesh, eye).0
    }

    /// [`EyeLocator::locate`] and the number of tets whose weights it computed.
    pub fn locate_counting(&self, mesh: &MeshArrays, eye: Vec3) -> (Option<EyeStart>, usize) {
        let mut best = None;
        for &t in &self.flat {
            consider(&mut best, mesh, t, eye);
        }
        let mut tested = self.flat.len();
        if let Some(bvh) = &self.bvh {
            // Depth-first over the nodes whose boxes contain the eye (f32 comparisons:
            // exact, no rounding in the query).
            let point = Vec3A::from(eye);
            let mut stack = vec![0u32];
            while let Some(index) = stack.pop() {
                let node = &bvh.nodes[index as usize];
                if !node.aabb().contains_point(point) {
                    continue;
                }
                if node.is_leaf() {
                    let first = node.first_index as usize;
                    let prims = &bvh.primitive_indices[first..first + node.prim_count as usize];
                    for &prim in prims {
                        consider(&mut best, mesh, self.boxed[prim as usize], eye);
                    }
                    tested += prims.len();
                } else {
                    stack.push(node.first_index);
                    stack.push(node.first_index + 1);
                }
            }
        }
        (eye_start(mesh, best), tested)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every pixel centre that all three half-planes pass lies in the clipped box, and
    /// an empty box means none passes: for random half-planes (faces reaching behind
    /// the eye give any), some nearly parallel to an image side, some slivers.
    #[test]
    fn the_clipped_box_holds_every_pixel_the_edges_pass() {
        let (w, h) = (37u32, 23u32);
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut uniform = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f32 / (1u64 << 53) as f32 * 2.0 - 1.0
        };
        let (mut empty, mut tight) = (0, 0);
        for trial in 0..4000 {
            let edges: [([f32; 3], f32); 3] = std::array::from_fn(|k| {
                let (a, b) = (
                    uniform(),
                    uniform() * if trial % 7 == k { 1e-4 } else { 1.0 },
                );
                // Lines through the image or near it, some margins zero.
                let (x, y) = (uniform() * w as f32, uniform() * h as f32);
                let margin = if trial % 3 == 0 {
                    0.0
                } else {
                    uniform().abs() * 0.1
                };
                ([a, b, -(a * x + b * y)], margin)
            });
            let boxed = clipped_box(&edges, w, h);
            let mut passed = 0;
            for j in 0..h {
                for i in 0..w {
                    let (x, y) = (i as f32 + 0.5, j as f32 + 0.5);
                    if edges.iter().all(|&([a, b, c], k)| a * x + b * y + c >= -k) {
                        passed += 1;
                        let ((c0, c1), (r0, r1)) = boxed.unwrap_or_else(|| {
                            panic!("trial {trial}: ({i}, {j}) passes, the box is empty")
                        });
                        assert!(
                            (c0..=c1).contains(&i) && (r0..=r1).contains(&j),
                            "trial {trial}"
                        );
                    }
                }
            }
            match boxed {
                None => empty += 1,
                Some(((c0, c1), (r0, r1))) => {
                    tight += usize::from(((c1 - c0 + 1) * (r1 - r0 + 1)) < w * h && passed > 0)
                }
            }
        }
        // The clip does cut: boxes come out empty or smaller than the image.
        assert!(empty > 100 && tight > 100, "empty {empty}, tight {tight}");
    }
}
