//! Shared definitions of adaptive refinement's passes (refine_cells.wgsl,
//! refine_decide.wgsl; src/gpu/refine.rs): their settings and the one read both make of
//! the entry lists. `entries_at` reads the including shader's `refine` and `offsets`.

/// Keep in sync with src/gpu/refine.rs (the four words it writes).
struct RefineParams {
    width: u32,
    height: u32,
    /// The pass's 2-D grid.
    workgroups_x: u32,
    /// The largest estimated interpolation error taken, per channel.
    error: f32,
}

/// f32::MAX: the march's depth of a pixel with nothing integrated.
const REFINE_NO_DEPTH: f32 = 3.40282347e38;

/// The candidate entries of pixel (i, j)'s ray (one window of lists).
fn entries_at(i: u32, j: u32) -> u32 {
    let p = j * refine.width + i;
    return offsets[p + 1u] - offsets[p];
}
