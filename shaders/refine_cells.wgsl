//! Adaptive refinement, the first half of the decision (src/gpu/refine.rs; twin
//! src/film/refine.rs `cell_words`): per anchor cell — the square between the anchors
//! (i, j) and (i + 2, j + 2), i and j even — whether a pixel inside may be interpolated
//! from its corners, as a word refine_decide.wgsl compares with the pixel's own entry
//! count. One invocation per cell, computed once for the (up to five) pixels it serves.

//!include common.wgsl
//!include refine_common.wgsl

@group(0) @binding(0) var<uniform> refine: RefineParams;
/// The entry lists' offsets (one window: pixel p has offsets[p + 1] − offsets[p]).
@group(0) @binding(1) var<storage, read> offsets: array<u32>;
@group(0) @binding(2) var<storage, read> depth: array<f32>;
/// Out, per cell (column i / 2, row j / 2, (width + 1) / 2 cells a row): the corners'
/// common entry count where the cell may be interpolated, REFINE_NO_CELL where not.
@group(0) @binding(3) var<storage, read_write> cells: array<u32>;
/// The march's image after the anchors' march (only the anchors are read).
@group(0) @binding(4) var<storage, read> rgba: array<vec4<f32>>;

/// A cell no pixel may be interpolated in.
const REFINE_NO_CELL: u32 = 0xffffffffu;

fn rgba_at(i: u32, j: u32) -> vec4<f32> {
    return rgba[j * refine.width + i];
}

/// The error of linear interpolation halfway between anchors b and c, estimated from
/// the anchors a, b, c, d two pixels apart on one line: the cubic through them differs
/// from the line through b and c at the midpoint by (a − b − c + d) / 16.
fn midpoint_error(a: vec4<f32>, b: vec4<f32>, c: vec4<f32>, d: vec4<f32>) -> vec4<f32> {
    return abs(((a - b) - (c - d)) * 0.0625);
}

fn largest(v: vec4<f32>) -> f32 {
    return max(max(v.x, v.y), max(v.z, v.w));
}

fn has_depth(i: u32, j: u32) -> bool {
    return depth[j * refine.width + i] < REFINE_NO_DEPTH;
}

/// Whether pixels in the anchor cell with corners (i, j) and (i + 2, j + 2) may be
/// interpolated (if their rays have the corners' `n` candidate entries): the corners'
/// rays have the same count and agree on whether anything was hit, and the estimated
/// error along x (its two rows) plus along y (its two columns) is at most
/// `refine.error` in every channel. A cell without anchors two further out on every
/// side never may.
fn cell_ok(i: u32, j: u32, n: u32) -> bool {
    let inside_x = i >= 2u && i + 4u < refine.width;
    let inside_y = j >= 2u && j + 4u < refine.height;
    if !(inside_x && inside_y) {
        return false;
    }
    let same_entries = entries_at(i + 2u, j) == n
        && entries_at(i, j + 2u) == n && entries_at(i + 2u, j + 2u) == n;
    let hit = has_depth(i, j);
    let same_hit = has_depth(i + 2u, j) == hit && has_depth(i, j + 2u) == hit
        && has_depth(i + 2u, j + 2u) == hit;
    if !(same_entries && same_hit) {
        return false;
    }
    let a00 = rgba_at(i, j);
    let a10 = rgba_at(i + 2u, j);
    let a01 = rgba_at(i, j + 2u);
    let a11 = rgba_at(i + 2u, j + 2u);
    let ex = max(
        midpoint_error(rgba_at(i - 2u, j), a00, a10, rgba_at(i + 4u, j)),
        midpoint_error(rgba_at(i - 2u, j + 2u), a01, a11, rgba_at(i + 4u, j + 2u)),
    );
    let ey = max(
        midpoint_error(rgba_at(i, j - 2u), a00, a01, rgba_at(i, j + 4u)),
        midpoint_error(rgba_at(i + 2u, j - 2u), a10, a11, rgba_at(i + 2u, j + 4u)),
    );
    return largest(ex + ey) <= refine.error;
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn main(@builtin(workgroup_id) wg: vec3<u32>, @builtin(local_invocation_index) lid: u32) {
    let c = block_index(wg, refine.workgroups_x) * WORKGROUP_SIZE + lid;
    let across = (refine.width + 1u) / 2u;
    if c >= across * ((refine.height + 1u) / 2u) {
        return;
    }
    let i = 2u * (c % across);
    let j = 2u * (c / across);
    let n = entries_at(i, j);
    cells[c] = select(REFINE_NO_CELL, n, cell_ok(i, j, n));
}
