//! ParaView colour-map / opacity presets (the JSON ParaView's "Choose Preset" dialog
//! imports and exports): "RGBPoints" [x, r, g, b]×n with "ColorSpace", optional
//! "Points" [x, a, midpoint, sharpness]×n for the scalar opacity, and ParaView's
//! bookkeeping keys ("Name", "NanColor", "Creator", "DefaultMap", ...) ignored.
//!
//! Evaluation is VTK's (vtkColorTransferFunction, vtkPiecewiseFunction); the curves go
//! through [`super::curves`] to become piecewise linear. Opacity a becomes extinction
//! τ = a / d0 as in VTK's unstructured-grid ray integrators, d0 being ParaView's
//! ScalarOpacityUnitDistance.

use serde_json::{Map, Value};

use super::color::ColorSpace;
use super::curves;
use super::json::{invalid, kind, number};
use super::TfError;

/// A ParaView preset as read, before resampling.
#[derive(Debug, Clone)]
pub(crate) struct Preset {
    /// "Name", if it has one.
    pub name: Option<String>,
    pub space: ColorSpace,
    /// `(x, rgb)`, x non-decreasing (equal x = a jump), colours clamped to [0, 1].
    pub color: Vec<(f64, [f64; 3])>,
    /// `[x, a, midpoint, sharpness]`, x non-decreasing; `None` when the preset has none.
    pub opacity: Option<Vec<[f64; 4]>>,
    /// Things worth telling the user (colours clamped).
    pub warnings: Vec<String>,
}

/// Whether `obj` looks like a ParaView preset rather than the simple form.
pub(crate) fn is_paraview(obj: &Map<String, Value>) -> bool {
    ["RGBPoints", "IndexedColors", "Points"]
        .iter()
        .any(|k| obj.contains_key(*k))
}

/// Reads a ParaView preset object. `origin` names the file in errors.
pub(crate) fn parse(obj: &Map<String, Value>, origin: &str) -> Result<Preset, TfError> {
    let name = obj.get("Name").and_then(Value::as_str).map(str::to_string);
    if !obj.contains_key("RGBPoints") {
        let problem = if obj.contains_key("IndexedColors") {
            "missing: categorical presets (\"IndexedColors\" only) are not supported"
        } else {
            "missing: an opacity-only preset (\"Points\") needs a colour map to go with it"
        };
        return Err(invalid(origin, "RGBPoints", problem));
    }
    if obj.get("UseLogScale").is_some_and(truthy) {
        return Err(invalid(
            origin,
            "UseLogScale",
            "log-scale presets are not supported (the colour map must be linear in s)",
        ));
    }
    let hsv_wrap = obj.get("HSVWrap").is_some_and(truthy);
    let space = match obj.get("ColorSpace") {
        // ParaView's colour transfer function defaults to Lab.
        None => ColorSpace::Lab,
        Some(Value::String(s)) => ColorSpace::from_paraview(s, hsv_wrap).ok_or_else(|| {
            invalid(
                origin,
                "ColorSpace",
                format!(
                    "{s:?} is not supported (use \"RGB\", \"HSV\", \"Lab\", \"Diverging\" \
                     or \"Step\")"
                ),
            )
        })?,
        Some(v) => {
            return Err(invalid(
                origin,
                "ColorSpace",
                format!("expected a string, got {}", kind(v)),
            ))
        }
    };
    let mut warnings = Vec::new();
    let color = quads(obj, "RGBPoints", "[x, r, g, b]", origin)?
        .into_iter()
        .enumerate()
        .map(|(i, [x, r, g, b])| {
            let rgb = [r, g, b];
            let clamped = rgb.map(|v| v.clamp(0.0, 1.0));
            if clamped != rgb {
                warnings.push(format!(
                    "{origin}: RGBPoints point {i}: colour {rgb:?} clamped to [0, 1]"
                ));
            }
            (x, clamped)
        })
        .collect();
    let opacity = match obj.get("Points") {
        None => None,
        Some(_) => {
            let pts = quads(obj, "Points", "[x, a, midpoint, sharpness]", origin)?;
            for (i, [_, a, mid, sharp]) in pts.iter().enumerate() {
                let at = format!("Points point {i}");
                if *a < 0.0 {
                    return Err(invalid(origin, at, format!("opacity {a} is negative")));
                }
                if !(0.0..=1.0).contains(mid) {
                    return Err(invalid(
                        origin,
                        at,
                        format!("midpoint {mid} is outside [0, 1]"),
                    ));
                }
                if !(0.0..=1.0).contains(sharp) {
                    return Err(invalid(
                        origin,
                        at,
                        format!("sharpness {sharp} is outside [0, 1]"),
                    ));
                }
            }
            Some(pts)
        }
    };
    Ok(Preset {
        name,
        space,
        color,
        opacity,
        warnings,
    })
}

/// ParaView writes flags as booleans or as 0 / 1.
fn truthy(v: &Value) -> bool {
    v.as_bool()
        .unwrap_or_else(|| v.as_f64().is_some_and(|x| x != 0.0))
}

/// `obj[key]` as a flat array of 4-tuples of finite numbers, x non-decreasing.
fn quads(
    obj: &Map<String, Value>,
    key: &str,
    shape: &str,
    origin: &str,
) -> Result<Vec<[f64; 4]>, TfError> {
    let items = super::json::array(obj, key, origin, "ParaView presets need it")?;
    if items.is_empty() {
        return Err(invalid(origin, key, "needs at least one control point"));
    }
    if items.len() % 4 != 0 {
        return Err(invalid(
            origin,
            key,
            format!(
                "has {} numbers, not a multiple of 4 (flat {shape} per point)",
                items.len()
            ),
        ));
    }
    let mut out: Vec<[f64; 4]> = Vec::with_capacity(items.len() / 4);
    for (i, chunk) in items.chunks_exact(4).enumerate() {
        let mut q = [0.0; 4];
        for (j, v) in chunk.iter().enumerate() {
            q[j] = number(v, origin, &format!("{key}[{}] (point {i})", 4 * i + j))?;
        }
        if let Some(prev) = out.last() {
            if q[0] < prev[0] {
                return Err(invalid(
                    origin,
                    format!("{key} point {i}"),
                    format!(
                        "x = {} is less than the previous {} (points must be in \
                         non-decreasing order)",
                        q[0], prev[0]
                    ),
                ));
            }
        }
        out.push(q);
    }
    Ok(out)
}

impl Preset {
    /// The span of the colour nodes.
    pub fn color_span(&self) -> (f64, f64) {
        (self.color[0].0, self.color[self.color.len() - 1].0)
    }

    /// The span of the opacity nodes (the colour span when there are none).
    pub fn opacity_span(&self) -> (f64, f64) {
        match &self.opacity {
            Some(p) => (p[0][0], p[p.len() - 1][0]),
            None => self.color_span(),
        }
    }

    /// The opacity nodes, or the default: a linear ramp from 0 at the first colour
    /// point to 1 at the last (a constant 1 if the colour map is a single point).
    pub fn opacity_nodes(&self) -> Vec<[f64; 4]> {
        match &self.opacity {
            Some(p) => p.clone(),
            None => {
                let (lo, hi) = self.color_span();
                if hi > lo {
                    vec![[lo, 0.0, 0.5, 0.0], [hi, 1.0, 0.5, 0.0]]
                } else {
                    vec![[lo, 1.0, 0.5, 0.0]]
                }
            }
        }
    }

    /// Resampled colour points in the preset's own units.
    pub fn color_points(&self) -> Vec<(f64, [f64; 3])> {
        curves::color_points(&self.color, self.space)
    }

    /// Resampled extinction points τ = a / d0 in the preset's own units.
    pub fn tau_points(&self, unit_distance: f64) -> Vec<(f64, f64)> {
        curves::opacity_points(&self.opacity_nodes())
            .into_iter()
            .map(|(x, a)| (x, a / unit_distance))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn obj(text: &str) -> Map<String, Value> {
        match serde_json::from_str(text) {
            Ok(Value::Object(o)) => o,
            _ => panic!("fixture is not an object"),
        }
    }

    #[test]
    fn reads_cool_to_warm_as_paraview_ships_it() {
        let o = obj(r#"{"ColorSpace": "Diverging", "Name": "Cool to Warm",
            "NanColor": [1, 1, 0], "DefaultMap": true,
            "RGBPoints": [0, 0.23137254902, 0.298039215686, 0.752941176471,
                          0.5, 0.865, 0.865, 0.865,
                          1, 0.705882352941, 0.0156862745098, 0.149019607843]}"#);
        assert!(is_paraview(&o));
        let p = parse(&o, "cw.json").expect("valid");
        assert_eq!(p.name.as_deref(), Some("Cool to Warm"));
        assert_eq!(p.space, ColorSpace::Diverging);
        assert_eq!(p.color.len(), 3);
        assert!(p.opacity.is_none());
        assert_eq!(
            p.opacity_nodes(),
            vec![[0.0, 0.0, 0.5, 0.0], [1.0, 1.0, 0.5, 0.0]]
        );
        let pts = p.color_points();
        assert!(pts.len() > 3 && pts.windows(2).all(|w| w[0].0 < w[1].0));
    }

    #[test]
    fn bad_presets_are_named() {
        let cases = [
            (
                r#"{"IndexedColors": [1, 0, 0]}"#,
                "RGBPoints: missing: categorical",
            ),
            (
                r#"{"Name": "o", "Points": [0, 0, 0.5, 0]}"#,
                "RGBPoints: missing: an opacity-only",
            ),
            (r#"{"RGBPoints": [0, 0, 0]}"#, "not a multiple of 4"),
            (r#"{"RGBPoints": []}"#, "at least one"),
            (
                r#"{"RGBPoints": [1, 0, 0, 0, 0, 1, 1, 1]}"#,
                "RGBPoints point 1: x = 0 is less",
            ),
            (
                r#"{"RGBPoints": [0, 0, 0, 0], "ColorSpace": "Lab/CIEDE2000"}"#,
                "not supported",
            ),
            (
                r#"{"RGBPoints": [0, 0, 0, "a"]}"#,
                "RGBPoints[3] (point 0): expected a number",
            ),
            (
                r#"{"RGBPoints": [0, 0, 0, 0], "Points": [0, -1, 0.5, 0]}"#,
                "opacity -1 is negative",
            ),
            (
                r#"{"RGBPoints": [0, 0, 0, 0], "Points": [0, 1, 1.5, 0]}"#,
                "midpoint 1.5",
            ),
            (
                r#"{"RGBPoints": [0, 0, 0, 0], "Points": [0, 1, 0.5, 2]}"#,
                "sharpness 2",
            ),
            (
                r#"{"RGBPoints": [0, 0, 0, 0], "UseLogScale": true}"#,
                "log-scale",
            ),
        ];
        for (text, want) in cases {
            let err = parse(&obj(text), "p.json").expect_err(text).to_string();
            assert!(
                err.starts_with("p.json: ") && err.contains(want),
                "{text}: {err}"
            );
        }
    }

    #[test]
    fn out_of_range_colours_are_clamped_with_a_warning() {
        let p = parse(&obj(r#"{"RGBPoints": [0, 1.2, 0, -0.1]}"#), "w.json").expect("valid");
        assert_eq!(p.color[0].1, [1.0, 0.0, 0.0]);
        assert_eq!(p.warnings.len(), 1);
    }
}
