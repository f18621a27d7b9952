//! The march's approximating integrators of one tet segment (src/gpu/twin/integrate.rs
//! fixed_segment and adaptive_segment, src/gpu/twin/preintegrate.rs
//! preintegrated_segment): the paper's fixed Δt lattice and adaptive rate on the TF's
//! lookup table, and the pre-integration table. It reads the including march's
//! `params`, `tf_lut_texture` and `preint_table` (shaders/march.wgsl).

/// The sampling integrators' TF at s: the lookup table (integrate.rs TfLut::at).
fn tf_lut(s: f32) -> vec4<f32> {
    let c = preint_axis((s - params.lut_s0) * params.lut_per_unit, params.lut_count);
    let i = u32(c.x);
    let w = c.y;
    let a = lut_texel(i);
    let b = lut_texel(i + 1u);
    return a + w * (b - a);
}

/// Texel k of tf_lut_texture.
fn lut_texel(k: u32) -> vec4<f32> {
    return textureLoad(tf_lut_texture, vec2<u32>(k & 4095u, k >> 12u), 0);
}

/// Fixed: samples at the ends, at the lattice points k·dt inside, the midpoint when none.
fn fixed_segment(acc: ptr<function, MarchComposite>, t0: f32, t1: f32, s0: f32, s1: f32) {
    let length = t1 - t0;
    if !(length > 0.0) {
        return;
    }
    let dt = params.dt;
    var t_prev = t0;
    var q_prev = tf_lut(s0);
    var k = floor(t0 / dt) + 1.0;
    if k * dt <= t0 {
        k = k + 1.0;
    }
    // The midpoint first when no lattice point lies inside.
    var mid = k * dt >= t1;
    loop {
        var t = t1;
        let last = !mid && !(k * dt < t1);
        if mid {
            t = 0.5 * (t0 + t1);
        } else if !last {
            t = k * dt;
            k = k + 1.0;
        }
        mid = false;
        let q = tf_lut(select(s0 + (s1 - s0) * ((t - t0) / length), s1, last));
        march_trapezoid(acc, t - t_prev, q_prev, q);
        if last {
            break;
        }
        t_prev = t;
        q_prev = q;
    }
}

/// Adaptive's cumulative TF variation W(s), interpolated like tf_lut (integrate.rs
/// TfLut::variation_at): after the LUT in tf_lut_texture, W in .x.
fn tf_variation(s: f32) -> f32 {
    let c = preint_axis((s - params.lut_s0) * params.lut_per_unit, params.lut_count);
    let i = u32(c.x);
    let w = c.y;
    let a = lut_texel(params.lut_count + i).x;
    let b = lut_texel(params.lut_count + i + 1u).x;
    return a + w * (b - a);
}

/// Adaptive (integrate.rs adaptive_segment): n = ⌈√(L · |ΔW| / ε)⌉ equal trapezoid
/// steps, 1 to MARCH_ADAPTIVE_MAX_STEPS; ε is params.dt.
fn adaptive_segment(acc: ptr<function, MarchComposite>, t0: f32, t1: f32, s0: f32, s1: f32) {
    let length = t1 - t0;
    if !(length > 0.0) {
        return;
    }
    let dw = abs(tf_variation(s1) - tf_variation(s0));
    let raw = ceil(sqrt(length * dw / params.dt));
    let n = select(clamp(raw, 1.0, MARCH_ADAPTIVE_MAX_STEPS), 1.0, raw != raw);
    let h = length / n;
    var q_prev = tf_lut(s0);
    for (var k = 1.0; k <= n; k = k + 1.0) {
        let q = tf_lut(select(s0 + (s1 - s0) * (k / n), s1, k == n));
        march_trapezoid(acc, h, q_prev, q);
        q_prev = q;
    }
}

/// (sample, weight of the next) of fractional sample x on a table axis of `count`
/// samples, clamped, NaN at sample 0 (integrate.rs table_cell): the lookup table's and
/// the pre-integration table's. clamp() passes NaN on, so NaN is caught first.
fn preint_axis(x: f32, count: u32) -> vec2<f32> {
    let c = select(clamp(x, 0.0, f32(count - 1u)), 0.0, x != x);
    let i = min(floor(c), f32(count - 2u));
    return vec2<f32>(i, c - i);
}

fn preint_lerp(a: vec4<f32>, b: vec4<f32>, w: f32) -> vec4<f32> {
    return a + w * (b - a);
}

fn preint_plane(i: i32, j: i32, k: i32, wx: f32, wy: f32) -> vec4<f32> {
    let near = preint_lerp(
        textureLoad(preint_table, vec3<i32>(i, j, k), 0),
        textureLoad(preint_table, vec3<i32>(i + 1, j, k), 0),
        wx,
    );
    let far = preint_lerp(
        textureLoad(preint_table, vec3<i32>(i, j + 1, k), 0),
        textureLoad(preint_table, vec3<i32>(i + 1, j + 1, k), 0),
        wx,
    );
    return preint_lerp(near, far, wy);
}

/// (C̄, τ̄) of a segment: trilinear in (front s, back s, √(l / l_max)).
fn preint_lookup(sf: f32, sb: f32, l: f32) -> vec4<f32> {
    let x = preint_axis((sf - params.preint_s0) * params.preint_per_unit, params.preint_size);
    let y = preint_axis((sb - params.preint_s0) * params.preint_per_unit, params.preint_size);
    let u = sqrt(clamp(l / params.preint_l_max, 0.0, 1.0));
    let z = preint_axis(u * f32(params.preint_lengths - 1u), params.preint_lengths);
    let i = i32(x.x);
    let j = i32(y.x);
    let k = i32(z.x);
    return preint_lerp(preint_plane(i, j, k, x.y, y.y), preint_plane(i, j, k + 1, x.y, y.y), z.y);
}

/// Preintegrated (preintegrate.rs preintegrated_segment): depth τ̄ l, emission
/// C̄ (1 − e^{−depth}).
fn preintegrated_segment(acc: ptr<function, MarchComposite>, t0: f32, t1: f32, s0: f32, s1: f32) {
    let length = t1 - t0;
    if !(length > 0.0) {
        return;
    }
    let q = preint_lookup(s0, s1, length);
    let depth = q.w * length;
    if !(depth > 0.0) {
        return;
    }
    let t_piece = exp(-depth);
    let absorbed = select(1.0 - t_piece, march_thin_absorbed(depth), depth <= MARCH_THIN_DEPTH);
    march_add(acc, q.xyz * absorbed, depth, t_piece);
}

