//! Builds MARCH_PREINTEGRATED's table (twin: src/gpu/twin/preintegrate.rs): one
//! invocation per entry integrates its segment exactly (tf_exact.wgsl exact_segment) and
//! stores the effective colour C̄ and the mean extinction τ̄. src/gpu/preintegrate.rs
//! copies the buffer into the march's 3-D texture; it runs again whenever the TF changes,
//! with no host round trip.

//!include common.wgsl
//!include march_common.wgsl
//!include tf_exact.wgsl

@group(0) @binding(0) var<uniform> params: MarchParams;
@group(0) @binding(1) var<storage, read> tf: array<vec4<f32>>;
/// Entry (i, j, k) at (k · size + j) · size + i: x = front s, y = back s, z = length.
@group(0) @binding(2) var<storage, read_write> table: array<vec4<f32>>;

/// The k = 0 samples' length as a fraction of l_max (preintegrate.rs SHORTEST).
const PREINT_SHORTEST: f32 = 1e-6;

@compute @workgroup_size(WORKGROUP_SIZE)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let n = params.preint_size;
    let plane = n * n;
    if id.x >= plane || id.y >= params.preint_lengths {
        return;
    }
    let i = id.x % n;
    let j = id.x / n;
    let u = f32(id.y) / f32(params.preint_lengths - 1u);
    let l = params.preint_l_max * max(u * u, PREINT_SHORTEST);
    let sf = params.preint_s0 + f32(i) / params.preint_per_unit;
    let sb = params.preint_s0 + f32(j) / params.preint_per_unit;
    var acc = MarchComposite(vec3<f32>(0.0), 0.0, 1.0);
    if params.tf_count > 0u {
        var cursor = tf_cursor(sf);
        exact_segment(&acc, &cursor, 0.0, l, sf, sb, 0.0, l);
    }
    // The series below MARCH_THIN_DEPTH: llvmpipe's exp and log near 1 are too coarse
    // for Kahan's expm1 at the k = 0 samples' depths (~1e-8).
    let d = acc.depth;
    let absorbed = select(1.0 - exp(-d), march_thin_absorbed(d), d <= MARCH_THIN_DEPTH);
    let c = select(vec3<f32>(0.0), acc.rgb / absorbed, absorbed > 0.0);
    table[id.y * plane + id.x] = vec4<f32>(c, acc.depth / l);
}
