//! Empty-space skipping, step 1 of 3 (src/gpu/skip.rs): a tet is *active* unless the
//! TF's τ is zero over the whole range of its four vertex values, i.e. unless
//! [min s, max s] lies inside one of the TF's zero intervals (sorted, disjoint; twin:
//! src/gpu/twin/skip.rs `ZeroIntervals::is_active`, the same comparisons). Inside a tet
//! the field is linear, so an inactive tet adds nothing to any ray.

//!include common.wgsl

@group(0) @binding(0) var<uniform> params: BlockParams;
/// x, y, z relative to the mesh origin; w the field.
@group(0) @binding(1) var<storage, read> points: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> tets: array<vec4<u32>>;
/// The zero intervals [x, y] of τ, ascending (one empty [1, 0] when there are none).
@group(0) @binding(3) var<storage, read> zero: array<vec2<f32>>;
/// Out: 1 active, 0 inactive, per tet.
@group(0) @binding(4) var<storage, read_write> active_flags: array<u32>;

/// Whether [lo, hi] lies in one zero interval: the last interval starting at or below lo.
fn covered(lo: f32, hi: f32) -> bool {
    var l = 0u;
    var h = arrayLength(&zero);
    while l < h {
        let m = (l + h) / 2u;
        if zero[m].x <= lo {
            l = m + 1u;
        } else {
            h = m;
        }
    }
    return l > 0u && hi <= zero[l - 1u].y;
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn main(
    @builtin(workgroup_id) workgroup_id: vec3<u32>,
    @builtin(local_invocation_index) local: u32,
) {
    let tet = block_index(workgroup_id, params.workgroups_x) * WORKGROUP_SIZE + local;
    if tet >= params.item_count {
        return;
    }
    let ids = tets[tet];
    let a = points[ids.x].w;
    let b = points[ids.y].w;
    let c = points[ids.z].w;
    let d = points[ids.w].w;
    let lo = min(min(a, b), min(c, d));
    let hi = max(max(a, b), max(c, d));
    active_flags[tet] = select(1u, 0u, covered(lo, hi));
}
