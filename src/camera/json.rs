//! The camera's VTK-style JSON form: reading with clear errors, validation, writing.
//!
//! `{"position": [x,y,z], "focal_point": [...], "up": [...], "view_angle": 30,
//! "parallel": false, "parallel_scale": 1.0, "clipping_range": [near, far]}`.
//! position, focal_point and up are required; the rest default as in VTK, a missing
//! clipping range meaning [0, ∞). `far` may be `null` (or `Infinity`) for ∞, which is
//! also how [`Camera::to_json`] writes it. Unknown keys give a warning.

use super::Camera;
use glam::DVec3;
use serde_json::{Map, Value};
use std::borrow::Cow;
use std::path::Path;

/// The keys a camera file may have, in the order `to_json` writes them.
const KEYS: [&str; 7] = [
    "position",
    "focal_point",
    "up",
    "view_angle",
    "parallel",
    "parallel_scale",
    "clipping_range",
];

/// The source named in errors of cameras that do not come from a file.
const NO_FILE: &str = "camera";

/// Stand-ins for the non-standard JSON tokens NaN, Infinity and -Infinity (which Python's
/// `json` writes), so that their key can be named in the error instead of a column.
const NAN_TOKEN: &str = "\u{1}NaN";
const INF_TOKEN: &str = "\u{1}Infinity";
const NEG_INF_TOKEN: &str = "\u{1}-Infinity";

/// What is wrong with a camera file or camera.
#[derive(Debug, thiserror::Error)]
pub enum CameraError {
    #[error("{file}: {source}")]
    Io {
        file: String,
        source: std::io::Error,
    },
    #[error("{file}: not valid JSON: {message}")]
    Syntax { file: String, message: String },
    #[error("{file}: a camera must be a JSON object {{\"position\": ..., ...}}, found {found}")]
    NotAnObject { file: String, found: String },
    #[error("{file}: key \"{key}\": {message}")]
    Key {
        file: String,
        key: String,
        message: String,
    },
}

impl CameraError {
    /// The key the error is about, if it is about one.
    pub fn key(&self) -> Option<&str> {
        match self {
            CameraError::Key { key, .. } => Some(key),
            _ => None,
        }
    }

    fn key_error(file: &str, key: &str, message: impl Into<String>) -> Self {
        CameraError::Key {
            file: file.to_string(),
            key: key.to_string(),
            message: message.into(),
        }
    }

    /// The same error, naming `file` as its source.
    fn in_file(self, name: &str) -> Self {
        match self {
            CameraError::Key { key, message, .. } => CameraError::Key {
                file: name.to_string(),
                key,
                message,
            },
            other => other,
        }
    }
}

impl Camera {
    /// Reads and validates a camera file; returns the camera and warnings (unknown keys).
    pub fn from_json_file(path: impl AsRef<Path>) -> Result<(Camera, Vec<String>), CameraError> {
        let path = path.as_ref();
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| CameraError::Io {
            file: name.clone(),
            source,
        })?;
        Self::from_json_str_named(&text, &name)
    }

    /// Parses and validates camera JSON; errors and warnings name the source "camera".
    pub fn from_json_str(json: &str) -> Result<(Camera, Vec<String>), CameraError> {
        Self::from_json_str_named(json, NO_FILE)
    }

    /// Parses and validates camera JSON, naming `source` (a file name) in errors and
    /// warnings.
    pub fn from_json_str_named(
        json: &str,
        source: &str,
    ) -> Result<(Camera, Vec<String>), CameraError> {
        let value: Value =
            serde_json::from_str(&quote_non_finite(json)).map_err(|e| CameraError::Syntax {
                file: source.to_string(),
                message: e.to_string(),
            })?;
        Self::from_json_value(&value, source)
    }

    /// Reads and validates a camera from parsed JSON (e.g. one embedded in a larger file).
    pub fn from_json_value(
        value: &Value,
        source: &str,
    ) -> Result<(Camera, Vec<String>), CameraError> {
        let Value::Object(map) = value else {
            return Err(CameraError::NotAnObject {
                file: source.to_string(),
                found: kind(value).to_string(),
            });
        };
        let warnings = map
            .keys()
            .filter(|k| !KEYS.contains(&k.as_str()))
            .map(|k| {
                format!(
                    "{source}: unknown key \"{k}\" ignored (known: {})",
                    KEYS.join(", ")
                )
            })
            .collect();
        let f = Fields { map, source };
        let defaults = Camera::new(DVec3::ZERO, DVec3::ZERO, DVec3::ZERO);
        let camera = Camera {
            position: f.vec3("position")?,
            focal_point: f.vec3("focal_point")?,
            up: f.vec3("up")?,
            view_angle: f.number_or("view_angle", defaults.view_angle)?,
            parallel: f.boolean_or("parallel", defaults.parallel)?,
            parallel_scale: f.number_or("parallel_scale", defaults.parallel_scale)?,
            clipping_range: f.clipping_range()?,
        };
        camera.validate().map_err(|e| e.in_file(source))?;
        Ok((camera, warnings))
    }

    /// Checks the camera can shoot rays: finite values, position ≠ focal point, up neither
    /// zero nor parallel to the view direction, view angle in (0, 180), parallel scale
    /// > 0, 0 ≤ near < far (far may be +∞).
    pub fn validate(&self) -> Result<(), CameraError> {
        let err = |key: &str, message: String| Err(CameraError::key_error(NO_FILE, key, message));
        for (key, v) in [
            ("position", self.position),
            ("focal_point", self.focal_point),
            ("up", self.up),
        ] {
            if !v.is_finite() {
                return err(key, format!("{} is not finite", fmt_vec(v)));
            }
        }
        let view = self.focal_point - self.position;
        let scale = self.position.length().max(self.focal_point.length());
        if view.length() <= f64::EPSILON * scale {
            return err(
                "focal_point",
                format!(
                    "equals position {} (the view direction is undefined)",
                    fmt_vec(self.position)
                ),
            );
        }
        if self.up.length() == 0.0 {
            return err("up", "has zero length".to_string());
        }
        // The sine of the angle between up and the view direction.
        let sin = view.normalize().cross(self.up.normalize()).length();
        if sin < 1e-9 {
            return err(
                "up",
                format!(
                    "{} is parallel to the view direction {} (focal_point − position)",
                    fmt_vec(self.up),
                    fmt_vec(view)
                ),
            );
        }
        let a = self.view_angle;
        if !(a.is_finite() && a > 0.0 && a < 180.0) {
            return err(
                "view_angle",
                format!("{a} is outside (0, 180) degrees (the full vertical field of view)"),
            );
        }
        let s = self.parallel_scale;
        if !(s.is_finite() && s > 0.0) {
            return err(
                "parallel_scale",
                format!("{s} must be a finite number > 0 (half the view height)"),
            );
        }
        let (near, far) = self.clipping_range;
        if !(near.is_finite() && near >= 0.0) {
            return err(
                "clipping_range",
                format!("near {near} must be a finite number ≥ 0"),
            );
        }
        if far.is_nan() || far <= near {
            return err(
                "clipping_range",
                format!("near {near} must be less than far {far}"),
            );
        }
        Ok(())
    }

    /// The camera as JSON, every key written, f64 at full (round-trip) precision; far = ∞
    /// is written as `null`, which `from_json_*` reads back as ∞.
    pub fn to_json(&self) -> Value {
        let v = |p: DVec3| Value::from(vec![p.x, p.y, p.z]);
        let number = |x: f64| serde_json::Number::from_f64(x).map_or(Value::Null, Value::Number);
        let mut map = Map::new();
        map.insert("position".into(), v(self.position));
        map.insert("focal_point".into(), v(self.focal_point));
        map.insert("up".into(), v(self.up));
        map.insert("view_angle".into(), number(self.view_angle));
        map.insert("parallel".into(), Value::Bool(self.parallel));
        map.insert("parallel_scale".into(), number(self.parallel_scale));
        let (near, far) = self.clipping_range;
        map.insert(
            "clipping_range".into(),
            Value::Array(vec![number(near), number(far)]),
        );
        Value::Object(map)
    }
}

/// Typed access to the keys of one camera object, with errors naming the key.
struct Fields<'a> {
    map: &'a Map<String, Value>,
    source: &'a str,
}

impl Fields<'_> {
    fn error(&self, key: &str, message: impl Into<String>) -> CameraError {
        CameraError::key_error(self.source, key, message)
    }

    fn vec3(&self, key: &str) -> Result<DVec3, CameraError> {
        let value = self
            .map
            .get(key)
            .ok_or_else(|| self.error(key, "missing (required: position, focal_point, up)"))?;
        let items = match value {
            Value::Array(items) if items.len() == 3 => items,
            _ => {
                return Err(self.error(
                    key,
                    format!("wants an array of 3 numbers, found {}", kind(value)),
                ))
            }
        };
        let mut out = [0.0; 3];
        for (o, item) in out.iter_mut().zip(items) {
            *o = self.finite(key, item)?;
        }
        Ok(DVec3::from_array(out))
    }

    fn number_or(&self, key: &str, default: f64) -> Result<f64, CameraError> {
        match self.map.get(key) {
            None => Ok(default),
            Some(v) => self.finite(key, v),
        }
    }

    fn boolean_or(&self, key: &str, default: bool) -> Result<bool, CameraError> {
        match self.map.get(key) {
            None => Ok(default),
            Some(Value::Bool(b)) => Ok(*b),
            // VTK's own files and some scripts write 0 / 1.
            Some(Value::Number(n)) if n.as_f64() == Some(0.0) => Ok(false),
            Some(Value::Number(n)) if n.as_f64() == Some(1.0) => Ok(true),
            Some(v) => Err(self.error(key, format!("wants true or false, found {}", kind(v)))),
        }
    }

    fn clipping_range(&self) -> Result<(f64, f64), CameraError> {
        const KEY: &str = "clipping_range";
        let value = match self.map.get(KEY) {
            None | Some(Value::Null) => return Ok((0.0, f64::INFINITY)),
            Some(v) => v,
        };
        let items = match value {
            Value::Array(items) if items.len() == 2 => items,
            _ => {
                return Err(self.error(
                    KEY,
                    format!(
                        "wants [near, far] (far may be null for ∞), found {}",
                        kind(value)
                    ),
                ))
            }
        };
        let near = self.finite(KEY, &items[0])?;
        let far = match &items[1] {
            Value::Null => f64::INFINITY,
            Value::String(s) if s == INF_TOKEN => f64::INFINITY,
            v => self.finite(KEY, v)?,
        };
        Ok((near, far))
    }

    fn finite(&self, key: &str, value: &Value) -> Result<f64, CameraError> {
        match value {
            Value::Number(n) => n
                .as_f64()
                .filter(|x| x.is_finite())
                .ok_or_else(|| self.error(key, format!("{n} is not a finite number"))),
            Value::String(s) if s == NAN_TOKEN => Err(self.error(key, "NaN is not allowed")),
            Value::String(s) if s == INF_TOKEN || s == NEG_INF_TOKEN => {
                Err(self.error(key, format!("{} is not allowed", &s[1..])))
            }
            v => Err(self.error(key, format!("wants a number, found {}", kind(v)))),
        }
    }
}

/// Replaces the bare tokens NaN, Infinity and -Infinity outside strings with quoted
/// stand-ins, so that the parse succeeds and the key holding them can be named.
fn quote_non_finite(text: &str) -> Cow<'_, str> {
    if !text.contains("NaN") && !text.contains("Infinity") {
        return Cow::Borrowed(text);
    }
    let mut out = String::with_capacity(text.len() + 16);
    let (mut in_string, mut escaped) = (false, false);
    let mut rest = text;
    while let Some(c) = rest.chars().next() {
        if in_string {
            if escaped {
                escaped = false;
            } else if c == '\\' {
                escaped = true;
            } else if c == '"' {
                in_string = false;
            }
        } else if c == '"' {
            in_string = true;
        } else {
            let replaced = [
                ("NaN", NAN_TOKEN),
                ("-Infinity", NEG_INF_TOKEN),
                ("Infinity", INF_TOKEN),
            ]
            .into_iter()
            .find(|(token, _)| rest.starts_with(token));
            if let Some((token, stand_in)) = replaced {
                out.push('"');
                out.push_str(&stand_in.replace('\u{1}', "\\u0001"));
                out.push('"');
                rest = &rest[token.len()..];
                continue;
            }
        }
        out.push(c);
        rest = &rest[c.len_utf8()..];
    }
    Cow::Owned(out)
}

/// A JSON value's kind, for error messages.
fn kind(value: &Value) -> Cow<'static, str> {
    match value {
        Value::Null => "null".into(),
        Value::Bool(b) => format!("{b}").into(),
        Value::Number(n) => format!("the number {n}").into(),
        Value::String(s) if s.starts_with('\u{1}') => s[1..].to_string().into(),
        Value::String(_) => "a string".into(),
        Value::Array(a) => format!("an array of {}", a.len()).into(),
        Value::Object(_) => "an object".into(),
    }
}

fn fmt_vec(v: DVec3) -> String {
    format!("[{}, {}, {}]", v.x, v.y, v.z)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn non_finite_tokens_are_quoted_outside_strings_only() {
        let text = r#"{"a NaN \" Infinity": [NaN, -Infinity, Infinity, 1.5]}"#;
        let value: Value = serde_json::from_str(&quote_non_finite(text)).unwrap();
        let (key, items) = value.as_object().unwrap().iter().next().unwrap();
        assert_eq!(key, "a NaN \" Infinity");
        let items: Vec<&Value> = items.as_array().unwrap().iter().collect();
        assert_eq!(items[0], NAN_TOKEN);
        assert_eq!(items[1], NEG_INF_TOKEN);
        assert_eq!(items[2], INF_TOKEN);
        assert_eq!(items[3], 1.5);
        assert!(matches!(quote_non_finite("[1, 2]"), Cow::Borrowed(_)));
    }
}
