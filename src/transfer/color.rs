//! Colour spaces as VTK interpolates them: vtkMath's sRGB ↔ CIELAB and RGB ↔ HSV
//! conversions, Moreland's Msh diverging interpolation from vtkColorTransferFunction, and
//! the per-segment colour interpolation ParaView presets ask for with "ColorSpace".
//!
//! The constants are VTK's own (D65 white 0.9505 / 1.000 / 1.089, four-digit sRGB
//! matrices), so a preset imported here reproduces what ParaView shows, round-trip error
//! of those matrices (up to 3e-4) included.

use std::f64::consts::PI;

/// How a ParaView colour map interpolates between two control points.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ColorSpace {
    /// Linear in RGB: exactly piecewise linear, nothing to resample.
    Rgb,
    /// Linear in HSV; `wrap` takes the short way round the hue circle.
    Hsv { wrap: bool },
    /// Linear in CIELAB.
    Lab,
    /// Moreland's diverging map: linear in Msh, through white between two distinct
    /// saturated colours.
    Diverging,
    /// Piecewise constant: an interval has the colour of its right-hand point.
    Step,
}

impl ColorSpace {
    /// ParaView's name for it ("RGB", "HSV", "Lab", "Diverging", "Step"); "CIELAB" is an
    /// alias for Lab (a few shipped presets spell it so; ParaView keeps its Lab default).
    pub fn from_paraview(name: &str, hsv_wrap: bool) -> Option<ColorSpace> {
        match name {
            "RGB" => Some(ColorSpace::Rgb),
            "HSV" => Some(ColorSpace::Hsv { wrap: hsv_wrap }),
            "Lab" | "CIELAB" => Some(ColorSpace::Lab),
            "Diverging" => Some(ColorSpace::Diverging),
            "Step" => Some(ColorSpace::Step),
            _ => None,
        }
    }

    /// The name ParaView uses for this colour space.
    pub fn paraview_name(self) -> &'static str {
        match self {
            ColorSpace::Rgb => "RGB",
            ColorSpace::Hsv { .. } => "HSV",
            ColorSpace::Lab => "Lab",
            ColorSpace::Diverging => "Diverging",
            ColorSpace::Step => "Step",
        }
    }

    /// The colour a fraction `s` ∈ [0, 1] of the way from `c1` to `c2`, as
    /// vtkColorTransferFunction::GetTable computes it for midpoint 0.5 / sharpness 0
    /// (the only values a ParaView colour preset stores).
    pub fn interpolate(self, s: f64, c1: [f64; 3], c2: [f64; 3]) -> [f64; 3] {
        match self {
            ColorSpace::Rgb => lerp3(s, c1, c2),
            ColorSpace::Step => c2,
            ColorSpace::Lab => lab_to_rgb(lerp3(s, rgb_to_lab(c1), rgb_to_lab(c2))),
            ColorSpace::Hsv { wrap } => {
                let mut h1 = rgb_to_hsv(c1);
                let mut h2 = rgb_to_hsv(c2);
                if wrap && (h1[0] - h2[0]).abs() > 0.5 {
                    if h1[0] > h2[0] {
                        h1[0] -= 1.0;
                    } else {
                        h2[0] -= 1.0;
                    }
                }
                let mut h = lerp3(s, h1, h2);
                if h[0] < 0.0 {
                    h[0] += 1.0;
                }
                hsv_to_rgb(h)
            }
            ColorSpace::Diverging => diverging(s, c1, c2),
        }
    }
}

fn lerp3(s: f64, a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|k| (1.0 - s) * a[k] + s * b[k])
}

/// sRGB in [0, 1] → CIE XYZ (vtkMath::RGBToXYZ).
pub fn rgb_to_xyz(c: [f64; 3]) -> [f64; 3] {
    let lin = |v: f64| {
        if v > 0.04045 {
            ((v + 0.055) / 1.055).powf(2.4)
        } else {
            v / 12.92
        }
    };
    let [r, g, b] = c.map(lin);
    [
        r * 0.4124 + g * 0.3576 + b * 0.1805,
        r * 0.2126 + g * 0.7152 + b * 0.0722,
        r * 0.0193 + g * 0.1192 + b * 0.9505,
    ]
}

/// CIE XYZ → sRGB (vtkMath::XYZToRGB), scaled down by the largest channel when one
/// exceeds 1 and clipped at 0, as VTK does.
pub fn xyz_to_rgb(x: [f64; 3]) -> [f64; 3] {
    let r = x[0] * 3.2406 + x[1] * -1.5372 + x[2] * -0.4986;
    let g = x[0] * -0.9689 + x[1] * 1.8758 + x[2] * 0.0415;
    let b = x[0] * 0.0557 + x[1] * -0.2040 + x[2] * 1.0570;
    let gamma = |v: f64| {
        if v > 0.0031308 {
            1.055 * v.powf(1.0 / 2.4) - 0.055
        } else {
            12.92 * v
        }
    };
    let mut c = [r, g, b].map(gamma);
    let max = c[0].max(c[1]).max(c[2]);
    if max > 1.0 {
        c = c.map(|v| v / max);
    }
    c.map(|v| v.max(0.0))
}

const WHITE: [f64; 3] = [0.9505, 1.000, 1.089];

/// CIE XYZ → CIELAB (vtkMath::XYZToLab, D65 white).
pub fn xyz_to_lab(x: [f64; 3]) -> [f64; 3] {
    let f = |v: f64| {
        if v > 0.008856 {
            v.powf(1.0 / 3.0)
        } else {
            7.787 * v + 16.0 / 116.0
        }
    };
    let [fx, fy, fz] = [0, 1, 2].map(|k| f(x[k] / WHITE[k]));
    [116.0 * fy - 16.0, 500.0 * (fx - fy), 200.0 * (fy - fz)]
}

/// CIELAB → CIE XYZ (vtkMath::LabToXYZ, D65 white).
pub fn lab_to_xyz(lab: [f64; 3]) -> [f64; 3] {
    let fy = (lab[0] + 16.0) / 116.0;
    let fx = lab[1] / 500.0 + fy;
    let fz = fy - lab[2] / 200.0;
    let finv = |v: f64| {
        if v.powi(3) > 0.008856 {
            v.powi(3)
        } else {
            (v - 16.0 / 116.0) / 7.787
        }
    };
    [
        finv(fx) * WHITE[0],
        finv(fy) * WHITE[1],
        finv(fz) * WHITE[2],
    ]
}

/// sRGB → CIELAB (vtkMath::RGBToLab).
pub fn rgb_to_lab(c: [f64; 3]) -> [f64; 3] {
    xyz_to_lab(rgb_to_xyz(c))
}

/// CIELAB → sRGB (vtkMath::LabToRGB).
pub fn lab_to_rgb(lab: [f64; 3]) -> [f64; 3] {
    xyz_to_rgb(lab_to_xyz(lab))
}

/// RGB → HSV with hue in [0, 1) (vtkMath::RGBToHSV).
pub fn rgb_to_hsv(c: [f64; 3]) -> [f64; 3] {
    let [r, g, b] = c;
    let max = r.max(g).max(b);
    let min = r.min(g).min(b);
    let v = max;
    let s = if v > 0.0 { (max - min) / max } else { 0.0 };
    let mut h = 0.0;
    if s > 0.0 {
        let d = max - min;
        h = if r == max {
            (g - b) / (6.0 * d)
        } else if g == max {
            1.0 / 3.0 + (b - r) / (6.0 * d)
        } else {
            2.0 / 3.0 + (r - g) / (6.0 * d)
        };
        if h < 0.0 {
            h += 1.0;
        }
    }
    [h, s, v]
}

/// HSV → RGB (vtkMath::HSVToRGB): the pure hue by sextant, then saturation and value.
pub fn hsv_to_rgb(hsv: [f64; 3]) -> [f64; 3] {
    let [h, s, v] = hsv;
    let sixth = 1.0 / 6.0;
    let (r, g, b) = if h > sixth && h <= 2.0 * sixth {
        ((2.0 * sixth - h) / sixth, 1.0, 0.0)
    } else if h > 2.0 * sixth && h <= 0.5 {
        (0.0, 1.0, (h - 2.0 * sixth) / sixth)
    } else if h > 0.5 && h <= 4.0 * sixth {
        (0.0, (4.0 * sixth - h) / sixth, 1.0)
    } else if h > 4.0 * sixth && h <= 5.0 * sixth {
        ((h - 4.0 * sixth) / sixth, 0.0, 1.0)
    } else if h > 5.0 * sixth && h <= 1.0 {
        (1.0, 0.0, (1.0 - h) / sixth)
    } else {
        (1.0, h / sixth, 0.0)
    };
    [r, g, b].map(|c| (s * c + (1.0 - s)) * v)
}

/// CIELAB → Msh (magnitude, saturation angle, hue angle).
fn lab_to_msh(lab: [f64; 3]) -> [f64; 3] {
    let m = (lab[0] * lab[0] + lab[1] * lab[1] + lab[2] * lab[2]).sqrt();
    let s = if m > 0.001 { (lab[0] / m).acos() } else { 0.0 };
    let h = if s > 0.001 { lab[2].atan2(lab[1]) } else { 0.0 };
    [m, s, h]
}

fn msh_to_lab(msh: [f64; 3]) -> [f64; 3] {
    let [m, s, h] = msh;
    [m * s.cos(), m * s.sin() * h.cos(), m * s.sin() * h.sin()]
}

/// The smaller angle between two hue angles.
fn angle_diff(a1: f64, a2: f64) -> f64 {
    let mut d = (a1 - a2).abs();
    while d >= 2.0 * PI {
        d -= 2.0 * PI;
    }
    if d > PI {
        d = 2.0 * PI - d;
    }
    d
}

/// A hue for an unsaturated colour next to the saturated `msh`, chosen so the
/// perceptual change along the interpolation stays about constant.
fn adjust_hue(msh: [f64; 3], unsat_m: f64) -> f64 {
    if msh[0] >= unsat_m - 0.1 {
        return msh[2];
    }
    let spin = msh[1] * (unsat_m * unsat_m - msh[0] * msh[0]).sqrt() / (msh[0] * msh[1].sin());
    // Spin away from 0 except in purple hues.
    if msh[2] > -0.3 * PI {
        msh[2] + spin
    } else {
        msh[2] - spin
    }
}

/// Moreland's diverging interpolation (vtkColorTransferFunctionInterpolateDiverging).
pub fn diverging(s: f64, c1: [f64; 3], c2: [f64; 3]) -> [f64; 3] {
    let mut s = s;
    let mut m1 = lab_to_msh(rgb_to_lab(c1));
    let mut m2 = lab_to_msh(rgb_to_lab(c2));
    // Two distinct saturated colours: pass through white (at least M = 88) half-way.
    if m1[1] > 0.05 && m2[1] > 0.05 && angle_diff(m1[2], m2[2]) > 0.33 * PI {
        let mid = m1[0].max(m2[0]).max(88.0);
        if s < 0.5 {
            m2 = [mid, 0.0, 0.0];
            s *= 2.0;
        } else {
            m1 = [mid, 0.0, 0.0];
            s = 2.0 * s - 1.0;
        }
    }
    // An unsaturated end has no meaningful hue: borrow one from the other end.
    if m1[1] < 0.05 && m2[1] > 0.05 {
        m1[2] = adjust_hue(m2, m1[0]);
    } else if m2[1] < 0.05 && m1[1] > 0.05 {
        m2[2] = adjust_hue(m1, m2[0]);
    }
    lab_to_rgb(msh_to_lab(lerp3(s, m1, m2)))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: [f64; 3], b: [f64; 3], tol: f64) -> bool {
        (0..3).all(|k| (a[k] - b[k]).abs() <= tol)
    }

    #[test]
    fn lab_round_trip_is_within_vtk_matrix_precision() {
        for c in [
            [0.2, 0.3, 0.75],
            [0.865; 3],
            [1.0, 0.0, 0.0],
            [0.0; 3],
            [1.0; 3],
        ] {
            assert!(close(lab_to_rgb(rgb_to_lab(c)), c, 3e-4), "{c:?}");
        }
        // White is L = 100, a = b = 0 with VTK's white point.
        let w = rgb_to_lab([1.0; 3]);
        assert!((w[0] - 100.0).abs() < 1e-9 && w[1].abs() < 1e-9 && w[2].abs() < 1e-9);
    }

    #[test]
    fn hsv_round_trip() {
        for c in [
            [0.2, 0.3, 0.75],
            [1.0, 0.5, 0.0],
            [0.1, 0.9, 0.4],
            [0.5; 3],
            [0.9, 0.1, 0.8],
        ] {
            assert!(close(hsv_to_rgb(rgb_to_hsv(c)), c, 1e-12), "{c:?}");
        }
    }

    #[test]
    fn diverging_ends_and_white_middle() {
        let blue = [0.230, 0.299, 0.754];
        let red = [0.706, 0.016, 0.150];
        assert!(close(diverging(0.0, blue, red), blue, 3e-4));
        assert!(close(diverging(1.0, blue, red), red, 3e-4));
        // Moreland's cool-warm passes through a light grey at the middle.
        let mid = diverging(0.5, blue, red);
        assert!(mid.iter().all(|&v| v > 0.8), "{mid:?}");
        assert!((mid[0] - mid[1]).abs() < 0.01 && (mid[1] - mid[2]).abs() < 0.01);
    }

    #[test]
    fn hsv_wrap_takes_the_short_way() {
        // Magenta-red (h = 0.9) to orange (h = 0.1): wrapping goes through red.
        let a = hsv_to_rgb([0.9, 1.0, 1.0]);
        let b = hsv_to_rgb([0.1, 1.0, 1.0]);
        let wrapped = ColorSpace::Hsv { wrap: true }.interpolate(0.5, a, b);
        assert!(close(wrapped, [1.0, 0.0, 0.0], 1e-12), "{wrapped:?}");
        let plain = ColorSpace::Hsv { wrap: false }.interpolate(0.5, a, b);
        assert!(
            close(plain, hsv_to_rgb([0.5, 1.0, 1.0]), 1e-12),
            "{plain:?}"
        );
    }
}
