//! Payloads of legacy VTK sections: the data type names (`float`, `vtktypeint64`, ...),
//! their sizes and the names vtkio 0.7.0-rc2 knows them by; skipping a payload with its
//! count checked against the bytes left, ASCII tokens checked one by one, and binary
//! values re-encoded where vtkio needs another width.

use super::scan::{Line, Scanner};
use crate::mesh::error::check_count_fits;
use crate::mesh::LoadError;

/// How values of a type look in ASCII.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Kind {
    Float,
    Int { signed: bool, bits: u32 },
    Bit,
}

/// A legacy data type: the name vtkio knows it by, its binary size (0: bits) and, for
/// `unsigned_short`, that vtkio lacks it and its binary values must widen to `int`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct DType {
    pub vtkio: &'static str,
    pub size: u64,
    pub kind: Kind,
    pub widen_u16: bool,
}

pub(crate) fn dtype(name: &str) -> Option<DType> {
    let int = |vtkio, size: u64, signed| DType {
        vtkio,
        size,
        kind: Kind::Int {
            signed,
            bits: 8 * size as u32,
        },
        widen_u16: false,
    };
    let float = |vtkio, size| DType {
        vtkio,
        size,
        kind: Kind::Float,
        widen_u16: false,
    };
    Some(match name.to_ascii_lowercase().as_str() {
        "bit" => DType {
            vtkio: "bit",
            size: 0,
            kind: Kind::Bit,
            widen_u16: false,
        },
        "unsigned_char" | "vtktypeuint8" => int("unsigned_char", 1, false),
        "char" | "signed_char" | "vtktypeint8" => int("char", 1, true),
        "short" | "vtktypeint16" => int("short", 2, true),
        "unsigned_short" | "vtktypeuint16" => DType {
            widen_u16: true,
            ..int("int", 2, false)
        },
        "int" | "vtktypeint32" => int("int", 4, true),
        "unsigned_int" | "vtktypeuint32" => int("unsigned_int", 4, false),
        "long" | "vtktypeint64" => int("long", 8, true),
        "unsigned_long" | "vtktypeuint64" => int("unsigned_long", 8, false),
        // VTK writes vtkIdType as 32-bit in legacy files; vtkio reads it so.
        "vtkidtype" => int("vtkIdType", 4, true),
        "float" | "vtktypefloat32" => float("float", 4),
        "double" | "vtktypefloat64" => float("double", 8),
        _ => return None,
    })
}

/// Cell type codes vtkio's `CellType` has.
pub(crate) fn vtkio_knows(code: u8) -> bool {
    matches!(code, 1..=14 | 21..=35 | 41 | 42 | 51..=56 | 60..=81)
}

impl Scanner<'_> {
    /// Skips `count` values of type `d` (the payload of section `what`) and returns
    /// where the payload starts.
    pub(super) fn values(
        &mut self,
        hdr: &Line,
        what: &str,
        count: u64,
        d: DType,
    ) -> Result<usize, LoadError> {
        let place = self.place(&format!("{what} header"), hdr);
        let start = self.pos;
        if self.binary {
            let (n, each) = if d.kind == Kind::Bit {
                (count.div_ceil(8), 1)
            } else {
                (count, d.size)
            };
            let left = (self.b.len() - self.pos) as u64;
            let n = check_count_fits(self.err, &place, "value", n, each, left)?;
            self.vtkio_limit(&place, count)?;
            let bytes = n * each as usize;
            self.line += self.b[start..start + bytes]
                .iter()
                .filter(|&&c| c == b'\n')
                .count();
            self.pos += bytes;
            return Ok(start);
        }
        let left = (self.b.len() - self.pos) as u64 + 1;
        check_count_fits(self.err, &place, "value", count, 2, left)?;
        self.vtkio_limit(&place, count)?;
        for i in 0..count {
            self.skip_ws();
            let here = self.here(&format!("{what} data"));
            let s = self.pos;
            while self.pos < self.b.len() && !self.b[self.pos].is_ascii_whitespace() {
                self.pos += 1;
            }
            if s == self.pos {
                return Err(self.err.at(
                    here,
                    format!(
                        "the file ends after {i} of the {count} values: it is truncated, or the \
                         count is wrong"
                    ),
                ));
            }
            let tok = &self.b[s..self.pos];
            if let Err(why) = check_value(tok, d.kind) {
                let tok = String::from_utf8_lossy(tok);
                let problem = if tok.starts_with(|c: char| c.is_ascii_uppercase()) {
                    format!("{count} values declared, but only {i} come before \"{tok}\"")
                } else {
                    format!("value {i} of {count}, \"{tok}\": {why}")
                };
                return Err(self.err.at(here, problem));
            }
        }
        Ok(start)
    }

    /// vtkio reads counts as 32-bit numbers.
    fn vtkio_limit(&self, place: &str, count: u64) -> Result<(), LoadError> {
        if count > u64::from(u32::MAX) {
            return Err(self.err.at(
                place,
                format!("{count} values: more than the 2^32 - 1 that vtkio reads"),
            ));
        }
        Ok(())
    }

    /// Skips `count` values and, in a binary file, re-encodes them with `widen` (each
    /// `from` bytes become `to` bytes) into an edit.
    pub(super) fn widened(
        &mut self,
        hdr: &Line,
        what: &str,
        count: u64,
        d: DType,
        from: usize,
        widen: fn(&[u8]) -> Result<Vec<u8>, ()>,
    ) -> Result<(), LoadError> {
        let start = self.values(hdr, what, count, d)?;
        if self.binary {
            let mut out = Vec::with_capacity((self.pos - start) * 2);
            for (i, v) in self.b[start..self.pos].chunks_exact(from).enumerate() {
                let w = widen(v).map_err(|()| {
                    self.err.at(
                        format!("{what} data, byte {}", start + i * from),
                        format!("value {i} is negative"),
                    )
                })?;
                out.extend(w);
            }
            self.edit(
                start,
                self.pos,
                out,
                "payloads re-encoded to widths vtkio reads",
            );
        }
        Ok(())
    }

    /// Skips the values of a typed array (widening `unsigned_short`).
    pub(super) fn typed(
        &mut self,
        hdr: &Line,
        what: &str,
        count: u64,
        d: DType,
    ) -> Result<(), LoadError> {
        if d.widen_u16 {
            self.widened(hdr, what, count, d, 2, |v| {
                Ok(i32::from(u16::from_be_bytes([v[0], v[1]]))
                    .to_be_bytes()
                    .to_vec())
            })
        } else {
            self.values(hdr, what, count, d).map(|_| ())
        }
    }
}

/// Whether an ASCII token is a value vtkio can read as `kind`.
pub(crate) fn check_value(tok: &[u8], kind: Kind) -> Result<(), &'static str> {
    let s = std::str::from_utf8(tok).map_err(|_| "not a number")?;
    match kind {
        Kind::Int { signed, bits } => {
            let digits = if signed {
                s.strip_prefix(['-', '+']).unwrap_or(s)
            } else {
                s
            };
            if digits.is_empty() || !digits.bytes().all(|c| c.is_ascii_digit()) {
                return Err("not an integer");
            }
            let v: i128 = s.parse().map_err(|_| "out of range")?;
            let (lo, hi) = if signed {
                (-(1i128 << (bits - 1)), (1i128 << (bits - 1)) - 1)
            } else {
                (0, (1i128 << bits) - 1)
            };
            if v < lo || v > hi {
                return Err("out of range for its type");
            }
            Ok(())
        }
        Kind::Bit => match s {
            "0" | "1" => Ok(()),
            _ => Err("a bit must be 0 or 1"),
        },
        Kind::Float => {
            let lower = s.to_ascii_lowercase();
            if lower.contains("nan") || lower.contains("inf") {
                return Err("non-finite values cannot be read from ASCII legacy files; save as binary or .vtu");
            }
            // vtkio's grammar: [+-] (d+ [. d*] | . d+) [(e|E) [+-] d+]
            let b = s.strip_prefix(['-', '+']).unwrap_or(s).as_bytes();
            let int = b.iter().take_while(|c| c.is_ascii_digit()).count();
            let mut i = int;
            let mut frac = 0;
            if b.get(i) == Some(&b'.') {
                i += 1;
                frac = b[i..].iter().take_while(|c| c.is_ascii_digit()).count();
                i += frac;
            }
            if int + frac == 0 {
                return Err("not a number");
            }
            if matches!(b.get(i), Some(b'e' | b'E')) {
                i += 1;
                if matches!(b.get(i), Some(b'+' | b'-')) {
                    i += 1;
                }
                let exp = b[i..].iter().take_while(|c| c.is_ascii_digit()).count();
                if exp == 0 {
                    return Err("not a number");
                }
                i += exp;
            }
            if i != b.len() {
                return Err("not a number");
            }
            Ok(())
        }
    }
}
