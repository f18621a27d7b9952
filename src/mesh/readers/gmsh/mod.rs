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
//!   translated to VTK's (see `element_types`); lower-dimensional ones are kept so that
//!   `build` skips and counts them.
//! - `$NodeData` → point arrays; nodes without a value get 0 (and a note).
//! - `$ElementData` → cell arrays; cells without a value get NaN (and a note when volume
//!   cells lack one): `build` averages cell arrays to points, so NaN marks the points next
//!   to such cells instead of pretending a value.
//! - `$ElementNodeData` → point arrays, each node getting the mean of the values its
//!   elements give it (nodes without any: 0).
//! - A field given at several time steps: the last step is used, with a note; sections of
//!   one step from several partitions are merged.
//!
//! This module reads the header and the mesh sections and assembles the [`RawMesh`];
//! `cursor` holds the byte cursor and token parsers, `element_types` the Gmsh → VTK type
//! table, `data_sections` the parsing and grouping of the data sections.

mod cursor;
mod data_sections;
mod element_types;

use crate::mesh::error::{check_count_fits, ErrAt};
use crate::mesh::{LoadError, RawArray, RawCells, RawMesh};
use cursor::{parse_f64, parse_u64, show, Binary, Cursor};
use data_sections::{group_fields, read_data, DataKind, DataSection, TagMap};
use element_types::{gmsh_type, is_volume};
use std::path::Path;

/// Reads a Gmsh MSH 4.1 file.
pub fn read(path: &Path, bytes: &[u8]) -> Result<RawMesh, LoadError> {
    let err = ErrAt(path);
    let mut c = Cursor::new(bytes, err, "$MeshFormat section");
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

// --------------------------------------------------------------------------------------
// Assembly: tags to indices, Gmsh to VTK cells, data to arrays.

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

fn note_missing_nodes(notes: &mut Vec<String>, name: &str, section: &str, have: &[bool]) {
    let missing = have.iter().filter(|&&h| !h).count();
    if missing > 0 {
        notes.push(format!(
            "{section} \"{name}\": {missing} of {} nodes have no value, set to 0",
            have.len()
        ));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::raw::vtk_cell;

    pub(super) fn read_str(s: &str) -> Result<RawMesh, LoadError> {
        read(Path::new("t.msh"), s.as_bytes())
    }

    const HEAD: &str = "$MeshFormat\n4.1 0 8\n$EndMeshFormat\n";

    /// One tet, tags 10..13, plus a point element.
    pub(super) fn one_tet(extra: &str) -> String {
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
