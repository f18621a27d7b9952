//! Adaptive refinement, the decision (src/gpu/refine.rs; twin src/film/refine.rs
//! `refine`): after the march of the anchors (the pixels at even column and row), every
//! other pixel either takes the interpolation of its two or four anchors — where every
//! anchor cell it touches allows it (refine_cells.wgsl) for a ray with its entry count —
//! or is appended to the list the second march marches. One invocation per pixel.

//!include common.wgsl
//!include refine_common.wgsl

@group(0) @binding(0) var<uniform> refine: RefineParams;
/// The entry lists' offsets (one window: pixel p has offsets[p + 1] − offsets[p]).
@group(0) @binding(1) var<storage, read> offsets: array<u32>;
/// The march's image: the anchors' values in, the interpolated pixels' out.
@group(0) @binding(2) var<storage, read_write> rgba: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read_write> depth: array<f32>;
/// [0] pixels listed, [1] pixels interpolated, then the listed pixels.
@group(0) @binding(4) var<storage, read_write> list: array<atomic<u32>>;
/// refine_cells.wgsl's word per anchor cell.
@group(0) @binding(5) var<storage, read> cells: array<u32>;


/// Whether the cell whose top-left anchor is (i, j) allows a ray with `n` entries
/// (i, j even; false for the cells left of column 0 or above row 0, whose index wraps).
fn cell_allows(i: u32, j: u32, n: u32) -> bool {
    if i >= refine.width || j >= refine.height {
        return false;
    }
    return cells[(j / 2u) * ((refine.width + 1u) / 2u) + i / 2u] == n;
}

/// This workgroup's listed pixels, and where they go in the list.
var<workgroup> listed_here: atomic<u32>;
var<workgroup> listed_base: u32;

/// Whether pixel p (not an anchor) is marched later; if not, writes its interpolation.
fn decide(p: u32) -> bool {
    let w = refine.width;
    let i = p % w;
    let j = p / w;
    let odd_i = (i & 1u) == 1u;
    let odd_j = (j & 1u) == 1u;
    // Its anchors: columns i0 ≤ i ≤ i1, rows j0 ≤ j ≤ j1 (i0 = i1 on an even column);
    // the cells it touches: both beside an edge between two anchors, one around it
    // between four.
    let i0 = select(i, i - 1u, odd_i);
    let i1 = select(i, i + 1u, odd_i);
    let j0 = select(j, j - 1u, odd_j);
    let j1 = select(j, j + 1u, odd_j);
    let n = entries_at(i, j);
    var ok = false;
    if odd_i && odd_j {
        ok = cell_allows(i0, j0, n);
    } else if odd_i {
        ok = cell_allows(i0, j - 2u, n) && cell_allows(i0, j, n);
    } else {
        ok = cell_allows(i - 2u, j0, n) && cell_allows(i, j0, n);
    }
    if !ok {
        return true;
    }
    // The mean of the two (or four, in pairs) anchors: bilinear at the midpoint.
    let a00 = rgba[j0 * w + i0];
    let a10 = rgba[j0 * w + i1];
    let a01 = rgba[j1 * w + i0];
    let a11 = rgba[j1 * w + i1];
    rgba[p] = ((a00 + a10) + (a01 + a11)) * 0.25;
    let d00 = depth[j0 * w + i0];
    let d10 = depth[j0 * w + i1];
    let d01 = depth[j1 * w + i0];
    let d11 = depth[j1 * w + i1];
    depth[p] = select(REFINE_NO_DEPTH, ((d00 + d10) + (d01 + d11)) * 0.25, d00 < REFINE_NO_DEPTH);
    return false;
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn main(@builtin(workgroup_id) wg: vec3<u32>, @builtin(local_invocation_index) lid: u32) {
    let p = block_index(wg, refine.workgroups_x) * WORKGROUP_SIZE + lid;
    let anchor = ((p % refine.width) & 1u) == 0u && ((p / refine.width) & 1u) == 0u;
    var listed = false;
    if p < refine.width * refine.height && !anchor {
        listed = decide(p);
        if !listed {
            atomicAdd(&list[1], 1u);
        }
    }
    // The workgroup's listed pixels go to one run of the list, in pixel order, so that
    // the second march's neighbouring invocations are neighbouring pixels (one atomic
    // per pixel on the list would interleave the workgroups running at once).
    var slot = 0u;
    if listed {
        slot = atomicAdd(&listed_here, 1u);
    }
    workgroupBarrier();
    if lid == 0u {
        listed_base = atomicAdd(&list[0], atomicLoad(&listed_here));
    }
    workgroupBarrier();
    if listed {
        atomicStore(&list[2u + listed_base + slot], p);
    }
}
