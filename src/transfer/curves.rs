//! VTK's colour and opacity curves turned into the piecewise-linear control points the
//! exact integrators need: adaptive refinement of each non-linear piece until linear
//! interpolation is within tolerance, and jumps (duplicate control points, "Step" colour
//! maps, sharpness 1) made into ramps one millionth of the function's span wide.

use super::color::ColorSpace;

/// Largest colour error (per channel, absolute) left by refinement: half the promised
/// 1e-4, so the dense sampling between refinement samples has room.
pub(crate) const COLOR_TOL: f64 = 0.5e-4;
/// Largest opacity error left by refinement, relative to the largest opacity.
pub(crate) const OPACITY_REL_TOL: f64 = 0.5e-4;
/// Width of the ramp standing in for a jump, relative to the function's span.
pub(crate) const JUMP_WIDTH: f64 = 1e-6;
/// Samples per interval when measuring the error of a linear piece.
const SAMPLES: usize = 32;
/// A bound on the points one piece may add, so a pathological curve cannot run away.
const MAX_POINTS_PER_PIECE: usize = 100_000;

/// Colour control points for nodes `(x, rgb)` (x non-decreasing, at least one) under
/// `space`, the way vtkColorTransferFunction evaluates them: the first node's colour at
/// and below it, the last node's above it, and each interval by `space`.
pub(crate) fn color_points(nodes: &[(f64, [f64; 3])], space: ColorSpace) -> Vec<(f64, [f64; 3])> {
    let n = nodes.len();
    let span = nodes[n - 1].0 - nodes[0].0;
    let mut raw = vec![nodes[0]];
    for k in 0..n - 1 {
        let (x1, c1) = nodes[k];
        let (x2, c2) = nodes[k + 1];
        if x2 <= x1 {
            // A zero-width interval: the jump shows as two points at one x.
            continue;
        }
        match space {
            ColorSpace::Rgb => raw.extend([(x1, c1), (x2, c2)]),
            // VTK gives a node its own colour and the interval after it the next one's.
            ColorSpace::Step => raw.extend([(x1, c1), (x1, c2), (x2, c2)]),
            _ => {
                let f = |x: f64| {
                    let s = ((x - x1) / (x2 - x1)).clamp(0.0, 1.0);
                    space.interpolate(s, c1, c2).map(|v| v.clamp(0.0, 1.0))
                };
                if space == ColorSpace::Diverging {
                    // The white midpoint is a kink: refine each half on its own.
                    let xm = x1 + 0.5 * (x2 - x1);
                    refine(x1, xm, &f, COLOR_TOL, &mut raw);
                    refine(xm, x2, &f, COLOR_TOL, &mut raw);
                } else {
                    refine(x1, x2, &f, COLOR_TOL, &mut raw);
                }
            }
        }
    }
    raw.push(nodes[n - 1]);
    finish(raw, span)
}

/// Opacity control points for vtkPiecewiseFunction nodes `[x, a, midpoint, sharpness]`
/// (x non-decreasing, at least one); each interval is shaped by its left node's midpoint
/// and sharpness.
pub(crate) fn opacity_points(nodes: &[[f64; 4]]) -> Vec<(f64, f64)> {
    let n = nodes.len();
    let span = nodes[n - 1][0] - nodes[0][0];
    let a_max = nodes.iter().map(|p| p[1].abs()).fold(0.0, f64::max);
    let tol = OPACITY_REL_TOL * a_max.max(f64::MIN_POSITIVE);
    let mut raw = vec![(nodes[0][0], [nodes[0][1]])];
    for k in 0..n - 1 {
        let [x1, y1, mid, sharp] = nodes[k];
        let [x2, y2, _, _] = nodes[k + 1];
        if x2 <= x1 {
            continue;
        }
        let xm = x1 + clamp_midpoint(mid) * (x2 - x1);
        if sharp < 0.01 {
            // Linear on each side of the midpoint: exact with (at most) one more point.
            raw.push((x1, [y1]));
            if mid != 0.5 {
                raw.push((xm, [0.5 * (y1 + y2)]));
            }
            raw.push((x2, [y2]));
        } else if sharp > 0.99 {
            raw.extend([(x1, [y1]), (xm, [y1]), (xm, [y2]), (x2, [y2])]);
        } else {
            let f = |x: f64| [vtk_opacity((x - x1) / (x2 - x1), y1, y2, mid, sharp)];
            // The midpoint remapping puts a kink at xm: refine each side on its own.
            refine(x1, xm, &f, tol, &mut raw);
            refine(xm, x2, &f, tol, &mut raw);
        }
    }
    let [xn, an, _, _] = nodes[n - 1];
    raw.push((xn, [an]));
    finish(raw, span)
        .into_iter()
        .map(|(x, [a])| (x, a))
        .collect()
}

/// VTK keeps the midpoint off the ends of the interval to avoid dividing by zero.
fn clamp_midpoint(mid: f64) -> f64 {
    mid.clamp(0.00001, 0.99999)
}

/// vtkPiecewiseFunction's value a fraction `t` ∈ [0, 1] through an interval from `y1`
/// to `y2` with the left node's `mid` and `sharp` (vtkPiecewiseFunction::GetTable).
pub(crate) fn vtk_opacity(t: f64, y1: f64, y2: f64, mid: f64, sharp: f64) -> f64 {
    let mid = clamp_midpoint(mid);
    let t = t.clamp(0.0, 1.0);
    let mut s = if t < mid {
        0.5 * t / mid
    } else {
        0.5 + 0.5 * (t - mid) / (1.0 - mid)
    };
    if sharp > 0.99 {
        return if s < 0.5 { y1 } else { y2 };
    }
    if sharp < 0.01 {
        return (1.0 - s) * y1 + s * y2;
    }
    // Sharpen towards piecewise constant, then a Hermite curve with equal end slopes.
    let p = 1.0 + 10.0 * sharp;
    if s < 0.5 {
        s = 0.5 * (s * 2.0).powf(p);
    } else if s > 0.5 {
        s = 1.0 - 0.5 * ((1.0 - s) * 2.0).powf(p);
    }
    let ss = s * s;
    let sss = ss * s;
    let h1 = 2.0 * sss - 3.0 * ss + 1.0;
    let h2 = -2.0 * sss + 3.0 * ss;
    let h3 = sss - 2.0 * ss + s;
    let h4 = sss - ss;
    let slope = (1.0 - sharp) * (y2 - y1);
    let v = h1 * y1 + h2 * y2 + h3 * slope + h4 * slope;
    v.clamp(y1.min(y2), y1.max(y2))
}

/// Appends `(x1, f(x1))`, interior points, and `(x2, f(x2))` such that linear
/// interpolation between consecutive points is within `tol` of `f` (measured at
/// `SAMPLES` points per interval; an interval is split at its worst sample).
pub(crate) fn refine<const N: usize>(
    x1: f64,
    x2: f64,
    f: &dyn Fn(f64) -> [f64; N],
    tol: f64,
    out: &mut Vec<(f64, [f64; N])>,
) {
    let min_width = (x2 - x1) * 1e-9;
    let mut left = (x1, f(x1));
    out.push(left);
    let mut pending = vec![(x2, f(x2))];
    let mut added = 0;
    while let Some(&right) = pending.last() {
        let (err, worst) = max_error(left, right, f);
        if err > tol && right.0 - left.0 > min_width && added < MAX_POINTS_PER_PIECE {
            pending.push((worst, f(worst)));
            added += 1;
        } else {
            out.push(right);
            left = right;
            pending.pop();
        }
    }
}

/// The largest deviation of `f` from the chord between `a` and `b`, and where it is.
fn max_error<const N: usize>(
    a: (f64, [f64; N]),
    b: (f64, [f64; N]),
    f: &dyn Fn(f64) -> [f64; N],
) -> (f64, f64) {
    let mut worst = (0.0, 0.5 * (a.0 + b.0));
    for i in 1..=SAMPLES {
        let t = i as f64 / (SAMPLES + 1) as f64;
        let x = a.0 + t * (b.0 - a.0);
        let v = f(x);
        let e = (0..N)
            .map(|k| (v[k] - (a.1[k] + t * (b.1[k] - a.1[k]))).abs())
            .fold(0.0, f64::max);
        if e > worst.0 {
            worst = (e, x);
        }
    }
    worst
}

/// Makes raw points (x non-decreasing, two points at one x meaning a jump) strictly
/// increasing: repeats go, a run at one x keeps its first and last value, and the last
/// moves right by `JUMP_WIDTH · span` (less where the next point is closer). VTK's value
/// at the jump's x is the left-hand one, so that one stays where it is.
pub(crate) fn finish<const N: usize>(raw: Vec<(f64, [f64; N])>, span: f64) -> Vec<(f64, [f64; N])> {
    let same = |a: &[f64; N], b: &[f64; N]| (0..N).all(|k| (a[k] - b[k]).abs() <= 1e-12);
    let mut pts: Vec<(f64, [f64; N])> = Vec::with_capacity(raw.len());
    for p in raw {
        let n = pts.len();
        if n >= 1 && pts[n - 1].0 == p.0 {
            if same(&pts[n - 1].1, &p.1) {
                continue;
            }
            if n >= 2 && pts[n - 2].0 == p.0 {
                pts[n - 1] = p;
                continue;
            }
        }
        pts.push(p);
    }
    let width = JUMP_WIDTH
        * if span > 0.0 {
            span
        } else {
            pts[0].0.abs().max(1.0)
        };
    let mut out: Vec<(f64, [f64; N])> = Vec::with_capacity(pts.len());
    for i in 0..pts.len() {
        let p = pts[i];
        let Some(&(prev, _)) = out.last() else {
            out.push(p);
            continue;
        };
        if p.0 > prev {
            out.push(p);
            continue;
        }
        let next = pts.get(i + 1).map(|q| q.0);
        let x = prev + next.map_or(width, |nx| width.min(0.5 * (nx - prev)));
        if x > prev && next.is_none_or(|nx| x < nx) {
            out.push((x, p.1));
        } else if let Some(last) = out.last_mut() {
            // No room for a ramp (x at the end of f64 precision): keep the later value.
            last.1 = p.1;
        }
    }
    out
}
#[cfg(test)]
mod tests {
    use super::*;

    fn lerp_at(points: &[(f64, f64)], x: f64) -> f64 {
        let k = points
            .partition_point(|p| p.0 <= x)
            .clamp(1, points.len() - 1);
        let (a, b) = (points[k - 1], points[k]);
        let w = ((x - a.0) / (b.0 - a.0)).clamp(0.0, 1.0);
        a.1 + w * (b.1 - a.1)
    }

    #[test]
    fn linear_opacity_is_kept_exactly() {
        let pts = opacity_points(&[[0.0, 0.0, 0.5, 0.0], [2.0, 1.0, 0.5, 0.0]]);
        assert_eq!(pts, vec![(0.0, 0.0), (2.0, 1.0)]);
    }

    #[test]
    fn midpoint_alone_adds_one_kink() {
        let pts = opacity_points(&[[0.0, 0.0, 0.25, 0.0], [1.0, 1.0, 0.5, 0.0]]);
        assert_eq!(pts, vec![(0.0, 0.0), (0.25, 0.5), (1.0, 1.0)]);
    }

    #[test]
    fn hermite_refined_within_tolerance() {
        let nodes = [[0.0, 0.1, 0.3, 0.6], [1.0, 0.9, 0.5, 0.0]];
        let pts = opacity_points(&nodes);
        let worst = (0..=20_000)
            .map(|i| {
                let x = i as f64 / 20_000.0;
                (lerp_at(&pts, x) - vtk_opacity(x, 0.1, 0.9, 0.3, 0.6)).abs()
            })
            .fold(0.0, f64::max);
        assert!(worst < 1e-4 * 0.9, "worst {worst}, {} points", pts.len());
        assert!(pts.windows(2).all(|w| w[0].0 < w[1].0));
    }

    #[test]
    fn jumps_become_narrow_ramps() {
        let pts = finish(
            vec![(0.0, [0.0]), (1.0, [0.0]), (1.0, [1.0]), (2.0, [1.0])],
            2.0,
        );
        assert_eq!(pts.len(), 4);
        assert_eq!(pts[1], (1.0, [0.0]));
        assert!((pts[2].0 - (1.0 + 2e-6)).abs() < 1e-15 && pts[2].1 == [1.0]);
    }

    #[test]
    fn a_jump_at_the_end_ramps_past_it() {
        // VTK: the left-hand value at the last node, the last node's own beyond it.
        let pts = finish(vec![(0.0, [0.0]), (1.0, [0.5]), (1.0, [1.0])], 1.0);
        assert_eq!(pts, vec![(0.0, [0.0]), (1.0, [0.5]), (1.0 + 1e-6, [1.0])]);
        let lone = finish(vec![(2.0, [0.5]), (2.0, [1.0])], 0.0);
        assert_eq!(lone, vec![(2.0, [0.5]), (2.0 + 2e-6, [1.0])]);
    }

    #[test]
    fn step_colour_space_takes_the_right_hand_colour() {
        let nodes = [
            (0.0, [1.0, 0.0, 0.0]),
            (1.0, [0.0, 1.0, 0.0]),
            (2.0, [0.0, 0.0, 1.0]),
        ];
        let pts = color_points(&nodes, ColorSpace::Step);
        assert_eq!(pts[0], nodes[0]);
        assert!(pts.windows(2).all(|w| w[0].0 < w[1].0));
        // Just right of 0 the colour is already green; at 2 it is blue.
        let green = pts.iter().find(|p| p.0 > 0.0).map(|p| p.1);
        assert_eq!(green, Some([0.0, 1.0, 0.0]));
        assert_eq!(pts.last().map(|p| p.1), Some([0.0, 0.0, 1.0]));
    }
}
