//! Transfer functions: RGB colour and extinction τ, each piecewise linear in the scalar s
//! (absolute field units) and clamped outside its control points.
//!
//! τ is extinction per unit world length (it may exceed 1). Between two consecutive
//! [`TransferFunction::breakpoints`] both colour and τ are linear in s, which is what the
//! exact integrators rely on.
//!
//! Where they come from ([`load_transfer_function`], [`preset`]):
//! - the simple JSON form `{"color": [[s, r, g, b], ...], "opacity": [[s, tau], ...]}`,
//!   absolute field units; with `--range LO,HI` its control points are stretched from
//!   their own span (the union of colour and opacity points) to [LO, HI];
//! - ParaView's colour-map / opacity preset JSON (one preset object, or an array of them:
//!   the first, or the one named by [`LoadOptions::preset_name`]), evaluated as VTK does
//!   (colour spaces RGB, HSV, Lab, Diverging, Step; opacity midpoint and sharpness),
//!   resampled where not linear to within 1e-4, opacity a mapped to τ = a / d0 like VTK's
//!   unstructured-grid ray integrators. A preset without "Points" gets ParaView's default
//!   opacity, a linear ramp 0 → 1 over the colour points. As ParaView's ApplyPreset does
//!   by default, colour and opacity are each stretched from their own span to `--range`
//!   (default: the field range) unless [`LoadOptions::use_preset_range`] keeps them;
//! - built-in presets ([`preset_names`]) on [0, 1], stretched to `--range` (default: the
//!   field range), τ = a / d0 as for ParaView presets.
//!
//! d0 (ParaView's ScalarOpacityUnitDistance) is the caller's `--unit-distance`, by
//! default [`default_unit_distance`]: about one cell, so a mesh in millimetres and the
//! same mesh in metres look alike. A degenerate field range (lo == hi) is widened to
//! lo ± 0.5 when lo is 0, else lo ± |lo|·1e-3, so presets still have a span to live on.

mod color;
mod curves;
mod json;
mod paraview;
mod presets;

use std::path::{Path, PathBuf};

use serde_json::Value;

pub use color::ColorSpace;
pub use presets::{preset_names, DEFAULT_PRESET};

/// A transfer function. Control points are sorted by s, strictly increasing, and finite;
/// colours are in [0, 1], τ ≥ 0.
#[derive(Debug, Clone, PartialEq)]
pub struct TransferFunction {
    pub color: Vec<(f64, [f64; 3])>,
    pub tau: Vec<(f64, f64)>,
}

impl TransferFunction {
    /// Colour at scalar `s` (clamped outside the control points).
    pub fn color_at(&self, s: f64) -> [f64; 3] {
        let (k, w) = locate(&self.color, s);
        let a = self.color[k].1;
        let b = self.color[(k + 1).min(self.color.len() - 1)].1;
        [0, 1, 2].map(|c| a[c] + w * (b[c] - a[c]))
    }

    /// Extinction τ at scalar `s` (clamped outside the control points).
    pub fn tau_at(&self, s: f64) -> f64 {
        let (k, w) = locate(&self.tau, s);
        let a = self.tau[k].1;
        let b = self.tau[(k + 1).min(self.tau.len() - 1)].1;
        a + w * (b - a)
    }

    /// The sorted union of colour and τ control points: between two consecutive ones
    /// both are linear in s.
    pub fn breakpoints(&self) -> Vec<f64> {
        let mut s: Vec<f64> = self
            .color
            .iter()
            .map(|p| p.0)
            .chain(self.tau.iter().map(|p| p.0))
            .collect();
        s.sort_by(f64::total_cmp);
        s.dedup();
        s
    }

    /// The largest τ anywhere.
    pub fn max_tau(&self) -> f64 {
        self.tau.iter().map(|p| p.1).fold(0.0, f64::max)
    }
}

/// The control point `k` at or below `s` and the weight `w` ∈ [0, 1] towards `k + 1`;
/// clamped: below the first point (0, 0), above the last (last, 0).
fn locate<T>(points: &[(f64, T)], s: f64) -> (usize, f64) {
    let n = points.len();
    if n < 2 || s <= points[0].0 {
        return (0, 0.0);
    }
    if s >= points[n - 1].0 {
        return (n - 1, 0.0);
    }
    let k = points.partition_point(|p| p.0 <= s) - 1;
    (k, (s - points[k].0) / (points[k + 1].0 - points[k].0))
}

impl TransferFunction {
    /// The simple JSON form, `{"color": [[s, r, g, b], ...], "opacity": [[s, tau], ...]}`
    /// in absolute units and τ, for image metadata: loading it back (without `--range`)
    /// gives this transfer function exactly (serde_json writes f64 round-trip exact).
    pub fn to_json(&self) -> Value {
        let color: Vec<Value> = self
            .color
            .iter()
            .map(|(s, c)| Value::from(vec![*s, c[0], c[1], c[2]]))
            .collect();
        let tau: Vec<Value> = self
            .tau
            .iter()
            .map(|(s, t)| Value::from(vec![*s, *t]))
            .collect();
        serde_json::json!({ "color": color, "opacity": tau })
    }

    /// Checks the invariants the renderers rely on: at least one point each, s finite
    /// and strictly increasing, colours in [0, 1], τ finite and ≥ 0.
    pub fn validate(&self) -> Result<(), String> {
        fn increasing<T>(name: &str, pts: &[(f64, T)]) -> Result<(), String> {
            if pts.is_empty() {
                return Err(format!("{name}: no control points"));
            }
            if let Some(i) = pts.iter().position(|p| !p.0.is_finite()) {
                return Err(format!("{name}[{i}]: s is not finite"));
            }
            match pts.windows(2).position(|w| w[1].0 <= w[0].0) {
                Some(i) => Err(format!(
                    "{name}[{}]: s = {} is not greater than the previous {}",
                    i + 1,
                    pts[i + 1].0,
                    pts[i].0
                )),
                None => Ok(()),
            }
        }
        increasing("color", &self.color)?;
        increasing("opacity", &self.tau)?;
        if let Some(i) = self
            .color
            .iter()
            .position(|p| !p.1.iter().all(|v| (0.0..=1.0).contains(v)))
        {
            return Err(format!(
                "color[{i}]: {:?} is outside [0, 1]",
                self.color[i].1
            ));
        }
        if let Some(i) = self
            .tau
            .iter()
            .position(|p| !(p.1.is_finite() && p.1 >= 0.0))
        {
            return Err(format!(
                "opacity[{i}]: tau = {} is not finite and >= 0",
                self.tau[i].1
            ));
        }
        Ok(())
    }
}

/// What loading a transfer function needs to know about the field and the command line.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TfContext {
    /// The rendered field's [min, max].
    pub field_range: (f64, f64),
    /// `--range LO,HI`, if given.
    pub range: Option<(f64, f64)>,
    /// d0, ParaView's ScalarOpacityUnitDistance (`--unit-distance`, by default
    /// [`default_unit_distance`]): opacity a becomes extinction τ = a / d0.
    pub unit_distance: f64,
}

impl TfContext {
    /// The range presets are stretched to: `--range` if given, else the field range
    /// (widened when degenerate, see the module documentation).
    pub fn target_range(&self) -> Result<(f64, f64), TfError> {
        if let Some(r) = self.checked_range()? {
            return Ok(r);
        }
        let (lo, hi) = self.field_range;
        if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
            return Err(TfError::BadFieldRange { lo, hi });
        }
        Ok(widen(lo, hi))
    }

    /// `--range`, checked: finite, LO < HI, and HI − LO finite.
    pub fn checked_range(&self) -> Result<Option<(f64, f64)>, TfError> {
        let Some((lo, hi)) = self.range else {
            return Ok(None);
        };
        let problem = if !(lo.is_finite() && hi.is_finite()) {
            "LO and HI must be finite"
        } else if lo >= hi {
            "LO must be less than HI"
        } else if !(hi - lo).is_finite() {
            "HI - LO overflows"
        } else {
            return Ok(Some((lo, hi)));
        };
        Err(TfError::BadRange {
            lo,
            hi,
            problem: problem.to_string(),
        })
    }

    /// d0, checked: finite and > 0.
    pub fn checked_unit_distance(&self) -> Result<f64, TfError> {
        let d0 = self.unit_distance;
        if d0.is_finite() && d0 > 0.0 {
            Ok(d0)
        } else {
            Err(TfError::BadUnitDistance(d0))
        }
    }
}

/// A degenerate range lo == hi widened so a preset has a span: ±0.5 at 0, else ±|lo|·1e-3.
fn widen(lo: f64, hi: f64) -> (f64, f64) {
    if lo < hi {
        return (lo, hi);
    }
    let w = if lo == 0.0 { 0.5 } else { lo.abs() * 1e-3 };
    (lo - w, lo + w)
}

/// d0 by default: the bounding-box diagonal over the cube root of the number of tets,
/// about one cell, like ParaView's data-derived ScalarOpacityUnitDistance. An empty or
/// degenerate mesh gets 1.
pub fn default_unit_distance(bounds_diagonal: f64, n_tets: usize) -> f64 {
    let d0 = bounds_diagonal / (n_tets.max(1) as f64).cbrt();
    if d0.is_finite() && d0 > 0.0 {
        d0
    } else {
        1.0
    }
}

/// Parses `--range LO,HI` (two numbers, comma-separated) and checks it.
pub fn parse_range(text: &str) -> Result<(f64, f64), TfError> {
    let syntax = || TfError::RangeSyntax {
        text: text.to_string(),
    };
    let (a, b) = text.split_once(',').ok_or_else(syntax)?;
    let lo: f64 = a.trim().parse().map_err(|_| syntax())?;
    let hi: f64 = b.trim().parse().map_err(|_| syntax())?;
    let ctx = TfContext {
        field_range: (lo, hi),
        range: Some((lo, hi)),
        unit_distance: 1.0,
    };
    ctx.checked_range()?.ok_or_else(syntax)
}

/// Choices for ParaView preset files.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct LoadOptions {
    /// Which preset of a ParaView preset array to take, by "Name" (exact, else
    /// case-insensitive); `None` takes the first.
    pub preset_name: Option<String>,
    /// Keep a ParaView preset's own x values instead of stretching them to the field
    /// range (ParaView's "use preset range"); an explicit `--range` still stretches.
    pub use_preset_range: bool,
}

/// A transfer function and where it came from.
#[derive(Debug, Clone, PartialEq)]
pub struct LoadedTf {
    pub tf: TransferFunction,
    /// For image metadata: the file or preset, the form, the range it was stretched to
    /// and d0.
    pub source: String,
    /// Things the user should hear about that did not stop the load (colours clamped).
    pub warnings: Vec<String>,
}

impl LoadedTf {
    /// `{"source": ..., "transfer_function": {"color": ..., "opacity": ...}}`.
    pub fn metadata(&self) -> Value {
        serde_json::json!({ "source": self.source, "transfer_function": self.tf.to_json() })
    }
}

/// Why a transfer function could not be had. Errors from a file start with its name.
#[derive(Debug, thiserror::Error)]
pub enum TfError {
    #[error("{}: cannot read: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{origin}: not valid JSON at line {line}, column {column}: {message}")]
    Json {
        origin: String,
        line: usize,
        column: usize,
        message: String,
    },
    /// A key (and index) with a problem, e.g. `opacity[3]: s = 0.2 is not greater than
    /// the previous 0.5`. Indices count from 0.
    #[error("{origin}: {key}: {problem}")]
    Invalid {
        origin: String,
        key: String,
        problem: String,
    },
    #[error("unknown preset {name:?}; known presets: {known}")]
    UnknownPreset { name: String, known: String },
    #[error("--range {lo},{hi}: {problem}")]
    BadRange { lo: f64, hi: f64, problem: String },
    #[error("--range {text:?}: expected LO,HI (two numbers separated by a comma)")]
    RangeSyntax { text: String },
    #[error("field range [{lo}, {hi}] is not finite and ordered")]
    BadFieldRange { lo: f64, hi: f64 },
    #[error("unit distance d0 = {0}: must be finite and greater than 0")]
    BadUnitDistance(f64),
}

/// Loads the transfer function in `path` (simple or ParaView form, told apart by its
/// keys; see the module documentation).
pub fn load_transfer_function(path: &Path, ctx: &TfContext) -> Result<LoadedTf, TfError> {
    load_transfer_function_with(path, ctx, &LoadOptions::default())
}

/// [`load_transfer_function`] with a choice of ParaView preset and range handling.
pub fn load_transfer_function_with(
    path: &Path,
    ctx: &TfContext,
    opts: &LoadOptions,
) -> Result<LoadedTf, TfError> {
    let text = std::fs::read_to_string(path).map_err(|source| TfError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    parse_transfer_function(&text, &path.display().to_string(), ctx, opts)
}

/// Parses transfer-function JSON `text`; `origin` (a file name) starts every error.
pub fn parse_transfer_function(
    text: &str,
    origin: &str,
    ctx: &TfContext,
    opts: &LoadOptions,
) -> Result<LoadedTf, TfError> {
    let value = json::parse_json(text, origin)?;
    let obj = match &value {
        Value::Object(o) => o,
        Value::Array(items) => select(items, origin, opts.preset_name.as_deref())?,
        v => {
            return Err(json::invalid(
                origin,
                "(top level)",
                format!(
                    "expected an object (simple or ParaView form) or an array of ParaView \
                     presets, got {}",
                    json::kind(v)
                ),
            ))
        }
    };
    if paraview::is_paraview(obj) {
        return from_paraview(paraview::parse(obj, origin)?, origin, ctx, opts);
    }
    if !(obj.contains_key("color") || obj.contains_key("opacity")) {
        return Err(json::invalid(
            origin,
            "(top level)",
            "neither the simple form (\"color\" and \"opacity\") nor a ParaView preset \
             (\"RGBPoints\")",
        ));
    }
    let mut tf = json::parse_simple(obj, origin)?;
    let mut source = format!("{origin} (simple, absolute units");
    if let Some(to) = ctx.checked_range()? {
        let from = union_span(&tf);
        stretch(&mut tf.color, from, to);
        stretch(&mut tf.tau, from, to);
        source = format!(
            "{origin} (simple, stretched from {} to {}",
            show(from),
            show(to)
        );
    }
    source.push(')');
    finish(tf, origin, source, Vec::new())
}

/// The preset of a ParaView array named `name`, or the first.
fn select<'a>(
    items: &'a [Value],
    origin: &str,
    name: Option<&str>,
) -> Result<&'a serde_json::Map<String, Value>, TfError> {
    let objects: Vec<(usize, &serde_json::Map<String, Value>)> = items
        .iter()
        .enumerate()
        .filter_map(|(i, v)| v.as_object().map(|o| (i, o)))
        .collect();
    let name_of = |o: &serde_json::Map<String, Value>| {
        o.get("Name")
            .and_then(Value::as_str)
            .unwrap_or("")
            .to_string()
    };
    let Some(want) = name else {
        return match items.first() {
            None => Err(json::invalid(
                origin,
                "(top level)",
                "an empty array of presets",
            )),
            Some(Value::Object(o)) => Ok(o),
            Some(v) => Err(json::invalid(
                origin,
                "[0]",
                format!("expected a preset object, got {}", json::kind(v)),
            )),
        };
    };
    let found = objects
        .iter()
        .find(|(_, o)| name_of(o) == want)
        .or_else(|| {
            objects
                .iter()
                .find(|(_, o)| name_of(o).eq_ignore_ascii_case(want))
        });
    if let Some((_, o)) = found {
        return Ok(o);
    }
    let names: Vec<String> = objects
        .iter()
        .map(|(_, o)| format!("{:?}", name_of(o)))
        .collect();
    let shown = if names.len() > 20 {
        format!("{}, ... ({} in all)", names[..20].join(", "), names.len())
    } else {
        names.join(", ")
    };
    Err(json::invalid(
        origin,
        "Name",
        format!("no preset named {want:?}; the file has {shown}"),
    ))
}

fn from_paraview(
    pv: paraview::Preset,
    origin: &str,
    ctx: &TfContext,
    opts: &LoadOptions,
) -> Result<LoadedTf, TfError> {
    let d0 = ctx.checked_unit_distance()?;
    let target = match ctx.checked_range()? {
        Some(r) => Some(r),
        None if opts.use_preset_range => None,
        None => Some(ctx.target_range()?),
    };
    let mut tf = TransferFunction {
        color: pv.color_points(),
        tau: pv.tau_points(d0),
    };
    let label = match &pv.name {
        Some(n) => format!("ParaView preset {n:?}"),
        None => "ParaView preset".to_string(),
    };
    let placed = match target {
        Some(to) => {
            stretch(&mut tf.color, pv.color_span(), to);
            stretch(&mut tf.tau, pv.opacity_span(), to);
            format!("stretched to {}", show(to))
        }
        None => "at its own range".to_string(),
    };
    let source = format!(
        "{origin} ({label}, {} colour space, {placed}, d0 = {d0})",
        pv.space.paraview_name()
    );
    finish(tf, origin, source, pv.warnings)
}

/// The built-in preset `name` (see [`preset_names`]) on `--range` or the field range.
pub fn preset(name: &str, ctx: &TfContext) -> Result<LoadedTf, TfError> {
    let Some(b) = presets::find(name) else {
        let known: Vec<&str> = preset_names().iter().map(|p| p.0).collect();
        return Err(TfError::UnknownPreset {
            name: name.to_string(),
            known: known.join(", "),
        });
    };
    let d0 = ctx.checked_unit_distance()?;
    let to = ctx.target_range()?;
    let nodes: Vec<(f64, [f64; 3])> = b.color.iter().map(|p| (p[0], [p[1], p[2], p[3]])).collect();
    let mut tf = TransferFunction {
        color: curves::color_points(&nodes, b.space),
        tau: curves::opacity_points(b.opacity)
            .into_iter()
            .map(|(x, a)| (x, a / d0))
            .collect(),
    };
    stretch(&mut tf.color, (0.0, 1.0), to);
    stretch(&mut tf.tau, (0.0, 1.0), to);
    let source = format!("preset {} on {}, d0 = {d0}", b.name, show(to));
    finish(tf, &format!("preset {}", b.name), source, Vec::new())
}

/// The span of the union of colour and τ control points.
fn union_span(tf: &TransferFunction) -> (f64, f64) {
    let first = tf.color[0].0.min(tf.tau[0].0);
    let last = tf.color[tf.color.len() - 1]
        .0
        .max(tf.tau[tf.tau.len() - 1].0);
    (first, last)
}

/// Maps s linearly from `from` onto `to` (the ends exactly). Points that rounding makes
/// collide are merged, the later one kept.
fn stretch<T: Copy>(points: &mut Vec<(f64, T)>, from: (f64, f64), to: (f64, f64)) {
    // Zero width: a constant function, nowhere to stretch from. Same span: keep s
    // bit-exact ((s − a)·1 + a can differ from s in the last place).
    if from.1 <= from.0 || from == to {
        return;
    }
    let k = (to.1 - to.0) / (from.1 - from.0);
    for p in points.iter_mut() {
        p.0 = if p.0 == from.0 {
            to.0
        } else if p.0 == from.1 {
            to.1
        } else {
            to.0 + (p.0 - from.0) * k
        };
    }
    let mut out: Vec<(f64, T)> = Vec::with_capacity(points.len());
    for &p in points.iter() {
        match out.last_mut() {
            Some(last) if p.0 <= last.0 => *last = (last.0, p.1),
            _ => out.push(p),
        }
    }
    *points = out;
}

fn show(r: (f64, f64)) -> String {
    format!("[{}, {}]", r.0, r.1)
}

/// Final check of a built transfer function.
fn finish(
    tf: TransferFunction,
    origin: &str,
    source: String,
    warnings: Vec<String>,
) -> Result<LoadedTf, TfError> {
    tf.validate()
        .map_err(|problem| json::invalid(origin, "(result)", problem))?;
    Ok(LoadedTf {
        tf,
        source,
        warnings,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unit_distance_is_about_one_cell() {
        let d0 = default_unit_distance(2.0 * 3f64.sqrt(), 148_453);
        assert!((d0 - 2.0 * 3f64.sqrt() / 148_453f64.cbrt()).abs() < 1e-15);
        assert_eq!(default_unit_distance(8.0, 0), 8.0);
        assert_eq!(default_unit_distance(0.0, 10), 1.0);
        assert_eq!(default_unit_distance(f64::NAN, 10), 1.0);
    }

    #[test]
    fn degenerate_field_ranges_are_widened() {
        assert_eq!(widen(0.0, 0.0), (-0.5, 0.5));
        assert_eq!(widen(2.0, 2.0), (1.998, 2.002));
        assert_eq!(widen(-1.0, 3.0), (-1.0, 3.0));
        let ctx = TfContext {
            field_range: (f64::NAN, 1.0),
            range: None,
            unit_distance: 1.0,
        };
        assert!(matches!(
            ctx.target_range(),
            Err(TfError::BadFieldRange { .. })
        ));
    }

    #[test]
    fn range_argument() {
        assert_eq!(parse_range("0.5, 2").ok(), Some((0.5, 2.0)));
        assert_eq!(parse_range("-1e3,1e3").ok(), Some((-1000.0, 1000.0)));
        for bad in ["1", "a,b", "2,1", "1,1", "nan,1", "inf,1", "-1e308,1e308"] {
            assert!(parse_range(bad).is_err(), "{bad}");
        }
        let err = parse_range("2,1").expect_err("reversed").to_string();
        assert!(err.contains("LO must be less than HI"), "{err}");
    }

    #[test]
    fn stretch_maps_ends_exactly_and_merges_collisions() {
        let mut pts = vec![(1.0, 'a'), (2.0, 'b'), (3.0, 'c')];
        stretch(&mut pts, (1.0, 3.0), (10.0, 20.0));
        assert_eq!(pts, vec![(10.0, 'a'), (15.0, 'b'), (20.0, 'c')]);
        let mut tight = vec![(0.0, 'a'), (1e-17, 'b'), (1.0, 'c')];
        stretch(&mut tight, (0.0, 1.0), (1e16, 1e16 + 2.0));
        assert_eq!(tight, vec![(1e16, 'b'), (1e16 + 2.0, 'c')]);
        let mut same = vec![(-1.0, 'a'), (0.3, 'b'), (1.0, 'c')];
        stretch(&mut same, (-1.0, 1.0), (-1.0, 1.0));
        assert_eq!(same[1].0, 0.3);
    }

    #[test]
    fn json_round_trip_is_exact() {
        let tf = TransferFunction {
            color: vec![(0.1, [0.1, 0.2, 1.0 / 3.0]), (0.7, [1.0, 0.0, 0.5])],
            tau: vec![(-0.25, 2.0 / 7.0), (0.9, 11.5)],
        };
        let text = tf.to_json().to_string();
        let ctx = TfContext {
            field_range: (0.0, 1.0),
            range: None,
            unit_distance: 1.0,
        };
        let back = parse_transfer_function(&text, "m.json", &ctx, &LoadOptions::default());
        assert_eq!(back.map(|l| l.tf).ok(), Some(tf));
    }

    #[test]
    fn validate_catches_broken_literals() {
        let ok = TransferFunction {
            color: vec![(0.0, [0.0; 3])],
            tau: vec![(0.0, 0.0)],
        };
        assert!(ok.validate().is_ok());
        let mut bad = ok.clone();
        bad.tau.push((0.0, 1.0));
        assert!(bad.validate().is_err());
        let mut bad = ok.clone();
        bad.color[0].1[1] = 1.5;
        assert!(bad.validate().is_err());
        let mut bad = ok;
        bad.tau[0].1 = f64::INFINITY;
        assert!(bad.validate().is_err());
    }
}
