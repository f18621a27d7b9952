//! Reader for the tetra `.off` format of the classic volume-rendering benchmark sets:
//! a line `n_points n_tets`, then `x y z scalar` per point, then four 0-based point
//! indices per tet. Blank lines and `#` comments are allowed anywhere; every other line
//! must be exactly one record, so a wrong count is caught at the line where it shows.

use crate::mesh::error::{check_count_fits, ErrAt};
use crate::mesh::raw::vtk_cell;
use crate::mesh::{LoadError, RawArray, RawCells, RawMesh};
use std::path::Path;

/// The name of the one point array (the file does not name its scalar).
pub const SCALAR_NAME: &str = "scalar";

/// Fewest bytes a point or tet record can take (`0 0 0 0`; the last may lack its newline).
const MIN_RECORD_BYTES: u64 = 7;

/// Reads a tetra `.off` file.
pub fn read(path: &Path, bytes: &[u8]) -> Result<RawMesh, LoadError> {
    let err = ErrAt(path);
    let mut lines = Records {
        b: bytes,
        pos: 0,
        line: 0,
    };
    let mut tok: [&[u8]; 5] = [&[]; 5];

    let Some((line, n)) = lines.next(&mut tok) else {
        return Err(err.at(
            "line 1",
            "the file is empty: expected a line `n_points n_tets`",
        ));
    };
    let at = |l: usize| format!("line {l}");
    if tok[0].first().is_some_and(|c| c.is_ascii_alphabetic()) {
        return Err(err.at(
            at(line),
            format!(
                "\"{}\": this looks like a Geomview OFF surface file; tetcast reads the tetra \
                 .off format (`n_points n_tets`, then `x y z scalar` lines, then 4 indices \
                 a line)",
                show(tok[0])
            ),
        ));
    }
    if n != 2 {
        return Err(err.at(
            at(line),
            format!("expected 2 values `n_points n_tets`, found {n}"),
        ));
    }
    let header = |t: &[u8], what: &str| {
        parse_u64(t).ok_or_else(|| {
            err.at(
                at(line),
                format!("{what} \"{}\" is not a whole number", show(t)),
            )
        })
    };
    let n_points = header(tok[0], "n_points")?;
    let n_tets = header(tok[1], "n_tets")?;
    let left = (bytes.len() - lines.pos) as u64;
    let place = at(line);
    let n_points = check_count_fits(err, &place, "point", n_points, MIN_RECORD_BYTES, left)?;
    let n_tets = check_count_fits(
        err,
        &place,
        "tet",
        n_tets,
        MIN_RECORD_BYTES,
        left - n_points as u64 * MIN_RECORD_BYTES,
    )?;
    if n_points > u32::MAX as usize {
        return Err(err.at(place, format!("{n_points} points: at most 2^32 − 1")));
    }
    let expected = format!("{n_points} `x y z scalar` lines, then {n_tets} tet lines");

    let mut points = Vec::with_capacity(n_points);
    let mut scalar = Vec::with_capacity(n_points);
    for i in 0..n_points {
        let Some((line, n)) = lines.next(&mut tok) else {
            return Err(err.at(
                at(lines.line + 1),
                format!("the file ends after {i} of {n_points} points (expected {expected})"),
            ));
        };
        if n != 4 {
            return Err(err.at(
                at(line),
                format!("point {i}: expected 4 values (x y z scalar), found {n}"),
            ));
        }
        let mut v = [0.0; 4];
        for (k, t) in tok[..4].iter().enumerate() {
            v[k] = parse_f64(t).ok_or_else(|| {
                err.at(
                    at(line),
                    format!("point {i}: \"{}\" is not a number", show(t)),
                )
            })?;
        }
        points.push([v[0], v[1], v[2]]);
        scalar.push(v[3]);
    }

    let mut connectivity = Vec::with_capacity(4 * n_tets);
    for i in 0..n_tets {
        let Some((line, n)) = lines.next(&mut tok) else {
            return Err(err.at(
                at(lines.line + 1),
                format!(
                    "the file ends after {i} of {n_tets} tets (expected {n_tets} lines of \
                     4 point indices)"
                ),
            ));
        };
        if n != 4 {
            return Err(err.at(
                at(line),
                format!("tet {i}: expected 4 point indices, found {n}"),
            ));
        }
        for t in &tok[..4] {
            let v = parse_u64(t).ok_or_else(|| {
                err.at(
                    at(line),
                    format!("tet {i}: \"{}\" is not a point index", show(t)),
                )
            })?;
            if v >= n_points as u64 {
                let hint = if v == n_points as u64 {
                    " (the indices look 1-based; .off indices start at 0)"
                } else {
                    ""
                };
                return Err(err.at(
                    at(line),
                    format!(
                        "tet {i}: point index {v} is out of range (the file has {n_points} \
                         points){hint}"
                    ),
                ));
            }
            connectivity.push(v);
        }
    }
    if let Some((line, _)) = lines.next(&mut tok) {
        return Err(err.at(
            at(line),
            format!("trailing data after {n_tets} tets at line {line}"),
        ));
    }

    let cells = RawCells {
        types: vec![vtk_cell::TETRA; n_tets],
        offsets: (0..=n_tets).map(|i| 4 * i).collect(),
        connectivity,
    };
    Ok(RawMesh {
        points,
        cells,
        point_arrays: vec![RawArray::new(SCALAR_NAME, 1, scalar)],
        notes: vec![format!(
            "tetra .off: {n_points} points with a scalar (named \"{SCALAR_NAME}\"), {n_tets} tets"
        )],
        ..RawMesh::default()
    })
}

/// Non-blank, non-comment lines, split on ASCII whitespace.
struct Records<'a> {
    b: &'a [u8],
    pos: usize,
    /// 1-based number of the last line read.
    line: usize,
}

impl<'a> Records<'a> {
    /// The next record's line number and token count; its first 5 tokens go to `tok`.
    fn next(&mut self, tok: &mut [&'a [u8]; 5]) -> Option<(usize, usize)> {
        while self.pos < self.b.len() {
            let rest = &self.b[self.pos..];
            let len = rest.iter().position(|&c| c == b'\n').unwrap_or(rest.len());
            let mut text = &rest[..len];
            self.pos += (len + 1).min(rest.len());
            self.line += 1;
            if let Some(hash) = text.iter().position(|&c| c == b'#') {
                text = &text[..hash];
            }
            let mut n = 0;
            for t in text.split(|c| c.is_ascii_whitespace()) {
                if t.is_empty() {
                    continue;
                }
                if n < tok.len() {
                    tok[n] = t;
                }
                n += 1;
            }
            if n > 0 {
                return Some((self.line, n));
            }
        }
        None
    }
}

fn parse_u64(t: &[u8]) -> Option<u64> {
    if t.is_empty() || t.len() > 20 {
        return None;
    }
    t.iter().try_fold(0u64, |v, &d| {
        if d.is_ascii_digit() {
            v.checked_mul(10)?.checked_add(u64::from(d - b'0'))
        } else {
            None
        }
    })
}

fn parse_f64(t: &[u8]) -> Option<f64> {
    std::str::from_utf8(t).ok()?.parse::<f64>().ok()
}

/// A token for an error message: at most 40 bytes, non-printable ones escaped.
fn show(t: &[u8]) -> String {
    let cut = &t[..t.len().min(40)];
    let s = cut.escape_ascii().to_string();
    if t.len() > cut.len() {
        format!("{s}...")
    } else {
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read_str(s: &str) -> Result<RawMesh, LoadError> {
        read(Path::new("t.off"), s.as_bytes())
    }

    #[test]
    fn reads_comments_blank_lines_and_crlf() {
        let m = read_str(
            "# a tet\n\n4 1\r\n0 0 0 1\n1 0 0 2 # x\n0 1 0 3\n\n0 0 1 4\n0 1 2 3\n\n# end\n",
        )
        .unwrap();
        assert_eq!(m.points.len(), 4);
        assert_eq!(m.cells.cell(0), [0, 1, 2, 3]);
        assert_eq!(m.point_arrays[0].values, [1.0, 2.0, 3.0, 4.0]);
    }

    #[test]
    fn errors_name_the_line() {
        let e = read_str("4 1\n0 0 0 1\n1 0 0\n0 1 0 3\n0 0 1 4\n0 1 2 3\n").unwrap_err();
        assert_eq!(e.place, "line 3");
        assert!(e.problem.contains("expected 4 values"), "{e}");
        let e = read_str("4 1\n0 0 0 1\n1 0 0 2\n0 1 0 3\n0 0 1 4\n1 2 3 4\n").unwrap_err();
        assert!(e.problem.contains("1-based"), "{e}");
        let e = read_str("OFF\n3 1 0\n").unwrap_err();
        assert!(e.problem.contains("Geomview"), "{e}");
        let e = read_str("").unwrap_err();
        assert!(e.problem.contains("empty"), "{e}");
    }
}
