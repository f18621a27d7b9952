//! The display pass: a frame's premultiplied RGBA (the march's image) as the 8-bit
//! bytes `tetcast render -o x.png` writes over a black background: each channel is
//! clamp(x, 0, 1) · 255 rounded half up, alpha 255. Done in integers on the f32's bits so
//! that it equals the PNG writer's f64 arithmetic bit for bit (src/film/png.rs `to_u8`).
//! CPU twin: src/gpu/display.rs `to_u8_twin`. Rows are written `row_pixels` apart (the
//! copy into a texture wants 256-byte rows).

//!include common.wgsl

struct DisplayParams {
    width: u32,
    height: u32,
    /// Pixels per row of `packed` (≥ width).
    row_pixels: u32,
    /// Workgroups along x of the dispatch grid.
    workgroups_x: u32,
}

@group(0) @binding(0) var<uniform> params: DisplayParams;
@group(0) @binding(1) var<storage, read> rgba: array<vec4<f32>>;
/// One pixel per u32: r in the low byte, then g, b, a (Rgba8Unorm's byte order).
@group(0) @binding(2) var<storage, read_write> packed: array<u32>;

/// round(clamp(x, 0, 1) · 255) with ties up, NaN → 0, exactly: x = m · 2^(e − 150)
/// with a 24-bit m, so x · 255 = (m · 255) · 2^(e − 150) and m · 255 < 2^32.
fn to_u8(x: f32) -> u32 {
    if !(x > 0.0) {
        return 0u;
    }
    if x >= 1.0 {
        return 255u;
    }
    let bits = bitcast<u32>(x);
    let e = (bits >> 23u) & 0xffu;
    if e == 0u {
        return 0u;
    }
    let m = (bits & 0x7fffffu) | 0x800000u;
    // x < 1 gives e ≤ 126, so the shift is at least 24.
    let shift = 150u - e;
    if shift > 32u {
        return 0u;
    }
    let scaled = m * 255u;
    // floor(scaled / 2^shift + 1/2) = (floor(scaled / 2^(shift − 1)) + 1) / 2.
    return ((scaled >> (shift - 1u)) + 1u) >> 1u;
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn main(
    @builtin(workgroup_id) workgroup_id: vec3<u32>,
    @builtin(local_invocation_index) local: u32,
) {
    let pixel = (workgroup_id.y * params.workgroups_x + workgroup_id.x) * WORKGROUP_SIZE
        + local;
    if pixel >= params.width * params.height {
        return;
    }
    let c = rgba[pixel];
    let i = pixel % params.width;
    let j = pixel / params.width;
    packed[j * params.row_pixels + i] = to_u8(c.x) | (to_u8(c.y) << 8u) | (to_u8(c.z) << 16u)
        | (255u << 24u);
}
