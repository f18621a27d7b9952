//! The byte cursor of the Gmsh reader: ASCII tokens (tracking the line) or binary
//! numbers (tracking the byte), error places, and the small token parsers.

use crate::mesh::error::ErrAt;
use crate::mesh::LoadError;

/// How binary numbers are read: byte order and `size_t` width.
#[derive(Debug, Clone, Copy)]
pub(super) struct Binary {
    pub(super) big_endian: bool,
    pub(super) size_t: usize,
}

pub(super) struct Cursor<'a> {
    pub(super) b: &'a [u8],
    pub(super) pos: usize,
    /// Line of `pos`; only meaningful in ASCII files.
    line: usize,
    /// How numbers are read now (`None`: text, also in the text parts of binary files).
    pub(super) bin: Option<Binary>,
    /// Places in binary files are bytes, in ASCII files lines.
    pub(super) binary_file: bool,
    pub(super) err: ErrAt<'a>,
    /// Where we are, for error places: `$Nodes section`, `$NodeData "speed"`, ...
    pub(super) section: String,
}

fn is_ws(b: u8) -> bool {
    matches!(b, b' ' | b'\t' | b'\r' | b'\n' | 0x0b | 0x0c)
}

/// A token for an error message: at most 40 bytes, non-printable ones escaped.
pub(super) fn show(t: &[u8]) -> String {
    let cut = &t[..t.len().min(40)];
    let s = cut.escape_ascii().to_string();
    if t.len() > cut.len() {
        format!("{s}...")
    } else {
        s
    }
}

pub(super) fn parse_u64(t: &[u8]) -> Option<u64> {
    if t.is_empty() || t.len() > 20 {
        return None;
    }
    let mut v: u64 = 0;
    for &d in t {
        if !d.is_ascii_digit() {
            return None;
        }
        v = v.checked_mul(10)?.checked_add(u64::from(d - b'0'))?;
    }
    Some(v)
}

pub(super) fn parse_i64(t: &[u8]) -> Option<i64> {
    match t.split_first() {
        Some((b'-', rest)) => parse_u64(rest).and_then(|v| 0i64.checked_sub_unsigned(v)),
        Some((b'+', rest)) => parse_u64(rest).and_then(|v| i64::try_from(v).ok()),
        _ => parse_u64(t).and_then(|v| i64::try_from(v).ok()),
    }
}

pub(super) fn parse_f64(t: &[u8]) -> Option<f64> {
    let s = std::str::from_utf8(t).ok()?;
    s.parse::<f64>().ok().or_else(|| {
        // C's printf writes "-nan" (and "nan(...)"), which Rust's parser refuses.
        let bare = s.trim_start_matches(['-', '+']);
        bare.get(..3)
            .is_some_and(|n| n.eq_ignore_ascii_case("nan"))
            .then_some(f64::NAN)
    })
}

impl<'a> Cursor<'a> {
    /// A cursor at the start of `b`, reading text, on line 1 of `section`.
    pub(super) fn new(b: &'a [u8], err: ErrAt<'a>, section: &str) -> Cursor<'a> {
        Cursor {
            b,
            pos: 0,
            line: 1,
            bin: None,
            binary_file: false,
            err,
            section: section.into(),
        }
    }

    pub(super) fn place(&self) -> String {
        let at = if self.binary_file {
            format!("byte {}", self.pos)
        } else {
            format!("line {}", self.line)
        };
        if self.section.is_empty() {
            at
        } else {
            format!("{}, {at}", self.section)
        }
    }

    pub(super) fn fail(&self, problem: impl Into<String>) -> LoadError {
        self.err.at(self.place(), problem)
    }

    pub(super) fn remaining(&self) -> u64 {
        (self.b.len() - self.pos) as u64
    }

    pub(super) fn skip_ws(&mut self) {
        while let Some(&c) = self.b.get(self.pos) {
            if !is_ws(c) {
                break;
            }
            if c == b'\n' {
                self.line += 1;
            }
            self.pos += 1;
        }
    }

    /// The next whitespace-delimited token of a text part.
    pub(super) fn token(&mut self) -> Option<&'a [u8]> {
        self.skip_ws();
        let start = self.pos;
        while self.pos < self.b.len() && !is_ws(self.b[self.pos]) {
            self.pos += 1;
        }
        (self.pos > start).then(|| &self.b[start..self.pos])
    }

    pub(super) fn text<T>(
        &mut self,
        what: &str,
        parse: fn(&[u8]) -> Option<T>,
    ) -> Result<T, LoadError> {
        match self.token() {
            None => Err(self.fail(format!("the file ends where {what} was expected"))),
            Some(t) => parse(t).ok_or_else(|| {
                if t.first() == Some(&b'$') {
                    self.fail(format!(
                        "\"{}\" where {what} was expected: the section holds fewer values \
                         than its counts say",
                        show(t)
                    ))
                } else {
                    self.fail(format!("expected {what}, found \"{}\"", show(t)))
                }
            }),
        }
    }

    /// Consumes the end of a text line: spaces, then one newline (binary data follows).
    pub(super) fn end_of_line(&mut self) -> Result<(), LoadError> {
        while let Some(b' ' | b'\t' | b'\r') = self.b.get(self.pos) {
            self.pos += 1;
        }
        match self.b.get(self.pos) {
            Some(b'\n') => {
                self.pos += 1;
                self.line += 1;
                Ok(())
            }
            None => Err(self.fail("the file ends here")),
            Some(_) => Err(self.fail("unexpected data at the end of a line")),
        }
    }

    pub(super) fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8], LoadError> {
        if self.b.len() - self.pos < n {
            return Err(self.fail(format!("the file ends inside {what}")));
        }
        let s = &self.b[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }

    fn bin_uint(&mut self, bin: Binary, n: usize, what: &str) -> Result<u64, LoadError> {
        let s = self.take(n, what)?;
        let mut buf = [0u8; 8];
        if bin.big_endian {
            buf[8 - n..].copy_from_slice(s);
            Ok(u64::from_be_bytes(buf))
        } else {
            buf[..n].copy_from_slice(s);
            Ok(u64::from_le_bytes(buf))
        }
    }

    fn bin_i32(&mut self, bin: Binary, what: &str) -> Result<i32, LoadError> {
        let s: [u8; 4] = self.take(4, what)?.try_into().unwrap_or_default();
        Ok(if bin.big_endian {
            i32::from_be_bytes(s)
        } else {
            i32::from_le_bytes(s)
        })
    }

    /// A `size_t` value (tags and counts).
    pub(super) fn size_t(&mut self, what: &str) -> Result<u64, LoadError> {
        match self.bin {
            None => self.text(what, parse_u64),
            Some(bin) => self.bin_uint(bin, bin.size_t, what),
        }
    }

    /// An `int` value (dimensions, entity tags, element types).
    pub(super) fn int(&mut self, what: &str) -> Result<i64, LoadError> {
        match self.bin {
            None => self.text(what, parse_i64),
            Some(bin) => self.bin_i32(bin, what).map(i64::from),
        }
    }

    /// The `int` tag of a binary data entry, or the `size_t` tag of an ASCII one.
    pub(super) fn data_tag(&mut self, what: &str) -> Result<u64, LoadError> {
        match self.bin {
            None => self.text(what, parse_u64),
            Some(bin) => {
                let at = self.pos;
                let v = self.bin_i32(bin, what)?;
                u64::try_from(v).map_err(|_| {
                    self.err.at(
                        format!("{}, byte {at}", self.section),
                        format!("negative {what}: {v}"),
                    )
                })
            }
        }
    }

    pub(super) fn f64(&mut self, what: &str) -> Result<f64, LoadError> {
        match self.bin {
            None => self.text(what, parse_f64),
            Some(bin) => {
                let s: [u8; 8] = self.take(8, what)?.try_into().unwrap_or_default();
                Ok(if bin.big_endian {
                    f64::from_be_bytes(s)
                } else {
                    f64::from_le_bytes(s)
                })
            }
        }
    }

    /// Reads a `$Name` line and returns `Name`.
    pub(super) fn section_start(&mut self) -> Result<String, LoadError> {
        let t = self.token().unwrap_or_default();
        match t.strip_prefix(b"$") {
            Some(name) if !name.is_empty() && !name.starts_with(b"End") => {
                let name = String::from_utf8_lossy(name).into_owned();
                self.end_of_line()?;
                Ok(name)
            }
            _ => Err(self.fail(format!(
                "expected a section start ($Name), found \"{}\"",
                show(t)
            ))),
        }
    }

    pub(super) fn expect_end(&mut self, name: &str) -> Result<(), LoadError> {
        let end = format!("$End{name}");
        match self.token() {
            Some(t) if t == end.as_bytes() => Ok(()),
            Some(t) => Err(self.fail(format!(
                "expected {end}, found \"{}\": the section holds more than its counts say",
                show(t)
            ))),
            None => Err(self.fail(format!("the file ends before {end}"))),
        }
    }

    /// Skips a section we do not use, up to and including its `$EndName` line.
    pub(super) fn skip_section(&mut self, name: &str) -> Result<(), LoadError> {
        let end = format!("$End{name}");
        let end = end.as_bytes();
        let mut i = self.pos;
        while let Some(off) = self.b[i..].iter().position(|&c| c == b'$') {
            let at = i + off;
            let rest = &self.b[at..];
            let after = rest.get(end.len()).copied();
            let line_start = at == 0 || matches!(self.b[at - 1], b'\n' | b'\r' | b' ' | b'\t');
            if line_start && rest.starts_with(end) && after.is_none_or(is_ws) {
                self.line += self.b[self.pos..at].iter().filter(|&&c| c == b'\n').count();
                self.pos = at + end.len();
                return Ok(());
            }
            i = at + 1;
        }
        Err(self.fail(format!(
            "the file ends before ${}",
            String::from_utf8_lossy(&end[1..])
        )))
    }
}
