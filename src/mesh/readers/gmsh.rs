//! Gmsh `.msh` 4.1 reader, ASCII and binary (either byte order): nodes, elements, and the
//! post-processing sections `$NodeData`, `$ElementData` and `$ElementNodeData`.
//!
//! The parser is our own rather than the `mshio` crate's: mshio 0.4.2 reads the 18-node
//! prism as 28 nodes (so files with prism18 fail), drops the node tags of files whose tags
//! are contiguous (so a file listing tags 1..N out of order gets wrong connectivity),
//! panics on a binary `size_t` size other than 1/2/4/8/16 and on a `$Nodes` header
//! declaring 0 nodes, cannot say which element has an unknown type, and skips the data
//! sections, which need a parser anyway. Every count is checked against the bytes left
//! before anything is allocated for it.
//!
//! Mapping to the format-neutral [`RawMesh`]:
//! - Nodes keep file order; their tags (any, sparse, unordered) map to indices `0..n`.
//! - Elements of every entity block become cells with VTK type codes, node order
//!   translated to VTK's (see `gmsh_type`); lower-dimensional ones are kept so that
//!   `build` skips and counts them.
//! - `$NodeData` → point arrays; nodes without a value get 0 (and a note).
//! - `$ElementData` → cell arrays; cells without a value get NaN (and a note when volume
//!   cells lack one): `build` averages cell arrays to points, so NaN marks the points next
//!   to such cells instead of pretending a value.
//! - `$ElementNodeData` → point arrays, each node getting the mean of the values its
//!   elements give it (nodes without any: 0).
//! - A field given at several time steps: the last step is used, with a note; sections of
//!   one step from several partitions are merged.

use crate::mesh::error::{check_count_fits, ErrAt};
use crate::mesh::raw::vtk_cell::{self, Class};
use crate::mesh::{LoadError, RawArray, RawCells, RawMesh};
use std::collections::HashMap;
use std::path::Path;

/// Reads a Gmsh MSH 4.1 file.
pub fn read(path: &Path, bytes: &[u8]) -> Result<RawMesh, LoadError> {
    let err = ErrAt(path);
    let mut c = Cursor {
        b: bytes,
        pos: 0,
        line: 1,
        bin: None,
        binary_file: false,
        err,
        section: "$MeshFormat section".into(),
    };
    let mut notes = vec![read_mesh_format(&mut c, path)?];
    let mut nodes: Option<Nodes> = None;
    let mut elements: Option<Elements> = None;
    let mut data: Vec<DataSection> = Vec::new();
    let mut ignored: Vec<String> = Vec::new();
    loop {
        c.skip_ws();
        if c.pos >= c.b.len() {
            break;
        }
        c.section = String::new();
        let name = c.section_start()?;
        c.section = format!("${name} section");
        match name.as_str() {
            "Nodes" => {
                if nodes.is_some() {
                    return Err(c.fail("a second $Nodes section: tetcast reads files with one"));
                }
                nodes = Some(read_nodes(&mut c)?);
            }
            "Elements" => {
                if elements.is_some() {
                    return Err(c.fail("a second $Elements section: tetcast reads files with one"));
                }
                elements = Some(read_elements(&mut c)?);
            }
            "NodeData" | "ElementData" | "ElementNodeData" => {
                let kind = match name.as_str() {
                    "NodeData" => DataKind::Node,
                    "ElementData" => DataKind::Element,
                    _ => DataKind::ElementNode,
                };
                data.push(read_data(&mut c, kind)?);
            }
            "MeshFormat" => return Err(c.fail("a second $MeshFormat section")),
            _ => {
                // $Entities, $PhysicalNames, $InterpolationScheme, ...: nothing for us.
                c.skip_section(&name)?;
                match name.as_str() {
                    "PartitionedEntities" => {
                        notes.push("partitioned file: the partitions are read as one mesh".into())
                    }
                    "Periodic" | "GhostElements" | "Parametrizations" => {
                        ignored.push(format!("${name}"))
                    }
                    _ => {}
                }
                continue;
            }
        }
        c.expect_end(&name)?;
    }
    let nodes = nodes.ok_or_else(|| err.at("file", "the file has no $Nodes section"))?;
    let elements = elements.ok_or_else(|| err.at("file", "the file has no $Elements section"))?;
    if nodes.parametric {
        notes.push("parametric node coordinates ignored".into());
    }
    if !ignored.is_empty() {
        notes.push(format!("sections not used: {}", ignored.join(", ")));
    }
    assemble(err, nodes, elements, data, notes)
}

// --------------------------------------------------------------------------------------
// Byte cursor: ASCII tokens (tracking the line) or binary numbers (tracking the byte).

#[derive(Debug, Clone, Copy)]
struct Binary {
    big_endian: bool,
    size_t: usize,
}

struct Cursor<'a> {
    b: &'a [u8],
    pos: usize,
    /// Line of `pos`; only meaningful in ASCII files.
    line: usize,
    /// How numbers are read now (`None`: text, also in the text parts of binary files).
    bin: Option<Binary>,
    /// Places in binary files are bytes, in ASCII files lines.
    binary_file: bool,
    err: ErrAt<'a>,
    /// Where we are, for error places: `$Nodes section`, `$NodeData "speed"`, ...
    section: String,
}

fn is_ws(b: u8) -> bool {
    matches!(b, b' ' | b'\t' | b'\r' | b'\n' | 0x0b | 0x0c)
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

fn parse_u64(t: &[u8]) -> Option<u64> {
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

fn parse_i64(t: &[u8]) -> Option<i64> {
    match t.split_first() {
        Some((b'-', rest)) => parse_u64(rest).and_then(|v| 0i64.checked_sub_unsigned(v)),
        Some((b'+', rest)) => parse_u64(rest).and_then(|v| i64::try_from(v).ok()),
        _ => parse_u64(t).and_then(|v| i64::try_from(v).ok()),
    }
}

fn parse_f64(t: &[u8]) -> Option<f64> {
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
    fn place(&self) -> String {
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

    fn fail(&self, problem: impl Into<String>) -> LoadError {
        self.err.at(self.place(), problem)
    }

    fn remaining(&self) -> u64 {
        (self.b.len() - self.pos) as u64
    }

    fn skip_ws(&mut self) {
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
    fn token(&mut self) -> Option<&'a [u8]> {
        self.skip_ws();
        let start = self.pos;
        while self.pos < self.b.len() && !is_ws(self.b[self.pos]) {
            self.pos += 1;
        }
        (self.pos > start).then(|| &self.b[start..self.pos])
    }

    fn text<T>(&mut self, what: &str, parse: fn(&[u8]) -> Option<T>) -> Result<T, LoadError> {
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
    fn end_of_line(&mut self) -> Result<(), LoadError> {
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

    fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8], LoadError> {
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
    fn size_t(&mut self, what: &str) -> Result<u64, LoadError> {
        match self.bin {
            None => self.text(what, parse_u64),
            Some(bin) => self.bin_uint(bin, bin.size_t, what),
        }
    }

    /// An `int` value (dimensions, entity tags, element types).
    fn int(&mut self, what: &str) -> Result<i64, LoadError> {
        match self.bin {
            None => self.text(what, parse_i64),
            Some(bin) => self.bin_i32(bin, what).map(i64::from),
        }
    }

    /// The `int` tag of a binary data entry, or the `size_t` tag of an ASCII one.
    fn data_tag(&mut self, what: &str) -> Result<u64, LoadError> {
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

    fn f64(&mut self, what: &str) -> Result<f64, LoadError> {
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
    fn section_start(&mut self) -> Result<String, LoadError> {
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

    fn expect_end(&mut self, name: &str) -> Result<(), LoadError> {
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
    fn skip_section(&mut self, name: &str) -> Result<(), LoadError> {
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

// --------------------------------------------------------------------------------------
// $MeshFormat

fn read_mesh_format(c: &mut Cursor<'_>, path: &Path) -> Result<String, LoadError> {
    if c.b.starts_with(b"\xEF\xBB\xBF") {
        c.pos = 3;
    }
    let first = c.token().unwrap_or_default();
    if first.starts_with(b"$NOD") {
        return Err(version_error(c, path, "1"));
    }
    if first != b"$MeshFormat" {
        return Err(c.fail(format!(
            "not a Gmsh .msh file: it begins with \"{}\", not $MeshFormat",
            show(first)
        )));
    }
    c.end_of_line()?;
    let version = c.token().unwrap_or_default();
    if parse_f64(version) != Some(4.1) {
        return Err(version_error(c, path, &show(version)));
    }
    let file_type = c.text("the file type (0 ASCII, 1 binary)", parse_u64)?;
    let data_size = c.text("the data size", parse_u64)?;
    let note = match file_type {
        0 => "Gmsh MSH 4.1 ASCII".to_string(),
        1 => {
            if data_size != 4 && data_size != 8 {
                return Err(c.fail(format!(
                    "binary size_t size {data_size} is not supported (4 or 8 bytes)"
                )));
            }
            c.end_of_line()?;
            let one = c.take(4, "the endianness check")?;
            let big_endian = match one {
                [1, 0, 0, 0] => false,
                [0, 0, 0, 1] => true,
                _ => {
                    return Err(c.fail(format!(
                        "the binary check integer reads {:?}, not 1 in either byte order",
                        one
                    )))
                }
            };
            c.bin = Some(Binary {
                big_endian,
                size_t: data_size as usize,
            });
            c.binary_file = true;
            format!(
                "Gmsh MSH 4.1 binary, {}-endian, {data_size}-byte size_t",
                if big_endian { "big" } else { "little" }
            )
        }
        _ => {
            return Err(c.fail(format!(
                "file type {file_type} is neither 0 (ASCII) nor 1 (binary)"
            )))
        }
    };
    c.expect_end("MeshFormat")?;
    Ok(note)
}

fn version_error(c: &Cursor<'_>, path: &Path, version: &str) -> LoadError {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "mesh".into());
    let out = path.with_file_name(format!("{stem}_msh41.msh"));
    // `gmsh -save` writes the mesh only; the fields are views and need writing too.
    let has_data = [&b"$NodeData"[..], b"$ElementData", b"$ElementNodeData"]
        .iter()
        .any(|tag| c.b.windows(tag.len()).any(|w| w == *tag));
    let fields = if has_data {
        " (that keeps the mesh only: to keep the $NodeData / $ElementData fields, also \
         write each view, e.g. gmsh.view.write(tag, path, append=True) in gmsh's Python API)"
    } else {
        ""
    };
    c.fail(format!(
        "Gmsh MSH version {version} is not supported: tetcast reads MSH 4.1. Convert the file \
         with `gmsh {} -save -format msh41 -o {}`{fields}",
        path.display(),
        out.display()
    ))
}

// --------------------------------------------------------------------------------------
// $Nodes and $Elements

struct Nodes {
    tags: Vec<u64>,
    points: Vec<[f64; 3]>,
    parametric: bool,
}

fn read_nodes(c: &mut Cursor<'_>) -> Result<Nodes, LoadError> {
    let n_blocks = c.size_t("the number of entity blocks")?;
    let n_nodes = c.size_t("the number of nodes")?;
    c.size_t("the smallest node tag")?;
    c.size_t("the largest node tag")?;
    // Fewest bytes a node / block header can take: a tag and 3 coordinates.
    let (node_min, block_min) = match c.bin {
        None => (8, 8),
        Some(b) => (b.size_t as u64 + 24, 12 + b.size_t as u64),
    };
    let place = c.section.clone();
    let n_nodes = check_count_fits(c.err, &place, "node", n_nodes, node_min, c.remaining())?;
    let n_blocks = check_count_fits(
        c.err,
        &place,
        "entity block",
        n_blocks,
        block_min,
        c.remaining(),
    )?;
    let mut tags = Vec::with_capacity(n_nodes);
    let mut points = Vec::with_capacity(n_nodes);
    let mut parametric = false;
    for block in 1..=n_blocks {
        let dim = c.int("an entity dimension")?;
        c.int("an entity tag")?;
        let param = c.int("the parametric flag")?;
        let n = c.size_t("the number of nodes in the block")?;
        if !(0..=3).contains(&dim) {
            return Err(c.fail(format!(
                "entity block {block}: dimension {dim} is not 0 to 3"
            )));
        }
        if param != 0 && param != 1 {
            return Err(c.fail(format!(
                "entity block {block}: parametric flag {param} is neither 0 nor 1"
            )));
        }
        if n > (n_nodes - tags.len()) as u64 {
            return Err(c.fail(format!(
                "entity block {block} brings the node count past the {n_nodes} the section \
                 header declares"
            )));
        }
        let n = n as usize;
        parametric |= param == 1;
        for _ in 0..n {
            tags.push(c.size_t("a node tag")?);
        }
        // Parametric nodes add u (curves), u v (surfaces), u v w (volumes).
        let extra = if param == 1 { dim as usize } else { 0 };
        for _ in 0..n {
            let x = c.f64("an x coordinate")?;
            let y = c.f64("a y coordinate")?;
            let z = c.f64("a z coordinate")?;
            for _ in 0..extra {
                c.f64("a parametric coordinate")?;
            }
            points.push([x, y, z]);
        }
    }
    if tags.len() != n_nodes {
        return Err(c.fail(format!(
            "the entity blocks hold {} nodes, the section header declares {n_nodes}",
            tags.len()
        )));
    }
    Ok(Nodes {
        tags,
        points,
        parametric,
    })
}

/// Elements in file order, node tags in Gmsh order (mapped and reordered in `assemble`).
struct Elements {
    tags: Vec<u64>,
    types: Vec<u8>,
    offsets: Vec<usize>,
    nodes: Vec<u64>,
}

fn read_elements(c: &mut Cursor<'_>) -> Result<Elements, LoadError> {
    let n_blocks = c.size_t("the number of entity blocks")?;
    let n_elements = c.size_t("the number of elements")?;
    c.size_t("the smallest element tag")?;
    c.size_t("the largest element tag")?;
    let (word, block_min) = match c.bin {
        None => (2, 8),
        Some(b) => (b.size_t as u64, 12 + b.size_t as u64),
    };
    let place = c.section.clone();
    let n_elements = check_count_fits(
        c.err,
        &place,
        "element",
        n_elements,
        2 * word,
        c.remaining(),
    )?;
    let n_blocks = check_count_fits(
        c.err,
        &place,
        "entity block",
        n_blocks,
        block_min,
        c.remaining(),
    )?;
    let mut e = Elements {
        tags: Vec::with_capacity(n_elements),
        types: Vec::with_capacity(n_elements),
        offsets: Vec::with_capacity(n_elements + 1),
        nodes: Vec::new(),
    };
    e.offsets.push(0);
    for block in 1..=n_blocks {
        let dim = c.int("an entity dimension")?;
        c.int("an entity tag")?;
        let code = c.int("an element type")?;
        let n = c.size_t("the number of elements in the block")?;
        let Some(ty) = gmsh_type(code) else {
            // Name the first element of the block when there is one.
            let first = if n > 0 {
                c.size_t("an element tag").ok()
            } else {
                None
            };
            let what = match code {
                34 => "polygon elements are not supported".to_string(),
                35 => "polyhedron elements are not supported".to_string(),
                _ => format!("unknown Gmsh element type {code}"),
            };
            let problem = format!(
                "{what} (type {code}, entity block {block} of dimension {dim}, {n} elements)"
            );
            return Err(match first {
                Some(tag) => c.err.at(format!("element {tag}"), problem),
                None => c.fail(problem),
            });
        };
        if n > (n_elements - e.tags.len()) as u64 {
            return Err(c.fail(format!(
                "entity block {block} brings the element count past the {n_elements} the \
                 section header declares"
            )));
        }
        let n = check_count_fits(
            c.err,
            &c.place(),
            "element",
            n,
            (1 + ty.nodes as u64) * word,
            c.remaining(),
        )?;
        e.nodes.reserve(n * ty.nodes);
        for _ in 0..n {
            e.tags.push(c.size_t("an element tag")?);
            for _ in 0..ty.nodes {
                e.nodes.push(c.size_t("a node tag")?);
            }
            e.types.push(code as u8);
            e.offsets.push(e.nodes.len());
        }
    }
    if e.tags.len() != n_elements {
        return Err(c.fail(format!(
            "the entity blocks hold {} elements, the section header declares {n_elements}",
            e.tags.len()
        )));
    }
    Ok(e)
}

/// How a Gmsh element type maps to VTK.
#[derive(Debug, Clone, Copy)]
struct GmshType {
    /// Nodes per element in the file.
    nodes: usize,
    vtk: u8,
    /// VTK node `i` is Gmsh node `order[i]`; nodes past `order.len()` follow in Gmsh
    /// order, except where `truncate` drops them.
    order: &'static [usize],
    truncate: bool,
}

// Node orders, checked against the reference coordinates gmsh 4.15 reports
// (gmsh.model.mesh.getElementProperties) and VTK's cell documentation. Corners agree for
// the tet, hexahedron and pyramid. The prism's do not: Gmsh's (0,1,2) triangle faces its
// (3,4,5) one, VTK's wedge has the (0,1,2) normal pointing away from it, so corners 1/2 and
// 4/5 swap (as meshio does). Mid-edge and mid-face nodes are listed in different orders;
// the tables below give VTK's full order for the quadratic types, although tetcast only
// uses the corners (it linearises).
const WEDGE6: [usize; 6] = [0, 2, 1, 3, 5, 4];
const TET10: [usize; 10] = [0, 1, 2, 3, 4, 5, 6, 7, 9, 8];
const HEX20: [usize; 20] = [
    0, 1, 2, 3, 4, 5, 6, 7, 8, 11, 13, 9, 16, 18, 19, 17, 10, 12, 14, 15,
];
const HEX27: [usize; 27] = [
    0, 1, 2, 3, 4, 5, 6, 7, 8, 11, 13, 9, 16, 18, 19, 17, 10, 12, 14, 15, 22, 23, 21, 24, 20, 25,
    26,
];
// Edges of the swapped wedge: VTK (0,1) = Gmsh (0,2) = node 7, and so on.
const WEDGE15: [usize; 15] = [0, 2, 1, 3, 5, 4, 7, 9, 6, 13, 14, 12, 8, 11, 10];
const WEDGE18: [usize; 18] = [0, 2, 1, 3, 5, 4, 7, 9, 6, 13, 14, 12, 8, 11, 10, 16, 17, 15];
const PYRAMID13: [usize; 13] = [0, 1, 2, 3, 4, 5, 8, 10, 6, 7, 9, 11, 12];

// (Gmsh code, nodes) of the Lagrange families past quadratic, from gmsh's element table.
#[rustfmt::skip]
const LINES: &[(i64, usize)] = &[
    (26, 4), (27, 5), (28, 6), (62, 7), (63, 8), (64, 9), (65, 10), (66, 11),
];
#[rustfmt::skip]
const TRIANGLES: &[(i64, usize)] = &[
    (20, 9), (21, 10), (22, 12), (23, 15), (24, 15), (25, 21), (42, 28), (43, 36), (44, 45),
    (45, 55), (46, 66), (52, 18), (53, 21), (54, 24), (55, 27), (56, 30),
];
#[rustfmt::skip]
const QUADS: &[(i64, usize)] = &[
    (36, 16), (37, 25), (38, 36), (39, 12), (40, 16), (41, 20), (47, 49), (48, 64), (49, 81),
    (50, 100), (51, 121), (57, 24), (58, 28), (59, 32), (60, 36), (61, 40),
];
#[rustfmt::skip]
const TETS: &[(i64, usize)] = &[
    (29, 20), (30, 35), (31, 56), (32, 22), (33, 28), (71, 84), (72, 120), (73, 165),
    (74, 220), (75, 286), (79, 34), (80, 40), (81, 46), (82, 52), (83, 58), (137, 16),
];
#[rustfmt::skip]
const HEXES: &[(i64, usize)] = &[
    (92, 64), (93, 125), (94, 216), (95, 343), (96, 512), (97, 729), (98, 1000), (99, 32),
    (100, 44), (101, 56), (102, 68), (103, 80), (104, 92), (105, 104),
];
#[rustfmt::skip]
const PYRAMIDS: &[(i64, usize)] = &[
    (118, 30), (119, 55), (120, 91), (121, 140), (122, 204), (123, 285), (124, 385), (125, 21),
    (126, 29), (127, 37), (128, 45), (129, 53), (130, 61), (131, 69),
];

/// The VTK mapping of Gmsh element type `code`, or `None` for types tetcast does not know.
/// Higher-order types past the quadratic ones become VTK Lagrange cells of the same shape;
/// their corners come first in both formats (and the same, for tets, hexahedra and
/// pyramids), the other nodes keep Gmsh's order, which is not VTK's: only corners are used.
fn gmsh_type(code: i64) -> Option<GmshType> {
    use vtk_cell as v;
    let same = |nodes, vtk| GmshType {
        nodes,
        vtk,
        order: &[],
        truncate: false,
    };
    let ordered = |nodes, vtk, order: &'static [usize]| GmshType {
        nodes,
        vtk,
        order,
        truncate: false,
    };
    Some(match code {
        1 => same(2, 3),
        2 => same(3, 5),
        3 => same(4, 9),
        4 => same(4, v::TETRA),
        5 => same(8, v::HEXAHEDRON),
        6 => ordered(6, v::WEDGE, &WEDGE6),
        7 => same(5, v::PYRAMID),
        8 => same(3, 21),
        9 => same(6, 22),
        10 => same(9, 28),
        11 => ordered(10, v::QUADRATIC_TETRA, &TET10),
        12 => ordered(27, v::TRIQUADRATIC_HEXAHEDRON, &HEX27),
        13 => ordered(18, v::BIQUADRATIC_QUADRATIC_WEDGE, &WEDGE18),
        // VTK's 13-node pyramid: the base-centre node 13 is dropped.
        14 => GmshType {
            nodes: 14,
            vtk: v::QUADRATIC_PYRAMID,
            order: &PYRAMID13,
            truncate: true,
        },
        15 => same(1, 1),
        16 => same(8, 23),
        17 => ordered(20, v::QUADRATIC_HEXAHEDRON, &HEX20),
        18 => ordered(15, v::QUADRATIC_WEDGE, &WEDGE15),
        19 => ordered(13, v::QUADRATIC_PYRAMID, &PYRAMID13),
        _ => {
            let find = |table: &[(i64, usize)]| table.iter().find(|e| e.0 == code).map(|e| e.1);
            if let Some(n) = find(LINES) {
                same(n, 68) // Lagrange curve
            } else if let Some(n) = find(TRIANGLES) {
                same(n, 69) // Lagrange triangle
            } else if let Some(n) = find(QUADS) {
                same(n, 70) // Lagrange quadrilateral
            } else if let Some(n) = find(TETS) {
                same(n, v::LAGRANGE_TETRAHEDRON)
            } else if let Some(n) = find(HEXES) {
                same(n, v::LAGRANGE_HEXAHEDRON)
            } else if let Some(n) = find(PYRAMIDS) {
                same(n, v::LAGRANGE_PYRAMID)
            } else {
                return None;
            }
        }
    })
}

// --------------------------------------------------------------------------------------
// $NodeData, $ElementData, $ElementNodeData

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum DataKind {
    Node,
    Element,
    ElementNode,
}

impl DataKind {
    fn section(self) -> &'static str {
        match self {
            DataKind::Node => "$NodeData",
            DataKind::Element => "$ElementData",
            DataKind::ElementNode => "$ElementNodeData",
        }
    }
}

struct DataSection {
    kind: DataKind,
    name: String,
    time: f64,
    step: i64,
    partition: i64,
    components: usize,
    /// Node or element tag of each entry.
    tags: Vec<u64>,
    /// `$ElementNodeData`: nodes per entry (values are `nodes × components`).
    per_entry: Vec<usize>,
    values: Vec<f64>,
    /// `$NodeData "speed"`, for errors found when the data is mapped.
    place: String,
}

fn read_data(c: &mut Cursor<'_>, kind: DataKind) -> Result<DataSection, LoadError> {
    // The tag header is text, one tag a line, even in binary files.
    let bin = c.bin.take();
    let header = read_data_header(c, kind);
    c.bin = bin;
    let (name, time, ints) = header?;
    c.section = format!("{} \"{name}\"", kind.section());
    if ints.len() < 3 {
        return Err(c.fail(format!(
            "{} integer tags, expected at least 3 (time step, components, entries)",
            ints.len()
        )));
    }
    let step = ints[0];
    let components = ints[1];
    let entries = ints[2];
    let partition = ints.get(3).copied().unwrap_or(0);
    if !(1..=1024).contains(&components) {
        return Err(c.fail(format!(
            "{components} components per value (1 to 1024 allowed)"
        )));
    }
    let components = components as usize;
    let entries =
        u64::try_from(entries).map_err(|_| c.fail(format!("entry count {entries} is negative")))?;
    if bin.is_some() {
        c.end_of_line()?;
    }
    // Fewest bytes an entry takes: a tag (and node count) and its values.
    let fixed = if kind == DataKind::ElementNode { 2 } else { 1 };
    let min_each = match bin {
        None => 2 * (fixed + components as u64),
        Some(_) => 4 * fixed + 8 * components as u64,
    };
    let place = c.place();
    let entries = check_count_fits(c.err, &place, "entry", entries, min_each, c.remaining())?;
    let mut d = DataSection {
        kind,
        name,
        time,
        step,
        partition,
        components,
        tags: Vec::with_capacity(entries),
        per_entry: Vec::new(),
        values: Vec::with_capacity(if kind == DataKind::ElementNode {
            entries
        } else {
            entries * components
        }),
        place: c.section.clone(),
    };
    let tag_what = if kind == DataKind::Node {
        "a node tag"
    } else {
        "an element tag"
    };
    for _ in 0..entries {
        d.tags.push(c.data_tag(tag_what)?);
        let nodes = if kind == DataKind::ElementNode {
            let n = c.data_tag("a node count")?;
            // No element has more than 1000 nodes; refuse before reading that many values.
            if n > 1000 {
                return Err(c.fail(format!("{n} nodes per element (at most 1000)")));
            }
            d.per_entry.push(n as usize);
            n as usize
        } else {
            1
        };
        for _ in 0..nodes * components {
            d.values.push(c.f64("a value")?);
        }
    }
    Ok(d)
}

/// String tags (name first), real tags (time first), integer tags.
fn read_data_header(
    c: &mut Cursor<'_>,
    kind: DataKind,
) -> Result<(String, f64, Vec<i64>), LoadError> {
    let n_strings = c.text("the number of string tags", parse_u64)?;
    let mut name = String::new();
    for i in 0..n_strings {
        c.skip_ws();
        let s = if c.b.get(c.pos) == Some(&b'"') {
            let start = c.pos + 1;
            let len = c.b[start..]
                .iter()
                .position(|&b| b == b'"' || b == b'\n')
                .filter(|&l| c.b[start + l] == b'"')
                .ok_or_else(|| c.fail("a string tag without its closing quote"))?;
            c.pos = start + len + 1;
            &c.b[start..start + len]
        } else {
            c.token().unwrap_or_default()
        };
        if i == 0 {
            name = String::from_utf8_lossy(s).into_owned();
        }
    }
    if name.is_empty() {
        name = format!("{} field", kind.section());
    }
    c.section = format!("{} \"{name}\"", kind.section());
    let n_reals = c.text("the number of real tags", parse_u64)?;
    let mut time = 0.0;
    for i in 0..n_reals {
        let v = c.text("a real tag", parse_f64)?;
        if i == 0 {
            time = v;
        }
    }
    let n_ints = c.text("the number of integer tags", parse_u64)?;
    if n_ints > 64 {
        return Err(c.fail(format!("{n_ints} integer tags (at most 64 expected)")));
    }
    let mut ints = Vec::with_capacity(n_ints as usize);
    for _ in 0..n_ints {
        ints.push(c.text("an integer tag", parse_i64)?);
    }
    Ok((name, time, ints))
}

// --------------------------------------------------------------------------------------
// Assembly: tags to indices, Gmsh to VTK cells, data to arrays.

/// Tag → index, dense when the tags span little more than their count.
enum TagMap {
    Dense { min: u64, index: Vec<u32> },
    Sparse(HashMap<u64, u32>),
}

impl TagMap {
    /// Fails with the repeated tag and its two positions.
    fn new(tags: &[u64]) -> Result<TagMap, (u64, usize, usize)> {
        let (Some(&min), Some(&max)) = (tags.iter().min(), tags.iter().max()) else {
            return Ok(TagMap::Dense {
                min: 0,
                index: Vec::new(),
            });
        };
        let span = max - min;
        if span <= 2 * tags.len() as u64 + 1024 {
            let mut index = vec![u32::MAX; span as usize + 1];
            for (i, &t) in tags.iter().enumerate() {
                let slot = &mut index[(t - min) as usize];
                if *slot != u32::MAX {
                    return Err((t, *slot as usize, i));
                }
                *slot = i as u32;
            }
            Ok(TagMap::Dense { min, index })
        } else {
            let mut map = HashMap::with_capacity(tags.len());
            for (i, &t) in tags.iter().enumerate() {
                if let Some(first) = map.insert(t, i as u32) {
                    return Err((t, first as usize, i));
                }
            }
            Ok(TagMap::Sparse(map))
        }
    }

    fn get(&self, tag: u64) -> Option<usize> {
        match self {
            TagMap::Dense { min, index } => tag
                .checked_sub(*min)
                .and_then(|k| index.get(k as usize))
                .filter(|&&i| i != u32::MAX)
                .map(|&i| i as usize),
            TagMap::Sparse(map) => map.get(&tag).map(|&i| i as usize),
        }
    }
}

fn assemble(
    err: ErrAt<'_>,
    nodes: Nodes,
    mut elements: Elements,
    data: Vec<DataSection>,
    mut notes: Vec<String>,
) -> Result<RawMesh, LoadError> {
    let n_points = nodes.points.len();
    if n_points > u32::MAX as usize {
        return Err(err.at(
            "$Nodes section",
            format!("{n_points} nodes: at most 2^32 − 1"),
        ));
    }
    let node_map = TagMap::new(&nodes.tags)
        .map_err(|(t, _, _)| err.at("$Nodes section", format!("node tag {t} is given twice")))?;
    let element_map = TagMap::new(&elements.tags)
        .map_err(|(t, _, _)| err.at(format!("element {t}"), "the element tag is given twice"))?;

    // Element nodes as indices, still in Gmsh order (`$ElementNodeData` refers to it).
    let mut conn = Vec::with_capacity(elements.nodes.len());
    for (e, &tag) in elements.tags.iter().enumerate() {
        for &n in &elements.nodes[elements.offsets[e]..elements.offsets[e + 1]] {
            match node_map.get(n) {
                Some(i) => conn.push(i as u64),
                None => {
                    return Err(err.at(
                        format!("element {tag}"),
                        format!("node tag {n} is not defined in the $Nodes section"),
                    ))
                }
            }
        }
    }
    // The tags are mapped: free them before the arrays are built.
    elements.nodes = Vec::new();

    let mut point_arrays: Vec<RawArray> = Vec::new();
    let mut cell_arrays: Vec<RawArray> = Vec::new();
    let mut counts = [0usize; 3];
    for group in group_fields(&data, &mut notes) {
        let first = group[0];
        let components = first.components;
        if let Some(d) = group.iter().find(|d| d.components != components) {
            return Err(err.at(
                d.place.clone(),
                format!(
                    "{} components at time step {}, {components} in another partition",
                    d.components, d.step
                ),
            ));
        }
        let name = first.name.clone();
        match first.kind {
            DataKind::Node => {
                counts[0] += 1;
                let mut values = vec![0.0; n_points * components];
                let mut have = vec![false; n_points];
                for d in &group {
                    for (k, &tag) in d.tags.iter().enumerate() {
                        let i = node_map.get(tag).ok_or_else(|| {
                            err.at(
                                d.place.clone(),
                                format!("node tag {tag} is not in the $Nodes section"),
                            )
                        })?;
                        have[i] = true;
                        values[i * components..(i + 1) * components]
                            .copy_from_slice(&d.values[k * components..(k + 1) * components]);
                    }
                }
                note_missing_nodes(&mut notes, &name, "$NodeData", &have);
                point_arrays.push(RawArray::new(name, components, values));
            }
            DataKind::Element => {
                counts[1] += 1;
                let mut values = vec![f64::NAN; elements.tags.len() * components];
                let mut have = vec![false; elements.tags.len()];
                for d in &group {
                    for (k, &tag) in d.tags.iter().enumerate() {
                        let e = element_map.get(tag).ok_or_else(|| {
                            err.at(
                                d.place.clone(),
                                format!("element tag {tag} is not in the $Elements section"),
                            )
                        })?;
                        have[e] = true;
                        values[e * components..(e + 1) * components]
                            .copy_from_slice(&d.values[k * components..(k + 1) * components]);
                    }
                }
                let missing = (0..elements.tags.len())
                    .filter(|&e| !have[e] && is_volume(elements.types[e]))
                    .count();
                if missing > 0 {
                    notes.push(format!(
                        "$ElementData \"{name}\": {missing} volume elements have no value (NaN)"
                    ));
                }
                cell_arrays.push(RawArray::new(name, components, values));
            }
            DataKind::ElementNode => {
                counts[2] += 1;
                let mut sum = vec![0.0; n_points * components];
                let mut count = vec![0u32; n_points];
                for d in &group {
                    let mut at = 0;
                    for (k, &tag) in d.tags.iter().enumerate() {
                        let e = element_map.get(tag).ok_or_else(|| {
                            err.at(
                                d.place.clone(),
                                format!("element tag {tag} is not in the $Elements section"),
                            )
                        })?;
                        let nodes = &conn[elements.offsets[e]..elements.offsets[e + 1]];
                        let given = d.per_entry[k];
                        if given != nodes.len() {
                            return Err(err.at(
                                d.place.clone(),
                                format!(
                                    "element {tag} has {} nodes, its entry gives {given}",
                                    nodes.len()
                                ),
                            ));
                        }
                        for &p in nodes {
                            let p = p as usize;
                            count[p] += 1;
                            for c in 0..components {
                                sum[p * components + c] += d.values[at + c];
                            }
                            at += components;
                        }
                    }
                }
                let have: Vec<bool> = count.iter().map(|&n| n > 0).collect();
                for (p, &n) in count.iter().enumerate() {
                    if n > 0 {
                        for v in &mut sum[p * components..(p + 1) * components] {
                            *v /= f64::from(n);
                        }
                    }
                }
                let name = if point_arrays.iter().any(|a| a.name == name) {
                    format!("{name}_element_node")
                } else {
                    name
                };
                notes.push(format!(
                    "$ElementNodeData \"{name}\" averaged to nodes (mean over the elements \
                     at each node)"
                ));
                note_missing_nodes(&mut notes, &name, "$ElementNodeData", &have);
                point_arrays.push(RawArray::new(name, components, sum));
            }
        }
    }
    let plural =
        |n: usize, what: &str| format!("{n} {what} field{}", if n == 1 { "" } else { "s" });
    let found: Vec<String> = ["$NodeData", "$ElementData", "$ElementNodeData"]
        .iter()
        .zip(counts)
        .filter(|(_, n)| *n > 0)
        .map(|(what, n)| plural(n, what))
        .collect();
    if !found.is_empty() {
        notes.push(found.join(", "));
    }

    let mut cells = RawCells::default();
    cells.offsets.reserve(elements.tags.len() + 1);
    cells.types.reserve(elements.tags.len());
    cells.connectivity.reserve(conn.len());
    let mut vtk_nodes: Vec<u64> = Vec::with_capacity(32);
    for e in 0..elements.tags.len() {
        let gmsh = &conn[elements.offsets[e]..elements.offsets[e + 1]];
        let code = elements.types[e];
        let Some(ty) = gmsh_type(i64::from(code)) else {
            // Not reached: types were checked while reading.
            let tag = elements.tags[e];
            return Err(err.at(format!("element {tag}"), format!("element type {code}")));
        };
        vtk_nodes.clear();
        vtk_nodes.extend(ty.order.iter().map(|&k| gmsh[k]));
        if !ty.truncate {
            vtk_nodes.extend_from_slice(&gmsh[ty.order.len()..]);
        }
        cells.push(ty.vtk, &vtk_nodes);
    }
    if cells.offsets.is_empty() {
        cells.offsets.push(0);
    }
    Ok(RawMesh {
        points: nodes.points,
        cells,
        point_arrays,
        cell_arrays,
        notes,
        ..RawMesh::default()
    })
}

fn is_volume(gmsh_code: u8) -> bool {
    gmsh_type(i64::from(gmsh_code))
        .is_some_and(|t| matches!(vtk_cell::classify(t.vtk), Class::Volume { .. }))
}

fn note_missing_nodes(notes: &mut Vec<String>, name: &str, section: &str, have: &[bool]) {
    let missing = have.iter().filter(|&&h| !h).count();
    if missing > 0 {
        notes.push(format!(
            "{section} \"{name}\": {missing} of {} nodes have no value, set to 0",
            have.len()
        ));
    }
}

/// Sections grouped by (kind, name) in order of first appearance; of each group only the
/// sections of its last time step (several of them when partitions split it).
fn group_fields<'d>(data: &'d [DataSection], notes: &mut Vec<String>) -> Vec<Vec<&'d DataSection>> {
    let mut keys: Vec<(DataKind, &str)> = Vec::new();
    for d in data {
        if !keys.contains(&(d.kind, d.name.as_str())) {
            keys.push((d.kind, d.name.as_str()));
        }
    }
    let mut groups = Vec::new();
    for (kind, name) in keys {
        let all: Vec<&DataSection> = data
            .iter()
            .filter(|d| d.kind == kind && d.name == name)
            .collect();
        let last = all.iter().map(|d| d.step).max().unwrap_or(0);
        let mut steps: Vec<i64> = all.iter().map(|d| d.step).collect();
        steps.sort_unstable();
        steps.dedup();
        let chosen: Vec<&DataSection> = all.into_iter().filter(|d| d.step == last).collect();
        if steps.len() > 1 {
            notes.push(format!(
                "{} \"{name}\": {} time steps, using the last (step {last}, time {})",
                kind.section(),
                steps.len(),
                chosen[0].time
            ));
        }
        let mut partitions: Vec<i64> = chosen.iter().map(|d| d.partition).collect();
        partitions.sort_unstable();
        partitions.dedup();
        if partitions.len() > 1 {
            notes.push(format!(
                "{} \"{name}\": {} partitions merged",
                kind.section(),
                partitions.len()
            ));
        }
        groups.push(chosen);
    }
    groups
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read_str(s: &str) -> Result<RawMesh, LoadError> {
        read(Path::new("t.msh"), s.as_bytes())
    }

    const HEAD: &str = "$MeshFormat\n4.1 0 8\n$EndMeshFormat\n";

    /// One tet, tags 10..13, plus a point element.
    fn one_tet(extra: &str) -> String {
        format!(
            "{HEAD}$Nodes\n1 4 10 13\n3 1 0 4\n10\n11\n12\n13\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n\
             $EndNodes\n$Elements\n2 2 1 2\n0 1 15 1\n1 10\n3 1 4 1\n2 10 11 12 13\n\
             $EndElements\n{extra}"
        )
    }

    #[test]
    fn reads_one_tet_with_data() {
        let m = read_str(&one_tet(
            "$NodeData\n1\n\"s\"\n1\n0.0\n3\n0\n1\n3\n13 4\n10 1\n11 2\n$EndNodeData\n\
             $ElementNodeData\n1\n\"q\"\n0\n3\n0\n1\n1\n2 4 1 2 3 4\n$EndElementNodeData\n",
        ))
        .unwrap();
        assert_eq!(m.points.len(), 4);
        assert_eq!(m.cells.types, [1, vtk_cell::TETRA]);
        assert_eq!(m.cells.cell(1), [0, 1, 2, 3]);
        assert_eq!(m.point_arrays[0].values, [1.0, 2.0, 0.0, 4.0]);
        assert_eq!(m.point_arrays[1].values, [1.0, 2.0, 3.0, 4.0]);
        assert!(m
            .notes
            .iter()
            .any(|n| n.contains("1 of 4 nodes have no value")));
    }

    #[test]
    fn last_time_step_wins_and_partitions_merge() {
        let section = |step: u32, part: u32, entries: &str| {
            let n = entries.lines().count();
            format!(
                "$NodeData\n1\n\"s\"\n1\n{step}.5\n4\n{step}\n1\n{n}\n{part}\n{entries}\n\
                 $EndNodeData\n"
            )
        };
        let m = read_str(&one_tet(&format!(
            "{}{}{}",
            section(0, 0, "10 9\n11 9\n12 9\n13 9"),
            section(1, 1, "10 1\n11 2"),
            section(1, 2, "12 3\n13 4"),
        )))
        .unwrap();
        assert_eq!(m.point_arrays.len(), 1);
        assert_eq!(m.point_arrays[0].values, [1.0, 2.0, 3.0, 4.0]);
        let notes = m.notes.join("; ");
        assert!(
            notes.contains("2 time steps, using the last (step 1, time 1.5)"),
            "{notes}"
        );
        assert!(notes.contains("2 partitions merged"), "{notes}");
    }

    #[test]
    fn wedge_corners_turn_to_vtk_handedness() {
        let t = gmsh_type(6).unwrap();
        assert_eq!(t.order, WEDGE6);
        // Every order table is a permutation of its first nodes.
        for order in [&TET10[..], &HEX20, &HEX27, &WEDGE15, &WEDGE18, &PYRAMID13] {
            let mut s = order.to_vec();
            s.sort_unstable();
            assert!(s.iter().enumerate().all(|(i, &k)| i == k));
        }
    }

    #[test]
    fn header_problems_are_errors() {
        let e = read_str("$MeshFormat\n2.2 0 8\n$EndMeshFormat\n").unwrap_err();
        assert!(
            e.problem.contains("2.2") && e.problem.contains("msh41"),
            "{e}"
        );
        let e = read_str("$MeshFormat\n4.1 1 3\n").unwrap_err();
        assert!(e.problem.contains("size_t size 3"), "{e}");
        let e = read_str("hello").unwrap_err();
        assert!(e.problem.contains("not a Gmsh"), "{e}");
        let e = read_str(&format!("{HEAD}$Nodes\n0 0 1 1\n$EndNodes\n")).unwrap_err();
        assert!(e.problem.contains("no $Elements"), "{e}");
    }
}
