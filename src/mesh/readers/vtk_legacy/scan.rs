//! The pre-scan of a legacy VTK file: walks its header lines and skips their payloads,
//! checking every declared count against the bytes that remain (before vtkio allocates
//! anything), checking ASCII values token by token, reading the cell types, and listing
//! the edits that make the file readable by vtkio 0.7.0-rc2 (see the parent module).

use super::payload::{dtype, vtkio_knows, DType, Kind};
use super::Edit;
use crate::mesh::error::{check_count_fits, ErrAt};
use crate::mesh::LoadError;
use std::borrow::Cow;

/// What the scan found.
#[derive(Debug)]
pub(crate) struct Layout {
    pub n_points: usize,
    pub cell_types: Vec<u8>,
    /// Attribute sections vtkio will return for POINT_DATA / CELL_DATA.
    pub point_attributes: usize,
    pub cell_attributes: usize,
    pub edits: Vec<Edit>,
    pub notes: Vec<String>,
}

/// One line: bytes `start..end` (line ending excluded), its 1-based number.
#[derive(Debug, Clone, Copy)]
pub(super) struct Line {
    pub start: usize,
    pub end: usize,
    pub number: usize,
}

pub(super) struct Scanner<'a> {
    pub err: ErrAt<'a>,
    pub b: &'a [u8],
    pub pos: usize,
    pub line: usize,
    pub binary: bool,
    pub edits: Vec<Edit>,
    pub fixes: Vec<&'static str>,
}

/// Scans `bytes`, a legacy VTK file.
pub(crate) fn scan(err: ErrAt<'_>, bytes: &[u8]) -> Result<Layout, LoadError> {
    let mut s = Scanner {
        err,
        b: bytes,
        pos: 0,
        line: 1,
        binary: false,
        edits: Vec::new(),
        fixes: Vec::new(),
    };
    s.run()
}

impl<'a> Scanner<'a> {
    fn text(&self, l: &Line) -> &'a [u8] {
        let b: &'a [u8] = self.b;
        &b[l.start..l.end]
    }

    /// Byte ranges of the tokens of a line.
    fn tokens(&self, l: &Line) -> Vec<(usize, usize)> {
        let mut out = Vec::new();
        let mut i = l.start;
        while i < l.end {
            if self.b[i].is_ascii_whitespace() {
                i += 1;
                continue;
            }
            let s = i;
            while i < l.end && !self.b[i].is_ascii_whitespace() {
                i += 1;
            }
            out.push((s, i));
        }
        out
    }

    fn tok(&self, t: (usize, usize)) -> Cow<'a, str> {
        let b: &'a [u8] = self.b;
        String::from_utf8_lossy(&b[t.0..t.1])
    }

    pub(super) fn place(&self, what: &str, l: &Line) -> String {
        if self.binary {
            format!("{what}, byte {}", l.start)
        } else {
            format!("{what}, line {}", l.number)
        }
    }

    /// An error in the header line `l` of section `what`.
    fn bad_header(&self, l: &Line, what: &str, problem: impl Into<String>) -> LoadError {
        self.err
            .at(self.place(&format!("{what} header"), l), problem)
    }

    /// Leaves bytes `start..` (up to the current position) out of the copy.
    fn drop_from(&mut self, start: usize, why: &'static str) {
        self.edit(start, self.pos, &b""[..], why);
    }

    pub(super) fn here(&self, what: &str) -> String {
        if self.binary {
            format!("{what}, byte {}", self.pos)
        } else {
            format!("{what}, line {}", self.line)
        }
    }

    pub(super) fn skip_ws(&mut self) {
        while let Some(&c) = self.b.get(self.pos) {
            if !c.is_ascii_whitespace() {
                break;
            }
            if c == b'\n' {
                self.line += 1;
            }
            self.pos += 1;
        }
    }

    /// The line at the current position, consumed with its line ending.
    fn raw_line(&mut self) -> Option<Line> {
        if self.pos >= self.b.len() {
            return None;
        }
        let start = self.pos;
        let nl = self.b[start..].iter().position(|&c| c == b'\n');
        let mut end = nl.map_or(self.b.len(), |n| start + n);
        self.pos = nl.map_or(self.b.len(), |n| start + n + 1);
        if end > start && self.b[end - 1] == b'\r' {
            end -= 1;
        }
        let number = self.line;
        if nl.is_some() {
            self.line += 1;
        }
        Some(Line { start, end, number })
    }

    /// The next non-blank line.
    fn next_line(&mut self) -> Option<Line> {
        self.skip_ws();
        self.raw_line()
    }

    /// The next non-blank line, put back unless `take`.
    fn peek_line(&mut self) -> Option<Line> {
        let (pos, line) = (self.pos, self.line);
        let l = self.next_line();
        (self.pos, self.line) = (pos, line);
        l
    }

    fn count(&self, l: &Line, t: (usize, usize), what: &str) -> Result<u64, LoadError> {
        let s = self.tok(t);
        s.parse()
            .map_err(|_| self.bad_header(l, what, format!("\"{s}\" is not a count")))
    }

    /// The header's tokens after the keyword, which must number `n` (or `n..=m`).
    fn args(
        &self,
        l: &Line,
        what: &str,
        n: usize,
        m: usize,
        form: &str,
    ) -> Result<Vec<(usize, usize)>, LoadError> {
        let t = self.tokens(l);
        if t.len() < n + 1 || t.len() > m + 1 {
            return Err(self.bad_header(
                l,
                what,
                format!(
                    "expected \"{form}\", found \"{}\"",
                    String::from_utf8_lossy(self.text(l))
                ),
            ));
        }
        Ok(t[1..].to_vec())
    }

    /// The data type named by token `t`; rewrites the name where vtkio knows it otherwise.
    fn dtype(&mut self, l: &Line, t: (usize, usize), what: &str) -> Result<DType, LoadError> {
        let name = self.tok(t);
        let Some(d) = dtype(&name) else {
            let hint = if matches!(name.as_ref(), "string" | "utf8_string" | "variant") {
                ": string arrays are not supported; remove them or save as .vtu"
            } else {
                ""
            };
            return Err(self.bad_header(l, what, format!("unknown data type \"{name}\"{hint}")));
        };
        if !name.eq_ignore_ascii_case(d.vtkio) {
            self.edit(
                t.0,
                t.1,
                d.vtkio.as_bytes().to_vec(),
                "type names vtkio lacks",
            );
        }
        Ok(d)
    }

    pub(super) fn edit(
        &mut self,
        start: usize,
        end: usize,
        with: impl Into<Cow<'static, [u8]>>,
        why: &'static str,
    ) {
        self.edits.push(Edit {
            start,
            end,
            with: with.into(),
        });
        if !self.fixes.contains(&why) {
            self.fixes.push(why);
        }
    }

    /// Drops a METADATA block (vtkio does not accept it everywhere): lines up to a blank one.
    fn metadata(&mut self, l: &Line) {
        while let Some(m) = self.raw_line() {
            if self.text(&m).iter().all(u8::is_ascii_whitespace) {
                break;
            }
        }
        self.drop_from(l.start, "METADATA blocks dropped");
    }

    fn keyword(&self, l: &Line) -> String {
        self.tokens(l)
            .first()
            .map(|&t| self.tok(t).to_ascii_uppercase())
            .unwrap_or_default()
    }

    fn run(&mut self) -> Result<Layout, LoadError> {
        let err = self.err;
        self.skip_ws();
        let first = self.raw_line();
        let version = first
            .and_then(|l| {
                let line = String::from_utf8_lossy(self.text(&l)).into_owned();
                let w: Vec<&str> = line.split_ascii_whitespace().collect();
                let ok = w.len() == 5
                    && w[0] == "#"
                    && w[1].eq_ignore_ascii_case("vtk")
                    && w[2].eq_ignore_ascii_case("DataFile")
                    && w[3].eq_ignore_ascii_case("Version");
                let numeric = |v: &str| {
                    v.split_once('.')
                        .is_some_and(|(a, b)| a.parse::<u32>().is_ok() && b.parse::<u32>().is_ok())
                };
                (ok && numeric(w[4])).then(|| w[4].to_string())
            })
            .ok_or_else(|| {
                err.at(
                    format!("line {}", first.map_or(1, |l| l.number)),
                    "not a legacy VTK file: the first line must be \"# vtk DataFile Version X.Y\"",
                )
            })?;
        // vtkio needs a non-empty UTF-8 title.
        let title = self.raw_line().unwrap_or(Line {
            start: self.pos,
            end: self.pos,
            number: self.line,
        });
        match std::str::from_utf8(self.text(&title)) {
            Ok(t) if !t.trim().is_empty() => {}
            _ => self.edit(
                title.start,
                title.end,
                &b"untitled"[..],
                "empty title filled",
            ),
        }
        let ty_line = self.line;
        let ty = self.raw_line();
        let ty = ty.map(|l| {
            String::from_utf8_lossy(self.text(&l))
                .trim()
                .to_ascii_uppercase()
        });
        self.binary = match ty.as_deref() {
            Some("ASCII") => false,
            Some("BINARY") => true,
            _ => {
                return Err(err.at(
                    format!("line {ty_line}"),
                    "expected ASCII or BINARY on the third line",
                ))
            }
        };
        let Some(l) = self.next_line() else {
            return Err(err.at(self.here("end of file"), "no DATASET line"));
        };
        let words: Vec<String> = self
            .tokens(&l)
            .iter()
            .map(|&t| self.tok(t).to_ascii_uppercase())
            .collect();
        match words.as_slice() {
            [d, g] if d == "DATASET" && g == "UNSTRUCTURED_GRID" => {}
            [d, g] if d == "DATASET" => {
                return Err(self.bad_header(
                    &l,
                    "DATASET",
                    format!("DATASET {g}: tetcast reads only UNSTRUCTURED_GRID (a volume mesh)"),
                ))
            }
            _ => {
                return Err(self.bad_header(
                    &l,
                    "DATASET",
                    "expected \"DATASET UNSTRUCTURED_GRID\"",
                ))
            }
        }
        let mut layout = Layout {
            n_points: 0,
            cell_types: Vec::new(),
            point_attributes: 0,
            cell_attributes: 0,
            edits: Vec::new(),
            notes: Vec::new(),
        };
        let (mut n_points, mut n_cells) = (None::<u64>, None::<u64>);
        let mut has_types = false;
        // Which attribute block is open: 0 none, 1 POINT_DATA, 2 CELL_DATA.
        let mut block = 0;
        let mut seen_blocks = [false; 3];
        while let Some(l) = self.next_line() {
            let key = self.keyword(&l);
            match key.as_str() {
                "METADATA" => self.metadata(&l),
                "FIELD" if n_points.is_none() => {
                    // Dataset-level field data (TIME, CYCLE): vtkio cannot place it.
                    let mark = self.edits.len();
                    self.field(&l)?;
                    self.edits.truncate(mark);
                    self.drop_from(l.start, "dataset-level FIELD data dropped");
                }
                "POINTS" if n_points.is_none() => {
                    let a = self.args(&l, "POINTS", 2, 2, "POINTS n type")?;
                    let n = self.count(&l, a[0], "POINTS")?;
                    let d = self.dtype(&l, a[1], "POINTS")?;
                    if d.kind != Kind::Float {
                        return Err(self.bad_header(
                            &l,
                            "POINTS",
                            "points must be float or double",
                        ));
                    }
                    let n3 = n.saturating_mul(3);
                    self.values(&l, "POINTS", n3, d)?;
                    n_points = Some(n);
                }
                "CELLS" if n_points.is_some() && n_cells.is_none() => {
                    n_cells = Some(self.cells(&l)?);
                }
                "CELL_TYPES" if n_cells.is_some() && !has_types => {
                    let a = self.args(&l, "CELL_TYPES", 1, 1, "CELL_TYPES n")?;
                    let n = self.count(&l, a[0], "CELL_TYPES")?;
                    if Some(n) != n_cells {
                        return Err(self.bad_header(
                            &l,
                            "CELL_TYPES",
                            format!("{n} cell types for {} cells", n_cells.unwrap_or(0)),
                        ));
                    }
                    layout.cell_types = self.cell_types(&l, n)?;
                    has_types = true;
                }
                "POINT_DATA" | "CELL_DATA" if has_types => {
                    let which = if key == "POINT_DATA" { 1 } else { 2 };
                    if seen_blocks[which] {
                        return Err(err.at(self.place(&key, &l), format!("a second {key} block")));
                    }
                    seen_blocks[which] = true;
                    let a = self.args(&l, &key, 1, 1, &format!("{key} n"))?;
                    let n = self.count(&l, a[0], &key)?;
                    let want = if which == 1 { n_points } else { n_cells }.unwrap_or(0);
                    if n != want {
                        let what = if which == 1 { "points" } else { "cells" };
                        return Err(self.bad_header(
                            &l,
                            &key,
                            format!("{key} {n}, but the mesh has {want} {what}"),
                        ));
                    }
                    block = which;
                }
                k if block != 0 => {
                    let n = if block == 1 { n_points } else { n_cells }.unwrap_or(0);
                    if self.attribute(&l, k, n)? {
                        if block == 1 {
                            layout.point_attributes += 1;
                        } else {
                            layout.cell_attributes += 1;
                        }
                    }
                }
                k => {
                    let problem = match (n_points, n_cells, has_types) {
                        (None, _, _) => format!("expected POINTS, found \"{k}\""),
                        (_, None, _) => format!("expected CELLS after POINTS, found \"{k}\""),
                        (_, _, false) => format!("expected CELL_TYPES after CELLS, found \"{k}\""),
                        _ => format!("unexpected \"{k}\" (expected POINT_DATA or CELL_DATA)"),
                    };
                    return Err(err.at(self.place("section", &l), problem));
                }
            }
        }
        let missing = match (n_points, n_cells, has_types) {
            (None, _, _) => Some("POINTS"),
            (_, None, _) => Some("CELLS"),
            (_, _, false) => Some("CELL_TYPES"),
            _ => None,
        };
        if let Some(m) = missing {
            return Err(err.at(
                self.here("end of file"),
                format!("no {m} section: the file is truncated or not an unstructured grid"),
            ));
        }
        layout.n_points = n_points.unwrap_or(0) as usize;
        layout.edits = std::mem::take(&mut self.edits);
        // A FIELD count fix is listed after its arrays' edits.
        layout.edits.sort_by_key(|e| e.start);
        let kind = if self.binary { "binary" } else { "ASCII" };
        layout.notes.push(format!("VTK legacy {version} {kind}"));
        if !self.fixes.is_empty() {
            layout
                .notes
                .push(format!("rewritten for vtkio: {}", self.fixes.join(", ")));
        }
        Ok(layout)
    }

    /// A CELLS section, legacy or 5.x; returns the cell count.
    fn cells(&mut self, l: &Line) -> Result<u64, LoadError> {
        let a = self.args(l, "CELLS", 2, 2, "CELLS n size")?;
        let n = self.count(l, a[0], "CELLS")?;
        let size = self.count(l, a[1], "CELLS")?;
        let next = self.peek_line();
        let modern = next.is_some_and(|m| self.keyword(&m) == "OFFSETS");
        if !modern {
            if n > size {
                return Err(self.bad_header(
                    l,
                    "CELLS",
                    format!("{n} cells cannot fit in a list of {size} values"),
                ));
            }
            let d = dtype("unsigned_int").ok_or_else(|| self.err.at("CELLS", "internal"))?;
            self.values(l, "CELLS", size, d)?;
            return Ok(n);
        }
        for (name, count) in [("OFFSETS", n), ("CONNECTIVITY", size)] {
            let Some(h) = self.next_line().filter(|h| self.keyword(h) == name) else {
                return Err(self.err.at(self.here("CELLS"), format!("expected {name}")));
            };
            let t = self.args(&h, name, 1, 1, &format!("{name} type"))?;
            let (s, e) = t[0];
            let ty = self.tok(t[0]);
            let d = dtype(&ty)
                .ok_or_else(|| self.bad_header(&h, name, format!("unknown data type \"{ty}\"")))?;
            match d.kind {
                Kind::Int { bits: 64, .. } => {
                    // vtkio accepts this one name only.
                    if !ty.eq_ignore_ascii_case("vtktypeint64") {
                        self.edit(s, e, &b"vtktypeint64"[..], "type names vtkio lacks");
                    }
                    self.values(&h, name, count, d)?;
                }
                Kind::Int { bits: 32, signed } => {
                    self.edit(s, e, &b"vtktypeint64"[..], "type names vtkio lacks");
                    let widen: fn(&[u8]) -> Result<Vec<u8>, ()> = if signed {
                        |v| {
                            let x = i32::from_be_bytes([v[0], v[1], v[2], v[3]]);
                            u64::try_from(x)
                                .map(|x| x.to_be_bytes().to_vec())
                                .map_err(|_| ())
                        }
                    } else {
                        |v| {
                            Ok(u64::from(u32::from_be_bytes([v[0], v[1], v[2], v[3]]))
                                .to_be_bytes()
                                .to_vec())
                        }
                    };
                    self.widened(&h, name, count, d, 4, widen)?;
                }
                _ => {
                    return Err(self.bad_header(
                        &h,
                        name,
                        "offsets and connectivity must be 32- or 64-bit integers",
                    ))
                }
            }
        }
        if n == 0 && size == 0 {
            return Ok(0);
        }
        n.checked_sub(1).ok_or_else(|| {
            self.err
                .at(self.place("CELLS header", l), "CELLS 0 with connectivity")
        })
    }

    /// The CELL_TYPES payload; codes vtkio lacks are patched to 1 in the copy.
    fn cell_types(&mut self, hdr: &Line, n: u64) -> Result<Vec<u8>, LoadError> {
        let place = self.here("CELL_TYPES data");
        let err = self.err;
        let d = dtype("int").ok_or_else(|| err.at("CELL_TYPES", "internal"))?;
        let start = self.values(hdr, "CELL_TYPES", n, d)?;
        let mut types = Vec::with_capacity(n as usize);
        let bad = |i: usize, v: i64| {
            err.at(
                &place,
                format!("cell {i} has type {v}, which is not a VTK cell type"),
            )
        };
        let mut patches = Vec::new();
        if self.binary {
            for (i, c) in self.b[start..self.pos].chunks_exact(4).enumerate() {
                let v = i32::from_be_bytes([c[0], c[1], c[2], c[3]]);
                let code = u8::try_from(v).map_err(|_| bad(i, v.into()))?;
                if !vtkio_knows(code) {
                    let at = start + 4 * i;
                    patches.push((at, at + 4, &[0u8, 0, 0, 1][..]));
                }
                types.push(code);
            }
        } else {
            let mut i = start;
            for k in 0..n as usize {
                while self.b[i].is_ascii_whitespace() {
                    i += 1;
                }
                let s = i;
                while i < self.pos && !self.b[i].is_ascii_whitespace() {
                    i += 1;
                }
                let tok = String::from_utf8_lossy(&self.b[s..i]);
                let v: i64 = tok.parse().unwrap_or(-1);
                let code = u8::try_from(v).map_err(|_| bad(k, v))?;
                if !vtkio_knows(code) {
                    patches.push((s, i, &b"1"[..]));
                }
                types.push(code);
            }
        }
        for (s, e, w) in patches {
            self.edit(
                s,
                e,
                w,
                "cell types vtkio lacks patched (the real ones kept)",
            );
        }
        Ok(types)
    }

    /// A FIELD block: its arrays (NULL_ARRAY entries dropped, the count fixed to match).
    fn field(&mut self, l: &Line) -> Result<(), LoadError> {
        let a = self.args(l, "FIELD", 2, 2, "FIELD name n")?;
        let k = self.count(l, a[1], "FIELD")?;
        let left = (self.b.len() - self.pos) as u64;
        check_count_fits(
            self.err,
            &self.place("FIELD header", l),
            "array",
            k,
            2,
            left + 1,
        )?;
        let mut kept = 0u64;
        for _ in 0..k {
            let Some(h) = self.next_line() else {
                return Err(self.err.at(
                    self.here("FIELD"),
                    format!("the file ends before its {k} arrays"),
                ));
            };
            if self.keyword(&h) == "NULL_ARRAY" {
                self.drop_from(h.start, "NULL_ARRAY entries dropped");
                continue;
            }
            let t = self.tokens(&h);
            if t.len() != 4 {
                return Err(self.err.at(
                    self.place("FIELD array header", &h),
                    format!(
                        "expected \"name components tuples type\", found \"{}\"",
                        String::from_utf8_lossy(self.text(&h))
                    ),
                ));
            }
            let comps = self.count(&h, t[1], "FIELD array")?;
            let tuples = self.count(&h, t[2], "FIELD array")?;
            let d = self.dtype(&h, t[3], "FIELD array")?;
            let count = comps.saturating_mul(tuples);
            self.typed(&h, &format!("FIELD array \"{}\"", self.tok(t[0])), count, d)?;
            if self
                .peek_line()
                .is_some_and(|m| self.keyword(&m) == "METADATA")
            {
                if let Some(m) = self.next_line() {
                    self.metadata(&m);
                }
            }
            kept += 1;
        }
        if kept != k {
            self.edit(
                a[1].0,
                a[1].1,
                kept.to_string().into_bytes(),
                "NULL_ARRAY entries dropped",
            );
        }
        Ok(())
    }

    /// One attribute section of POINT_DATA / CELL_DATA for `n` elements. Returns whether
    /// vtkio will see it (dropped sections: false).
    fn attribute(&mut self, l: &Line, key: &str, n: u64) -> Result<bool, LoadError> {
        let many = |per: u64| n.saturating_mul(per);
        let uchar = dtype("unsigned_char").ok_or_else(|| self.err.at(key, "internal"))?;
        let float = dtype("float").ok_or_else(|| self.err.at(key, "internal"))?;
        let byte_or_float = if self.binary { uchar } else { float };
        match key {
            "SCALARS" => {
                let a = self.args(l, key, 2, 3, "SCALARS name type [components]")?;
                let d = self.dtype(l, a[1], key)?;
                let comps = match a.get(2) {
                    Some(&t) => self.count(l, t, key)?,
                    None => 1,
                };
                if let Some(t) = self.peek_line() {
                    if self.keyword(&t) == "LOOKUP_TABLE" && self.tokens(&t).len() == 2 {
                        self.next_line();
                    }
                }
                self.typed(
                    l,
                    &format!("SCALARS \"{}\"", self.tok(a[0])),
                    many(comps),
                    d,
                )?;
            }
            "COLOR_SCALARS" => {
                let a = self.args(l, key, 2, 2, "COLOR_SCALARS name components")?;
                let comps = self.count(l, a[1], key)?;
                self.values(l, key, many(comps), byte_or_float)?;
            }
            "LOOKUP_TABLE" => {
                let a = self.args(l, key, 2, 2, "LOOKUP_TABLE name size")?;
                let size = self.count(l, a[1], key)?;
                let count = size.saturating_mul(4);
                self.values(l, key, count, byte_or_float)?;
            }
            "VECTORS" | "NORMALS" | "TENSORS" | "TENSORS6" | "GLOBAL_IDS" | "PEDIGREE_IDS" => {
                let a = self.args(l, key, 2, 2, &format!("{key} name type"))?;
                let per = match key {
                    "VECTORS" | "NORMALS" => 3,
                    "TENSORS" => 9,
                    "TENSORS6" => 6,
                    _ => 1,
                };
                let mark = self.edits.len();
                let d = self.dtype(l, a[1], key)?;
                self.typed(l, &format!("{key} \"{}\"", self.tok(a[0])), many(per), d)?;
                if matches!(key, "TENSORS6" | "GLOBAL_IDS" | "PEDIGREE_IDS") {
                    self.edits.truncate(mark);
                    self.drop_from(l.start, "sections vtkio lacks dropped");
                    return Ok(false);
                }
            }
            "TEXTURE_COORDINATES" => {
                let a = self.args(l, key, 3, 3, "TEXTURE_COORDINATES name dim type")?;
                let dim = self.count(l, a[1], key)?;
                let d = self.dtype(l, a[2], key)?;
                self.typed(l, key, many(dim), d)?;
            }
            "FIELD" => self.field(l)?,
            "METADATA" => {
                self.metadata(l);
                return Ok(false);
            }
            k => {
                return Err(self.err.at(
                    self.place("section", l),
                    format!(
                        "unexpected \"{k}\" (expected SCALARS, VECTORS, NORMALS, FIELD, ... or \
                         POINT_DATA / CELL_DATA)"
                    ),
                ))
            }
        }
        if self
            .peek_line()
            .is_some_and(|m| self.keyword(&m) == "METADATA")
        {
            if let Some(m) = self.next_line() {
                self.metadata(&m);
            }
        }
        Ok(true)
    }
}
