//! The transfer function as control points and the exact integration of one tet
//! segment over it (integrate.rs TfTable, TfCursor, exact_segment): shared by the march
//! (march.wgsl) and the pre-integration table's build (preintegrate.wgsl). It reads the
//! including shader's `params: MarchParams` (tf_count) and `tf` (the TF buffer of
//! src/gpu/march.rs GpuTf).

fn tf_s(k: u32) -> f32 {
    return tf[params.tf_count + k].x;
}

/// Where a ray is in the TF (integrate.rs TfCursor): k = the number of breakpoints
/// below s, strictly; the breakpoints around s, s_lo = s[k − 1] < s ≤ s_hi = s[k]
/// (±F32_MAX past the ends), and the TF there (both the end value past an end).
struct TfCursor {
    k: u32,
    s_lo: f32,
    s_hi: f32,
    q_lo: vec4<f32>,
    q_hi: vec4<f32>,
}

/// The cursor at s: a binary search, once per stretch.
fn tf_cursor(s: f32) -> TfCursor {
    let n = params.tf_count;
    var lo = 0u;
    var hi = n;
    while lo < hi {
        let mid = (lo + hi) / 2u;
        if tf_s(mid) < s {
            lo = mid + 1u;
        } else {
            hi = mid;
        }
    }
    var c: TfCursor;
    c.k = lo;
    let below = max(lo, 1u) - 1u;
    let above = min(lo, n - 1u);
    c.s_lo = select(-MARCH_F32_MAX, tf_s(below), lo > 0u);
    c.s_hi = select(MARCH_F32_MAX, tf_s(above), lo < n);
    c.q_lo = tf[below];
    c.q_hi = tf[above];
    return c;
}

/// The TF at s inside the cursor's interval (integrate.rs TfTable::at exactly, no load).
fn tf_cursor_value(c: TfCursor, s: f32) -> vec4<f32> {
    let w = (s - c.s_lo) / (c.s_hi - c.s_lo);
    return select(c.q_lo + w * (c.q_hi - c.q_lo), c.q_hi, c.k == 0u || s == c.s_hi);
}

/// Exact: the tet segment [t0, t1] with s running linearly s0 → s1 (the cursor at s0
/// on entry, at s1 on return), split where s crosses a breakpoint; of each piece only
/// its part in [a, b] is integrated. The cursor walks every segment, integrated or
/// not, so the next tet starts from it without a search; one load per breakpoint.
fn exact_segment(
    acc: ptr<function, MarchComposite>,
    cursor: ptr<function, TfCursor>,
    t0: f32,
    t1: f32,
    s0: f32,
    s1: f32,
    a: f32,
    b: f32,
) {
    let n = params.tf_count;
    let length = t1 - t0;
    let ds = s1 - s0;
    let rising = ds > 0.0;
    let falling = ds < 0.0;
    // [a, b] as fractions of [t0, t1], exact at unclipped ends.
    let fa = select((a - t0) / length, 0.0, a == t0);
    let fb = select((b - t0) / length, 1.0, b == t1);
    let live = b > a && length > 0.0;
    var f_prev = 0.0;
    var q_prev = tf_cursor_value(*cursor, s0);
    loop {
        var c = *cursor;
        // The next breakpoint in (s0, s1) rising, in [s1, s0) falling (so that the
        // cursor ends with s_lo < s1 ≤ s_hi).
        let up = rising && c.k < n && c.s_hi < s1;
        let down = falling && c.k > 0u && c.s_lo >= s1;
        let last = !(up || down);
        let s_cross = select(c.s_lo, c.s_hi, up);
        let f = select(clamp((s_cross - s0) / ds, 0.0, 1.0), 1.0, last);
        let q = select(select(c.q_lo, c.q_hi, up), tf_cursor_value(c, s1), last);
        // This piece's part in [a, b].
        let lo = max(f_prev, fa);
        let hi = min(f, fb);
        if live && hi > lo {
            let span = f - f_prev;
            let q_lo = select(q_prev + (q - q_prev) * ((lo - f_prev) / span), q_prev, lo == f_prev);
            let q_hi = select(q_prev + (q - q_prev) * ((hi - f_prev) / span), q, hi == f);
            march_piece(acc, length * (hi - lo), q_lo, q_hi);
        }
        if last {
            break;
        }
        // Past the breakpoint: the interval beyond it, one load.
        let k = select(c.k - 1u, c.k + 1u, up);
        let next = select(max(k, 1u) - 1u, min(k, n - 1u), up);
        let s_next = tf_s(next);
        let q_next = tf[next];
        c.k = k;
        if up {
            c.s_lo = c.s_hi;
            c.q_lo = c.q_hi;
            c.s_hi = select(MARCH_F32_MAX, s_next, k < n);
            c.q_hi = q_next;
        } else {
            c.s_hi = c.s_lo;
            c.q_hi = c.q_lo;
            c.s_lo = select(-MARCH_F32_MAX, s_next, k > 0u);
            c.q_lo = q_next;
        }
        *cursor = c;
        f_prev = f;
        q_prev = q;
    }
}

