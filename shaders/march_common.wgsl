//! Shared definitions of the march (shaders/march.wgsl): its settings uniform and the
//! f32 optics of one ray–tet segment, a line-by-line port of src/gpu/twin/integrate.rs
//! (Kahan's expm1, exact pieces by series on thin sub-pieces, the fixed trapezoid step).
//! Names start with `march_`/`MARCH_` so this include composes with any other.

/// `MarchParams.integrator` of the exact per-tet segments.
const MARCH_EXACT: u32 = 0u;
/// `MarchParams.integrator` of the paper's fixed Δt.
const MARCH_FIXED: u32 = 1u;
/// `MarchParams.integrator` of the paper's adaptive per-tet rate.
const MARCH_ADAPTIVE: u32 = 2u;
/// `MarchParams.integrator` of the pre-integration table.
const MARCH_PREINTEGRATED: u32 = 3u;
/// Most trapezoid steps of MARCH_ADAPTIVE per tet (integrate.rs ADAPTIVE_MAX_STEPS).
const MARCH_ADAPTIVE_MAX_STEPS: f32 = 16.0;
/// `MarchParams.pixel_mode`: the window's pixels, the refinement's anchors (pixels at
/// even column and row), or the pixels of `refine_pixels` (src/gpu/refine.rs).
const MARCH_PIXELS_ALL: u32 = 0u;
const MARCH_PIXELS_ANCHORS: u32 = 1u;
const MARCH_PIXELS_LISTED: u32 = 2u;
/// "No tet" (topology NO_NEIGHBOR): also `MarchParams.eye_tet` when the eye is outside.
const MARCH_NO_TET: u32 = 0xffffffffu;
/// The march's scalar counters (src/gpu/march.rs SCALAR_COUNTERS), then its steps by
/// band of rows: row j of H in band j · MARCH_STEP_BANDS / H (STEP_BANDS).
const MARCH_SCALAR_COUNTERS: u32 = 5u;
const MARCH_STEP_BANDS: u32 = 256u;
const MARCH_COUNTER_WORDS: u32 = 261u;
/// f32::MAX: the far plane's "none" and the depth of a pixel with nothing integrated.
const MARCH_F32_MAX: f32 = 3.40282347e38;
/// Optical depth past which a piece's emission is neglected (integrate.rs DEPTH_CUTOFF).
const MARCH_DEPTH_CUTOFF: f32 = 16.0;

/// The march's settings. Keep in sync with src/gpu/layout.rs `MarchParamsGpu`.
struct MarchParams {
    /// Stop a ray once its optical depth reaches this (−ln(1 − termination); F32_MAX
    /// never stops).
    termination_depth: f32,
    /// Most tet steps per ray, all starts together.
    step_cap: u32,
    /// Breakpoints of the TF table (`tf` holds 2 × tf_count vec4s).
    tf_count: u32,
    /// The perspective eye's tet, or MARCH_NO_TET.
    eye_tet: u32,
    /// The field at the eye.
    eye_s: f32,
    /// MARCH_EXACT, MARCH_FIXED, MARCH_ADAPTIVE or MARCH_PREINTEGRATED.
    integrator: u32,
    /// Δt of MARCH_FIXED (world units); the per-step error bound ε of MARCH_ADAPTIVE.
    dt: f32,
    /// Workgroups along x of the 2-D dispatch.
    workgroups_x: u32,
    /// The sampling integrators' TF lookup table (march.wgsl tf_lut_texture; then
    /// Adaptive's variation W, one texel per entry): s of its entry 0, entries per unit
    /// s, entries.
    lut_s0: f32,
    lut_per_unit: f32,
    lut_count: u32,
    /// Segment mode: pixel p's eye segment slot is this + p − window.pixel_begin.
    segment_eye_base: u32,
    /// MARCH_PREINTEGRATED's table (src/gpu/twin/preintegrate.rs TableLayout): samples
    /// per s axis and along the length, s of sample 0, samples per unit s, the longest
    /// length.
    preint_size: u32,
    preint_lengths: u32,
    preint_s0: f32,
    preint_per_unit: f32,
    preint_l_max: f32,
    /// MARCH_PIXELS_ALL, MARCH_PIXELS_ANCHORS or MARCH_PIXELS_LISTED (src/gpu/refine.rs).
    pixel_mode: u32,
    preint_pad1: u32,
    preint_pad2: u32,
}

/// Front-to-back compositing state: premultiplied colour and optical depth so far.
struct MarchComposite {
    rgb: vec3<f32>,
    depth: f32,
    /// e^{−depth}, kept as a product (one exp per piece, shared with its absorption).
    transmittance: f32,
}

/// e^x − 1 without cancellation near 0 (Kahan: only exp and log).
fn march_expm1(x: f32) -> f32 {
    return march_expm1_from(x, exp(x));
}

/// march_expm1(x) given u = exp(x), without branches (lanes stay together).
fn march_expm1_from(x: f32, u: f32) -> f32 {
    let um1 = u - 1.0;
    var r = um1 * x / log(u);
    r = select(r, um1, um1 == -1.0 || u > MARCH_F32_MAX);
    return select(r, x, u == 1.0);
}

/// Adds a piece's emission behind what is in front; `t_piece` = e^{−depth}.
fn march_add(acc: ptr<function, MarchComposite>, emission: vec3<f32>, depth: f32, t_piece: f32) {
    (*acc).rgb = (*acc).rgb + emission * (*acc).transmittance;
    (*acc).depth = (*acc).depth + depth;
    (*acc).transmittance = (*acc).transmittance * t_piece;
}

fn march_alpha(acc: MarchComposite) -> f32 {
    return -march_expm1(-acc.depth);
}

/// Sub-pieces have at most this optical depth, so the series below hold (relative
/// error ≤ 7e-7, see integrate.rs `THIN_DEPTH`).
const MARCH_THIN_DEPTH: f32 = 0.25;

/// 1 − e^{−D} for D ≤ MARCH_THIN_DEPTH: its Taylor series to D⁷ (no cancellation).
fn march_thin_absorbed(d: f32) -> f32 {
    return d * (1.0 - d / 2.0 * (1.0 - d / 3.0 * (1.0 - d / 4.0 * (1.0 - d / 5.0
        * (1.0 - d / 6.0 * (1.0 - d / 7.0))))));
}

/// B / e^{−D(1)} = ∫₀¹ expm1(u(y)) dy, u(y) = b y + c y², c = (a − b)/2 (y = 1 − x is
/// the distance to the piece's end), from expm1's series to u⁵ integrated term by term:
/// Σ_m Σ_j C(m, j) b^{m−j} c^j / (m! (m + j + 1)), grouped by powers of c.
fn march_thin_ramp(a: f32, b: f32) -> f32 {
    let c = 0.5 * (a - b);
    let p0 = b * (0.5 + b * (0.16666667 + b * (0.041666668 + b * (0.008333334 + b * 0.0013888889))));
    let p1 = 0.33333334 + b * (0.25 + b * (0.1 + b * (0.027777778 + b * 0.005952381)));
    let p2 = 0.1 + b * (0.083333336 + b * (0.035714287 + b * 0.010416667));
    let p3 = 0.023809524 + b * (0.020833334 + b * 0.009259259);
    let p4 = 0.0046296297 + b * 0.004166667;
    let p5 = 0.0007575758;
    return p0 + c * (p1 + c * (p2 + c * (p3 + c * (p4 + c * p5))));
}

/// One piece on which colour and τ are linear: adds its emission and optical depth.
/// Cut into sub-pieces of depth at most MARCH_THIN_DEPTH (each still linear), each by
/// the series: one exp per sub-piece, and one trip for the thin pieces that nearly all
/// are (llvmpipe runs every loop's first trip and both sides of every `if`, so a
/// separate thick path would cost every piece). Past depth MARCH_DEPTH_CUTOFF only the
/// depth is added.
fn march_piece(acc: ptr<function, MarchComposite>, length: f32, q0: vec4<f32>, q1: vec4<f32>) {
    let a = q0.w * length;
    let b = q1.w * length;
    let depth = 0.5 * (a + b);
    // Also refuses NaN.
    if !(depth > 0.0) {
        return;
    }
    var x_end = 1.0;
    if depth > MARCH_DEPTH_CUTOFF {
        // Where D(x) reaches the cutoff: the stable root of the quadratic.
        let disc = max(a * a + 2.0 * (b - a) * MARCH_DEPTH_CUTOFF, 0.0);
        x_end = min(2.0 * MARCH_DEPTH_CUTOFF / (a + sqrt(disc)), 1.0);
    }
    // A sub-piece's depth is at most the largest τ·length on [0, x_end] times its share
    // of x.
    let a_end = a + (b - a) * x_end;
    let n = max(ceil(max(a, a_end) * x_end / MARCH_THIN_DEPTH), 1.0);
    let dx = x_end / n;
    var x0 = 0.0;
    var a0 = a;
    var q_from = q0;
    var covered = 0.0;
    for (var k = 1.0; k <= n; k = k + 1.0) {
        let x1 = select(k * dx, x_end, k == n);
        let a1 = a + (b - a) * x1;
        let q_to = select(q0 + (q1 - q0) * x1, q1, x1 == 1.0);
        let w = x1 - x0;
        let sa = a0 * w;
        let sb = a1 * w;
        let d = 0.5 * (sa + sb);
        let t_piece = exp(-d);
        let emission = q_from.xyz * march_thin_absorbed(d)
            + (q_to.xyz - q_from.xyz) * (t_piece * march_thin_ramp(sa, sb));
        march_add(acc, emission, d, t_piece);
        covered = covered + d;
        x0 = x1;
        a0 = a1;
        q_from = q_to;
    }
    if x_end < 1.0 {
        let rest = max(depth - covered, 0.0);
        march_add(acc, vec3<f32>(0.0), rest, exp(-rest));
    }
}

/// One trapezoid step of MARCH_FIXED and MARCH_ADAPTIVE between samples qa and qb, h apart.
fn march_trapezoid(acc: ptr<function, MarchComposite>, h: f32, qa: vec4<f32>, qb: vec4<f32>) {
    let tau_sum = qa.w + qb.w;
    let depth = 0.5 * h * tau_sum;
    if !(depth > 0.0) {
        return;
    }
    let colour = (qa.xyz * qa.w + qb.xyz * qb.w) / tau_sum;
    let t_piece = exp(-depth);
    let absorbed = select(1.0 - t_piece, march_thin_absorbed(depth), depth <= MARCH_THIN_DEPTH);
    march_add(acc, colour * absorbed, depth, t_piece);
}
