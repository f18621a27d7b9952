//! Reader of VTK XML unstructured grids (`.vtu`): `ascii`, inline `binary` (base64) and
//! `appended` arrays (base64 or raw), uncompressed or compressed (zlib, LZ4, LZMA),
//! UInt32 or UInt64 size headers, little- or big-endian.
//!
//! Hand-written on quick-xml rather than vtkio's XML path: vtkio 0.7.0-rc2 cannot read
//! appended *raw* data at all (its `binary` feature does not exist, so `encoding="raw"`
//! is an unknown variant), and its block decoder slices and allocates on header values
//! without checks (a zero block count underflows, a corrupt size panics or aborts), so
//! using it safely would mean decoding every header first anyway. The XML before
//! `<AppendedData>` is parsed as XML; the appended bytes, which may hold anything, are
//! only ever addressed by offset. Values become vtkio `IOBuffer`s and go through the
//! conversions shared with the legacy reader.

use super::vtk_model::{
    buffer_to_f64, buffer_to_indices, cell_types_from_indices, cells_from_offsets,
    points_from_buffer, scalar_type_from_xml,
};
use super::vtu_appended::{decode_base64, BlockError, Compressor, Framing};
use crate::mesh::error::ErrAt;
use crate::mesh::{LoadError, RawArray, RawMesh};
use quick_xml::events::{BytesStart, Event};
use std::collections::BTreeSet;
use std::path::Path;
use vtkio::model::{ByteOrder, IOBuffer, ScalarType};

/// Reads a `.vtu` file; several `<Piece>`s are concatenated (their points are not welded).
pub fn read(path: &Path, bytes: &[u8]) -> Result<RawMesh, LoadError> {
    let err = ErrAt(path);
    let doc = parse(err, bytes)?;
    let mut pieces = Vec::with_capacity(doc.pieces.len());
    for (i, p) in doc.pieces.iter().enumerate() {
        let label = if doc.pieces.len() > 1 {
            format!("piece {i}, ")
        } else {
            String::new()
        };
        pieces.push(decode_piece(err, &doc, p, &label)?);
    }
    let n_pieces = pieces.len();
    let mut raw = super::pvtu::merge(err, pieces, false)?;
    let mut notes = vec![doc.describe()];
    if n_pieces > 1 {
        notes.push(format!(
            "{n_pieces} pieces in one file, concatenated (points not welded)"
        ));
    }
    for name in &doc.skipped {
        notes.push(format!("array \"{name}\" holds strings: skipped"));
    }
    notes.append(&mut raw.notes);
    raw.notes = notes;
    Ok(raw)
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Format {
    Ascii,
    Binary,
    Appended,
}

/// One `<DataArray>` as declared; its values are decoded later.
#[derive(Debug)]
struct ArrayDesc {
    name: String,
    /// `None` for a non-numeric array (`String`), which is skipped.
    ty: Option<ScalarType>,
    comps: u64,
    format: Format,
    offset: u64,
    text: Vec<u8>,
    line: usize,
}

#[derive(Debug, Default)]
struct PieceDesc {
    n_points: u64,
    n_cells: u64,
    line: usize,
    points: Option<ArrayDesc>,
    cells: Vec<ArrayDesc>,
    point_data: Vec<ArrayDesc>,
    cell_data: Vec<ArrayDesc>,
}

struct Appended<'a> {
    raw: bool,
    /// The bytes after the `_` marker.
    data: &'a [u8],
    /// File byte of `data[0]`.
    start: usize,
    /// Every array offset, to bound each base64 array by the next one.
    offsets: BTreeSet<u64>,
}

struct Doc<'a> {
    framing: Framing,
    pieces: Vec<PieceDesc>,
    appended: Option<Appended<'a>>,
    formats: BTreeSet<Format>,
    skipped: Vec<String>,
}

impl Doc<'_> {
    fn describe(&self) -> String {
        let mut parts: Vec<&str> = Vec::new();
        for f in &self.formats {
            parts.push(match f {
                Format::Ascii => "ascii",
                Format::Binary => "inline base64",
                Format::Appended => match &self.appended {
                    Some(a) if a.raw => "appended raw",
                    _ => "appended base64",
                },
            });
        }
        let mut s = format!("VTU {}", parts.join(" + "));
        if self.formats.iter().any(|&f| f != Format::Ascii) {
            s += &format!(
                ", {}, {} headers",
                self.framing.compressor.label(),
                if self.framing.header64 {
                    "UInt64"
                } else {
                    "UInt32"
                }
            );
        }
        if self.framing.big_endian {
            s += ", big-endian";
        }
        s
    }
}

/// Counts lines up to a byte position, incrementally (positions only grow).
struct Lines<'a> {
    bytes: &'a [u8],
    pos: usize,
    line: usize,
}

impl Lines<'_> {
    fn at(&mut self, pos: usize) -> usize {
        let pos = pos.min(self.bytes.len());
        if pos > self.pos {
            self.line += self.bytes[self.pos..pos]
                .iter()
                .filter(|&&b| b == b'\n')
                .count();
            self.pos = pos;
        }
        self.line
    }
}

fn find(hay: &[u8], needle: &[u8]) -> Option<usize> {
    hay.windows(needle.len()).position(|w| w == needle)
}

/// The attributes of an element as (name, unescaped value).
fn attributes(
    err: ErrAt<'_>,
    e: &BytesStart<'_>,
    line: usize,
) -> Result<Vec<(String, String)>, LoadError> {
    let mut out = Vec::new();
    for a in e.attributes() {
        let a = a.map_err(|x| err.at(format!("line {line}"), format!("malformed XML: {x}")))?;
        let value = a
            .unescape_value()
            .map_err(|x| err.at(format!("line {line}"), format!("malformed XML: {x}")))?;
        out.push((
            String::from_utf8_lossy(a.key.as_ref()).into_owned(),
            value.into_owned(),
        ));
    }
    Ok(out)
}

fn get<'v>(attrs: &'v [(String, String)], key: &str) -> Option<&'v str> {
    attrs
        .iter()
        .find(|(k, _)| k == key)
        .map(|(_, v)| v.as_str())
}

fn number(
    err: ErrAt<'_>,
    place: &str,
    attrs: &[(String, String)],
    key: &str,
) -> Result<u64, LoadError> {
    let v = get(attrs, key).unwrap_or("0");
    v.trim().parse().map_err(|_| {
        err.at(
            place,
            format!("{key}=\"{v}\" is not a non-negative integer"),
        )
    })
}

#[derive(Clone, Copy, PartialEq)]
enum Section {
    None,
    PointData,
    CellData,
    Points,
    Cells,
    Other,
}

/// Parses the XML structure and locates the appended data.
fn parse<'a>(err: ErrAt<'_>, bytes: &'a [u8]) -> Result<Doc<'a>, LoadError> {
    let cut = find(bytes, b"<AppendedData");
    let xml = &bytes[..cut.unwrap_or(bytes.len())];
    let mut reader = quick_xml::Reader::from_reader(xml);
    let mut lines = Lines {
        bytes,
        pos: 0,
        line: 1,
    };
    let mut framing = None;
    let mut pieces = Vec::new();
    let mut piece: Option<PieceDesc> = None;
    let mut section = Section::None;
    let mut array: Option<(ArrayDesc, usize)> = None;
    let mut depth = 0usize;
    let mut formats = BTreeSet::new();
    let mut skipped = Vec::new();
    let mut offsets = BTreeSet::new();
    loop {
        let event = reader.read_event().map_err(|e| {
            // Counted afresh: the error may lie before the last position counted.
            let at = (reader.error_position() as usize).min(xml.len());
            let line = xml[..at].iter().filter(|&&b| b == b'\n').count() + 1;
            err.at(format!("line {line}"), format!("malformed XML: {e}"))
        })?;
        let line = lines.at(reader.buffer_position() as usize);
        let place = format!("line {line}");
        let (start, empty) = match &event {
            Event::Start(e) => (Some(e), false),
            Event::Empty(e) => (Some(e), true),
            _ => (None, false),
        };
        if let Some(e) = start {
            if !empty {
                depth += 1;
            }
            let name = e.name();
            let name = name.as_ref();
            if array.is_some() {
                continue; // InformationKey and such inside a DataArray
            }
            match name {
                b"VTKFile" => framing = Some(file_header(err, e, line)?),
                b"Piece" => {
                    let a = attributes(err, e, line)?;
                    piece = Some(PieceDesc {
                        n_points: number(err, &place, &a, "NumberOfPoints")?,
                        n_cells: number(err, &place, &a, "NumberOfCells")?,
                        line,
                        ..PieceDesc::default()
                    });
                }
                b"PointData" => section = Section::PointData,
                b"CellData" => section = Section::CellData,
                b"Points" => section = Section::Points,
                b"Cells" => section = Section::Cells,
                b"FieldData" => section = Section::Other,
                b"DataArray" if piece.is_some() && section != Section::Other => {
                    let d = data_array(err, e, line)?;
                    formats.insert(d.format);
                    if d.format == Format::Appended {
                        offsets.insert(d.offset);
                    }
                    if empty {
                        file_array(&mut piece, section, d, &mut skipped);
                    } else {
                        array = Some((d, depth));
                    }
                }
                _ => {}
            }
            if empty && name == b"Piece" {
                pieces.extend(piece.take());
            }
            continue;
        }
        match event {
            Event::Text(t) => {
                if let Some((d, at)) = &mut array {
                    if depth == *at {
                        d.text.extend_from_slice(&t);
                    }
                }
            }
            Event::CData(t) => {
                if let Some((d, at)) = &mut array {
                    if depth == *at {
                        d.text.extend_from_slice(&t);
                    }
                }
            }
            Event::End(e) => {
                if let Some((_, at)) = &array {
                    if depth == *at && e.name().as_ref() == b"DataArray" {
                        if let Some((d, _)) = array.take() {
                            file_array(&mut piece, section, d, &mut skipped);
                        }
                    }
                } else {
                    match e.name().as_ref() {
                        b"Piece" => pieces.extend(piece.take()),
                        b"PointData" | b"CellData" | b"Points" | b"Cells" | b"FieldData" => {
                            section = Section::None
                        }
                        _ => {}
                    }
                }
                depth = depth.saturating_sub(1);
            }
            Event::Eof => break,
            _ => {}
        }
    }
    let Some(framing) = framing else {
        return Err(err.at(
            "line 1",
            "not a VTK XML file: no <VTKFile type=\"UnstructuredGrid\"> element",
        ));
    };
    if array.is_some() || (piece.is_some() && cut.is_none()) {
        return Err(err.at(
            format!("line {}", lines.at(xml.len())),
            "malformed XML: the file ends inside an element (truncated?)",
        ));
    }
    pieces.extend(piece.take());
    if pieces.is_empty() {
        return Err(err.at("UnstructuredGrid", "the file has no <Piece>"));
    }
    let appended = match cut {
        Some(at) => Some(appended(err, bytes, at, offsets, &mut lines)?),
        None => None,
    };
    Ok(Doc {
        framing,
        pieces,
        appended,
        formats,
        skipped,
    })
}

fn file_header(err: ErrAt<'_>, e: &BytesStart<'_>, line: usize) -> Result<Framing, LoadError> {
    let place = "VTKFile element";
    let a = attributes(err, e, line)?;
    match get(&a, "type") {
        Some("UnstructuredGrid") => {}
        Some("PUnstructuredGrid") => {
            return Err(err.at(
                place,
                "this is a parallel file (PUnstructuredGrid): name it .pvtu",
            ))
        }
        other => {
            return Err(err.at(
                place,
                format!(
                    "type=\"{}\": tetcast reads VTK XML UnstructuredGrid files",
                    other.unwrap_or("")
                ),
            ))
        }
    }
    let big_endian = match get(&a, "byte_order").unwrap_or("LittleEndian") {
        "LittleEndian" => false,
        "BigEndian" => true,
        o => return Err(err.at(place, format!("unknown byte_order=\"{o}\""))),
    };
    let header64 = match get(&a, "header_type").unwrap_or("UInt32") {
        "UInt32" => false,
        "UInt64" => true,
        o => return Err(err.at(place, format!("unknown header_type=\"{o}\""))),
    };
    let name = get(&a, "compressor").unwrap_or("");
    let compressor = Compressor::from_xml(name).ok_or_else(|| {
        err.at(
            place,
            format!(
                "compressor \"{name}\" is not supported (tetcast reads zlib, LZ4 and LZMA): \
                 re-save the file uncompressed or with zlib (ParaView: Save Data, \
                 Compressor Type ZLib)"
            ),
        )
    })?;
    Ok(Framing {
        header64,
        big_endian,
        compressor,
    })
}

fn data_array(err: ErrAt<'_>, e: &BytesStart<'_>, line: usize) -> Result<ArrayDesc, LoadError> {
    let a = attributes(err, e, line)?;
    let name = get(&a, "Name").unwrap_or("").to_string();
    let place = format!("DataArray \"{name}\", line {line}");
    let ty_name = get(&a, "type").unwrap_or("");
    let ty = match scalar_type_from_xml(ty_name) {
        Some(t) => Some(t),
        None if ty_name == "String" => None,
        None => return Err(err.at(place, format!("unknown data type \"{ty_name}\""))),
    };
    let format = match get(&a, "format").unwrap_or("ascii") {
        "ascii" => Format::Ascii,
        "binary" => Format::Binary,
        "appended" => Format::Appended,
        o => return Err(err.at(place, format!("unknown format=\"{o}\""))),
    };
    if format == Format::Appended && get(&a, "offset").is_none() {
        return Err(err.at(place, "an appended array needs an offset=\"...\""));
    }
    Ok(ArrayDesc {
        ty,
        comps: number(err, &place, &a, "NumberOfComponents")?.max(1),
        format,
        offset: number(err, &place, &a, "offset")?,
        text: Vec::new(),
        line,
        name,
    })
}

fn file_array(
    piece: &mut Option<PieceDesc>,
    section: Section,
    d: ArrayDesc,
    skipped: &mut Vec<String>,
) {
    let Some(p) = piece else { return };
    if d.ty.is_none() {
        skipped.push(d.name);
        return;
    }
    match section {
        Section::PointData => p.point_data.push(d),
        Section::CellData => p.cell_data.push(d),
        Section::Points => p.points = Some(d),
        Section::Cells => p.cells.push(d),
        Section::None | Section::Other => {}
    }
}

/// Locates the data of `<AppendedData encoding="...">` starting at byte `at`.
fn appended<'a>(
    err: ErrAt<'_>,
    bytes: &'a [u8],
    at: usize,
    offsets: BTreeSet<u64>,
    lines: &mut Lines<'_>,
) -> Result<Appended<'a>, LoadError> {
    let line = lines.at(at);
    let place = format!("AppendedData, line {line}");
    let Some(gt) = bytes[at..].iter().position(|&b| b == b'>') else {
        return Err(err.at(place, "the <AppendedData> tag is not closed"));
    };
    let tag = &bytes[at..at + gt + 1];
    let mut r = quick_xml::Reader::from_reader(tag);
    let encoding = match r.read_event() {
        Ok(Event::Start(e)) | Ok(Event::Empty(e)) => {
            let a = attributes(err, &e, line)?;
            get(&a, "encoding").unwrap_or("").to_string()
        }
        Ok(_) | Err(_) => return Err(err.at(place, "malformed <AppendedData> tag")),
    };
    let raw = match encoding.as_str() {
        "raw" => true,
        "base64" => false,
        o => {
            return Err(err.at(
                place,
                format!("unknown encoding=\"{o}\" (expected raw or base64)"),
            ))
        }
    };
    let mut start = at + gt + 1;
    while bytes.get(start).is_some_and(u8::is_ascii_whitespace) {
        start += 1;
    }
    if bytes.get(start) != Some(&b'_') {
        return Err(err.at(
            place,
            format!("expected '_' before the data (byte {start})"),
        ));
    }
    start += 1;
    let mut data = &bytes[start..];
    if !raw {
        // Base64 holds no '<': the data ends at </AppendedData>.
        let end = data.iter().position(|&b| b == b'<').unwrap_or(data.len());
        data = data[..end].trim_ascii_end();
    }
    Ok(Appended {
        raw,
        data,
        start,
        offsets,
    })
}

/// Decodes one array holding `expected` values (any of them, for offsets that may or may
/// not have a leading 0).
fn decode(
    err: ErrAt<'_>,
    doc: &Doc<'_>,
    d: &ArrayDesc,
    expected: &[u64],
    label: &str,
) -> Result<IOBuffer, LoadError> {
    let place = format!("{label}DataArray \"{}\", line {}", d.name, d.line);
    let ty = d.ty.unwrap_or(ScalarType::F64);
    let size = ty.size() as u64;
    let want = || {
        let v: Vec<String> = expected.iter().map(u64::to_string).collect();
        v.join(" or ")
    };
    let expected_bytes: Vec<u64> = expected
        .iter()
        .map(|&n| n.checked_mul(size))
        .collect::<Option<_>>()
        .ok_or_else(|| {
            err.at(
                &place,
                format!(
                    "{} values of {size} bytes overflow 64 bits: a count is wrong",
                    want()
                ),
            )
        })?;
    let block_err = |e: BlockError, base: Option<usize>| {
        let at = match (e.at, base) {
            (Some(at), Some(base)) => format!(" (byte {})", (base as u64).saturating_add(at)),
            _ => String::new(),
        };
        err.at(&place, format!("{}{at}", e.problem))
    };
    let decode_framed = |bytes: &[u8], base: Option<usize>| -> Result<IOBuffer, LoadError> {
        let mut first = None;
        for &n in &expected_bytes {
            match doc.framing.decode_block(bytes, n) {
                Ok(b) => return to_buffer(err, &place, &b, ty, doc.framing.big_endian),
                Err(e) => {
                    first.get_or_insert(e);
                }
            }
        }
        Err(block_err(
            first.unwrap_or(BlockError {
                at: None,
                problem: "nothing expected".into(),
            }),
            base,
        ))
    };
    match d.format {
        Format::Ascii => parse_ascii(err, &place, &d.text, ty, expected),
        Format::Binary => {
            let bytes = decode_base64(d.text.trim_ascii()).map_err(|e| block_err(e, None))?;
            decode_framed(&bytes, None)
        }
        Format::Appended => {
            let Some(app) = &doc.appended else {
                return Err(err.at(
                    &place,
                    "refers to appended data, but the file has no <AppendedData>",
                ));
            };
            let len = app.data.len() as u64;
            if d.offset > len {
                return Err(err.at(
                    &place,
                    format!(
                        "offset {} is beyond the {len} bytes of appended data: the file is \
                         truncated or the offset is wrong",
                        d.offset
                    ),
                ));
            }
            let from = d.offset as usize;
            if app.raw {
                decode_framed(&app.data[from..], Some(app.start + from))
            } else {
                let to = app
                    .offsets
                    .range(d.offset + 1..)
                    .next()
                    .map_or(len, |&o| o.min(len)) as usize;
                let bytes = decode_base64(&app.data[from..to]).map_err(|e| block_err(e, None))?;
                decode_framed(&bytes, None)
            }
        }
    }
}

fn to_buffer(
    err: ErrAt<'_>,
    place: &str,
    bytes: &[u8],
    ty: ScalarType,
    big_endian: bool,
) -> Result<IOBuffer, LoadError> {
    let bo = if big_endian {
        ByteOrder::BigEndian
    } else {
        ByteOrder::LittleEndian
    };
    IOBuffer::from_bytes(bytes, ty, bo).map_err(|e| err.at(place, format!("vtkio: {e}")))
}

fn parse_ascii(
    err: ErrAt<'_>,
    place: &str,
    text: &[u8],
    ty: ScalarType,
    expected: &[u64],
) -> Result<IOBuffer, LoadError> {
    let text = std::str::from_utf8(text)
        .map_err(|_| err.at(place, "ascii data is not text (not UTF-8)"))?;
    let most = expected.iter().copied().max().unwrap_or(0);
    let cap = (most as usize).min(text.len() / 2 + 1);
    fn collect<T: std::str::FromStr>(
        err: ErrAt<'_>,
        place: &str,
        text: &str,
        cap: usize,
    ) -> Result<Vec<T>, LoadError> {
        let mut out = Vec::with_capacity(cap);
        for (i, tok) in text.split_ascii_whitespace().enumerate() {
            out.push(tok.parse().map_err(|_| {
                err.at(
                    place,
                    format!("value {i}: \"{tok}\" is not a number of this type"),
                )
            })?);
        }
        Ok(out)
    }
    let buf = match ty {
        ScalarType::F32 | ScalarType::F64 => IOBuffer::F64(collect(err, place, text, cap)?),
        ScalarType::I8 | ScalarType::I16 | ScalarType::I32 | ScalarType::I64 => {
            IOBuffer::I64(collect(err, place, text, cap)?)
        }
        _ => IOBuffer::U64(collect(err, place, text, cap)?),
    };
    let n = buf.len() as u64;
    if !expected.contains(&n) {
        let v: Vec<String> = expected.iter().map(u64::to_string).collect();
        return Err(err.at(
            place,
            format!("has {n} values, expected {}", v.join(" or ")),
        ));
    }
    Ok(buf)
}

fn decode_piece(
    err: ErrAt<'_>,
    doc: &Doc<'_>,
    p: &PieceDesc,
    label: &str,
) -> Result<RawMesh, LoadError> {
    let too_many = |what: &str, n: u64| {
        err.at(
            format!("{label}Piece, line {}", p.line),
            format!("{what}=\"{n}\" is too large"),
        )
    };
    let n_points =
        usize::try_from(p.n_points).map_err(|_| too_many("NumberOfPoints", p.n_points))?;
    let n_cells = usize::try_from(p.n_cells).map_err(|_| too_many("NumberOfCells", p.n_cells))?;
    let n3 = p
        .n_points
        .checked_mul(3)
        .ok_or_else(|| too_many("NumberOfPoints", p.n_points))?;
    let mut raw = RawMesh::default();
    match &p.points {
        Some(d) => {
            let buf = decode(err, doc, d, &[n3], label)?;
            raw.points = points_from_buffer(err, "Points", buf, n_points)?;
        }
        None if n_points > 0 => {
            return Err(err.at(
                format!("{label}Piece, line {}", p.line),
                "has no <Points> array",
            ))
        }
        None => {}
    }
    let cell_array = |name: &str| {
        p.cells
            .iter()
            .find(|d| d.name == name)
            .ok_or_else(|| err.at(format!("{label}Cells"), format!("no DataArray \"{name}\"")))
    };
    if n_cells > 0 {
        let d = cell_array("offsets")?;
        let place = format!("{label}DataArray \"offsets\"");
        // With or without a leading 0.
        let counts: Vec<u64> = [Some(p.n_cells), p.n_cells.checked_add(1)]
            .into_iter()
            .flatten()
            .collect();
        let offsets = buffer_to_indices(err, &place, decode(err, doc, d, &counts, label)?)?;
        let d = cell_array("types")?;
        let place = format!("{label}DataArray \"types\"");
        let types = buffer_to_indices(err, &place, decode(err, doc, d, &[p.n_cells], label)?)?;
        let types = cell_types_from_indices(err, &place, types)?;
        let d = cell_array("connectivity")?;
        let n_conn = offsets.last().copied().unwrap_or(0);
        let place = format!("{label}DataArray \"connectivity\"");
        let conn = buffer_to_indices(err, &place, decode(err, doc, d, &[n_conn], label)?)?;
        raw.cells = cells_from_offsets(
            err,
            &format!("{label}DataArray \"offsets\""),
            types,
            &offsets,
            conn,
        )?;
    }
    for (arrays, n, out) in [
        (&p.point_data, p.n_points, &mut raw.point_arrays),
        (&p.cell_data, p.n_cells, &mut raw.cell_arrays),
    ] {
        for d in arrays {
            let count = n
                .checked_mul(d.comps)
                .ok_or_else(|| too_many("NumberOfComponents", d.comps))?;
            let buf = decode(err, doc, d, &[count], label)?;
            let values = buffer_to_f64(buf, count as usize);
            out.push(RawArray::new(d.name.clone(), d.comps as usize, values));
        }
    }
    Ok(raw)
}
