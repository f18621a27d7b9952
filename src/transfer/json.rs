//! Reading transfer-function JSON: the parse itself (line and column, and a word on
//! NaN / Infinity, which JSON cannot spell), the simple `{"color", "opacity"}` form, and
//! the helpers both forms use to name the key, the index and the problem in an error.

use serde_json::{Map, Value};

use super::{TfError, TransferFunction};

/// Parses `text` as JSON; `origin` (a file name) goes into the error. Numbers are read
/// correctly rounded (see [`exact`]), so what [`TransferFunction::to_json`] wrote reads
/// back bit for bit.
pub(crate) fn parse_json(text: &str, origin: &str) -> Result<Value, TfError> {
    let value: Value = serde_json::from_str(text).map_err(|e| {
        let (line, column) = (e.line(), e.column());
        let mut message = e.to_string();
        // serde_json appends " at line L column C"; the error says so itself.
        if let Some(cut) = message.rfind(" at line ") {
            message.truncate(cut);
        }
        if non_finite_literal_at(text, line, column) {
            message
                .push_str(" (NaN and Infinity are not JSON numbers: every value must be finite)");
        }
        TfError::Json {
            origin: origin.to_string(),
            line,
            column,
            message,
        }
    })?;
    Ok(exact(text).unwrap_or(value))
}

/// `text` (already known to be valid JSON) read again with every non-integer number
/// parsed by Rust's correctly rounded `str::parse`: serde_json without its
/// `float_roundtrip` feature can land one ulp off.
fn exact(text: &str) -> Option<Value> {
    let mut r = Reader {
        text,
        b: text.as_bytes(),
        i: 0,
    };
    let v = r.value()?;
    r.ws();
    (r.i == r.b.len()).then_some(v)
}

/// A minimal reader for valid JSON (serde_json has checked the syntax and the depth).
struct Reader<'a> {
    text: &'a str,
    b: &'a [u8],
    i: usize,
}

impl Reader<'_> {
    fn ws(&mut self) {
        while self.b.get(self.i).is_some_and(|c| c.is_ascii_whitespace()) {
            self.i += 1;
        }
    }

    fn eat(&mut self, c: u8) -> bool {
        self.ws();
        let hit = self.b.get(self.i) == Some(&c);
        if hit {
            self.i += 1;
        }
        hit
    }

    fn value(&mut self) -> Option<Value> {
        self.ws();
        match *self.b.get(self.i)? {
            b'{' => {
                self.i += 1;
                let mut map = Map::new();
                if self.eat(b'}') {
                    return Some(Value::Object(map));
                }
                loop {
                    self.ws();
                    let key = self.string()?;
                    if !self.eat(b':') {
                        return None;
                    }
                    map.insert(key, self.value()?);
                    if self.eat(b'}') {
                        return Some(Value::Object(map));
                    }
                    if !self.eat(b',') {
                        return None;
                    }
                }
            }
            b'[' => {
                self.i += 1;
                let mut items = Vec::new();
                if self.eat(b']') {
                    return Some(Value::Array(items));
                }
                loop {
                    items.push(self.value()?);
                    if self.eat(b']') {
                        return Some(Value::Array(items));
                    }
                    if !self.eat(b',') {
                        return None;
                    }
                }
            }
            b'"' => self.string().map(Value::String),
            b't' => self.word("true", Value::Bool(true)),
            b'f' => self.word("false", Value::Bool(false)),
            b'n' => self.word("null", Value::Null),
            _ => self.number(),
        }
    }

    fn word(&mut self, w: &str, v: Value) -> Option<Value> {
        let hit = self.text[self.i..].starts_with(w);
        self.i += w.len();
        hit.then_some(v)
    }

    /// A string literal, escapes decoded by serde_json.
    fn string(&mut self) -> Option<String> {
        let start = self.i;
        if self.b.get(self.i) != Some(&b'"') {
            return None;
        }
        self.i += 1;
        while let Some(&c) = self.b.get(self.i) {
            match c {
                b'\\' => self.i += 2,
                b'"' => {
                    self.i += 1;
                    return serde_json::from_str(&self.text[start..self.i]).ok();
                }
                _ => self.i += 1,
            }
        }
        None
    }

    fn number(&mut self) -> Option<Value> {
        let start = self.i;
        while self
            .b
            .get(self.i)
            .is_some_and(|c| matches!(c, b'-' | b'+' | b'.' | b'e' | b'E' | b'0'..=b'9'))
        {
            self.i += 1;
        }
        let t = &self.text[start..self.i];
        // Integers keep serde_json's integer representation.
        if let Ok(n) = t.parse::<i64>() {
            return Some(Value::from(n));
        }
        if let Ok(n) = t.parse::<u64>() {
            return Some(Value::from(n));
        }
        serde_json::Number::from_f64(t.parse::<f64>().ok()?).map(Value::Number)
    }
}

/// Whether a `NaN` / `Infinity` literal sits at (or just before) 1-based `line`:`column`.
fn non_finite_literal_at(text: &str, line: usize, column: usize) -> bool {
    let Some(l) = text.lines().nth(line.saturating_sub(1)) else {
        return false;
    };
    let start = l
        .char_indices()
        .nth(column.saturating_sub(2))
        .map_or(l.len(), |(i, _)| i);
    let tail = l[start..].trim_start_matches(|c: char| !c.is_ascii_alphabetic());
    ["NaN", "nan", "Infinity", "inf"]
        .iter()
        .any(|w| tail.starts_with(w))
}

/// An [`TfError::Invalid`] for `origin`.
pub(crate) fn invalid(origin: &str, key: impl Into<String>, problem: impl Into<String>) -> TfError {
    TfError::Invalid {
        origin: origin.to_string(),
        key: key.into(),
        problem: problem.into(),
    }
}

/// What kind of JSON value `v` is, for messages.
pub(crate) fn kind(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "an object",
    }
}

/// `v` as a finite number, or an error naming `key`.
pub(crate) fn number(v: &Value, origin: &str, key: &str) -> Result<f64, TfError> {
    match v.as_f64() {
        Some(x) if x.is_finite() => Ok(x),
        Some(x) => Err(invalid(origin, key, format!("{x} is not a finite number"))),
        None => Err(invalid(
            origin,
            key,
            format!("expected a number, got {}", kind(v)),
        )),
    }
}

/// `obj[key]` as an array, or an error saying it is missing or what it is instead.
pub(crate) fn array<'a>(
    obj: &'a Map<String, Value>,
    key: &str,
    origin: &str,
    why: &str,
) -> Result<&'a Vec<Value>, TfError> {
    match obj.get(key) {
        None => Err(invalid(origin, key, format!("missing ({why})"))),
        Some(Value::Array(a)) => Ok(a),
        Some(v) => Err(invalid(
            origin,
            key,
            format!("expected an array, got {}", kind(v)),
        )),
    }
}

/// The simple form: `{"color": [[s, r, g, b], ...], "opacity": [[s, tau], ...]}` in
/// absolute field units, τ per unit world length. Both keys are required, each with at
/// least one point; s strictly increasing and finite; colours in [0, 1]; τ ≥ 0. Other
/// keys are ignored.
pub(crate) fn parse_simple(
    obj: &Map<String, Value>,
    origin: &str,
) -> Result<TransferFunction, TfError> {
    const WHY: &str = "a simple transfer function needs \"color\" and \"opacity\"";
    let color_rows = rows::<4>(
        array(obj, "color", origin, WHY)?,
        "color",
        "[s, r, g, b]",
        origin,
    )?;
    let tau_rows = rows::<2>(
        array(obj, "opacity", origin, WHY)?,
        "opacity",
        "[s, tau]",
        origin,
    )?;
    for (i, row) in color_rows.iter().enumerate() {
        for (c, name) in ["r", "g", "b"].iter().enumerate() {
            let v = row[c + 1];
            if !(0.0..=1.0).contains(&v) {
                return Err(invalid(
                    origin,
                    format!("color[{i}]"),
                    format!("{name} = {v} is outside [0, 1]"),
                ));
            }
        }
    }
    for (i, row) in tau_rows.iter().enumerate() {
        if row[1] < 0.0 {
            return Err(invalid(
                origin,
                format!("opacity[{i}]"),
                format!("tau = {} is negative (extinction must be >= 0)", row[1]),
            ));
        }
    }
    Ok(TransferFunction {
        color: color_rows
            .iter()
            .map(|r| (r[0], [r[1], r[2], r[3]]))
            .collect(),
        tau: tau_rows.iter().map(|r| (r[0], r[1])).collect(),
    })
}

/// Rows of exactly `N` finite numbers with the first strictly increasing.
fn rows<const N: usize>(
    items: &[Value],
    key: &str,
    shape: &str,
    origin: &str,
) -> Result<Vec<[f64; N]>, TfError> {
    if items.is_empty() {
        return Err(invalid(origin, key, "needs at least one control point"));
    }
    let mut out: Vec<[f64; N]> = Vec::with_capacity(items.len());
    for (i, item) in items.iter().enumerate() {
        let at = format!("{key}[{i}]");
        let Value::Array(vals) = item else {
            return Err(invalid(
                origin,
                at,
                format!("expected {shape}, got {}", kind(item)),
            ));
        };
        if vals.len() != N {
            return Err(invalid(
                origin,
                at,
                format!("expected {shape} ({N} numbers), got {} values", vals.len()),
            ));
        }
        let mut row = [0.0; N];
        for (j, v) in vals.iter().enumerate() {
            row[j] = number(v, origin, &format!("{at}[{j}]"))?;
        }
        if let Some(prev) = out.last() {
            if row[0] <= prev[0] {
                return Err(invalid(
                    origin,
                    at,
                    format!(
                        "s = {} is not greater than the previous {} (control points must \
                         be strictly increasing in s)",
                        row[0], prev[0]
                    ),
                ));
            }
        }
        out.push(row);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn simple(text: &str) -> Result<TransferFunction, TfError> {
        match parse_json(text, "t.json")? {
            Value::Object(o) => parse_simple(&o, "t.json"),
            _ => panic!("not an object"),
        }
    }

    #[test]
    fn reads_the_simple_form() {
        let tf = simple(r#"{"color": [[0, 0, 0, 1], [1, 1, 0, 0]], "opacity": [[0.5, 2]]}"#);
        let tf = tf.expect("valid");
        assert_eq!(
            tf.color,
            vec![(0.0, [0.0, 0.0, 1.0]), (1.0, [1.0, 0.0, 0.0])]
        );
        assert_eq!(tf.tau, vec![(0.5, 2.0)]);
    }

    #[test]
    fn errors_name_key_index_and_problem() {
        let cases = [
            (r#"{"opacity": [[0, 1]]}"#, "color: missing"),
            (r#"{"color": [[0, 0, 0, 0]]}"#, "opacity: missing"),
            (
                r#"{"color": {}, "opacity": [[0, 1]]}"#,
                "color: expected an array, got an object",
            ),
            (
                r#"{"color": [], "opacity": [[0, 1]]}"#,
                "color: needs at least one",
            ),
            (
                r#"{"color": [[0, 0, 0]], "opacity": [[0, 1]]}"#,
                "color[0]: expected [s, r, g, b] (4 numbers), got 3",
            ),
            (
                r#"{"color": [[0, 0, 0, 0]], "opacity": [[0, "x"]]}"#,
                "opacity[0][1]: expected a number, got a string",
            ),
            (
                r#"{"color": [[0, 0, 0, 0]], "opacity": [[0, null]]}"#,
                "got null",
            ),
            (
                r#"{"color": [[0, 0, 0, 0]], "opacity": [[0.5, 1], [0.2, 1]]}"#,
                "opacity[1]: s = 0.2 is not greater than the previous 0.5",
            ),
            (
                r#"{"color": [[0, 0, 1.5, 0]], "opacity": [[0, 1]]}"#,
                "color[0]: g = 1.5 is outside [0, 1]",
            ),
            (
                r#"{"color": [[0, 0, 0, 0]], "opacity": [[0, -1]]}"#,
                "opacity[0]: tau = -1 is negative",
            ),
        ];
        for (text, want) in cases {
            let err = simple(text).expect_err(text).to_string();
            assert!(err.starts_with("t.json: "), "{err}");
            assert!(err.contains(want), "{text}\n  gave {err}\n  want {want}");
        }
    }

    #[test]
    fn numbers_are_read_correctly_rounded() {
        // serde_json alone reads 13.679890560875512 one ulp high.
        for x in [
            13.679890560875512,
            0.1,
            1.0 / 3.0,
            2.0f64.sqrt(),
            1e-300,
            6.02e23,
        ] {
            let text = serde_json::json!({ "v": [x, -x], "k": "a\"b" }).to_string();
            let v = parse_json(&text, "x.json").expect("valid");
            assert_eq!(v["v"][0].as_f64(), Some(x), "{text}");
            assert_eq!(v["v"][1].as_f64(), Some(-x), "{text}");
            assert_eq!(v["k"], "a\"b");
        }
        let v = parse_json(
            r#" {"a": [true, false, null, 3, -4, {}, []], "b": {"c": "\u00e9"}} "#,
            "y",
        )
        .expect("valid");
        assert_eq!(v["a"][3], 3);
        assert_eq!(v["a"][4], -4);
        assert_eq!(v["b"]["c"], "é");
        assert_eq!(v["a"][2], Value::Null);
    }

    #[test]
    fn json_errors_carry_line_column_and_explain_nan() {
        let err = parse_json("{\"color\": [[0, NaN, 0, 0]]}", "n.json").expect_err("NaN");
        let text = err.to_string();
        assert!(
            text.contains("n.json: not valid JSON at line 1, column"),
            "{text}"
        );
        assert!(
            text.contains("NaN and Infinity are not JSON numbers"),
            "{text}"
        );
        let err = parse_json("{\n  \"color\": [1, 2,\n", "c.json").expect_err("cut");
        assert!(matches!(err, TfError::Json { line: 3, .. }), "{err}");
    }
}
