//! Empty-space skipping's one rule for the faces of the active sub-mesh, shared by
//! skip_count.wgsl and skip_compact.wgsl (twin: src/topology.rs
//! `locally_exterior_faces`): tet face `slot` (tet · 4 + face) lies on the active
//! sub-mesh's boundary when its tet is active and no active tet lies across it.

/// The mesh's neighbours, 4 per tet (NO_NEIGHBOR = 0xffffffff).
@group(0) @binding(1) var<storage, read> neighbors: array<u32>;
/// 1 active, 0 inactive, per tet (skip_active.wgsl).
@group(0) @binding(2) var<storage, read> active_flags: array<u32>;

const NO_NEIGHBOR: u32 = 0xffffffffu;

/// Whether the tet of `slot` is active, and whether an active tet lies across it.
fn slot_sides(slot: u32) -> vec2<bool> {
    let n = neighbors[slot];
    let here = active_flags[slot / 4u] == 1u;
    var there = false;
    if n != NO_NEIGHBOR {
        there = active_flags[n] == 1u;
    }
    return vec2<bool>(here, there);
}
