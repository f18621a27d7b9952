//! Conversions shared by the VTK readers (legacy and XML): vtkio's model types
//! (`IOBuffer`, `Attribute`, `VertexNumbers`) into the parts of a [`RawMesh`], checking
//! everything a corrupt file could get wrong (lengths, negative indices, offsets).
//!
//! [`RawMesh`]: crate::mesh::RawMesh

use crate::mesh::error::ErrAt;
use crate::mesh::{LoadError, RawArray, RawCells};
use vtkio::model::{Attribute, ElementType, IOBuffer, ScalarType, VertexNumbers};

/// The values of a buffer as f64. `count` is the number of values the file declares:
/// a `Bit` buffer holding fewer bytes than that is packed (8 values a byte, first value in
/// the high bit, as VTK writes binary bit arrays); otherwise it holds one 0/1 a value.
pub(crate) fn buffer_to_f64(buf: IOBuffer, count: usize) -> Vec<f64> {
    fn conv<T: Copy + Into<f64>>(v: Vec<T>) -> Vec<f64> {
        v.into_iter().map(Into::into).collect()
    }
    match buf {
        IOBuffer::Bit(v) if v.len() < count => (0..count)
            .map(|i| f64::from((v[i / 8] >> (7 - i % 8)) & 1))
            .collect(),
        IOBuffer::Bit(v) | IOBuffer::U8(v) => conv(v),
        IOBuffer::I8(v) => conv(v),
        IOBuffer::U16(v) => conv(v),
        IOBuffer::I16(v) => conv(v),
        IOBuffer::U32(v) => conv(v),
        IOBuffer::I32(v) => conv(v),
        // 64-bit integers beyond 2^53 lose precision as f64; data values, not indices.
        IOBuffer::U64(v) => v.into_iter().map(|x| x as f64).collect(),
        IOBuffer::I64(v) => v.into_iter().map(|x| x as f64).collect(),
        IOBuffer::F32(v) => conv(v),
        IOBuffer::F64(v) => v,
    }
}

/// The values of an integer buffer as non-negative indices (connectivity, offsets, cell
/// types). A negative or fractional value is an error naming its position.
pub(crate) fn buffer_to_indices(
    err: ErrAt<'_>,
    place: &str,
    buf: IOBuffer,
) -> Result<Vec<u64>, LoadError> {
    fn signed<T: Copy + Into<i64>>(
        err: ErrAt<'_>,
        place: &str,
        v: Vec<T>,
    ) -> Result<Vec<u64>, LoadError> {
        v.into_iter()
            .enumerate()
            .map(|(i, x)| {
                u64::try_from(x.into())
                    .map_err(|_| err.at(place, format!("value {i} is negative ({})", x.into())))
            })
            .collect()
    }
    fn unsigned<T: Copy + Into<u64>>(v: Vec<T>) -> Vec<u64> {
        v.into_iter().map(Into::into).collect()
    }
    Ok(match buf {
        IOBuffer::Bit(v) | IOBuffer::U8(v) => unsigned(v),
        IOBuffer::U16(v) => unsigned(v),
        IOBuffer::U32(v) => unsigned(v),
        IOBuffer::U64(v) => v,
        IOBuffer::I8(v) => signed(err, place, v)?,
        IOBuffer::I16(v) => signed(err, place, v)?,
        IOBuffer::I32(v) => signed(err, place, v)?,
        IOBuffer::I64(v) => signed(err, place, v)?,
        IOBuffer::F32(_) | IOBuffer::F64(_) => {
            return Err(err.at(place, "is a floating-point array; indices must be integers"))
        }
    })
}

/// Point coordinates from a flat buffer of `3 × n_points` values.
pub(crate) fn points_from_buffer(
    err: ErrAt<'_>,
    place: &str,
    buf: IOBuffer,
    n_points: usize,
) -> Result<Vec<[f64; 3]>, LoadError> {
    let len = buf.len();
    if len != 3 * n_points {
        return Err(err.at(
            place,
            format!(
                "has {len} values, expected 3 × {n_points} points = {}",
                3 * n_points
            ),
        ));
    }
    let flat = buffer_to_f64(buf, len);
    Ok(flat.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect())
}

/// Cell type codes from indices (each must fit a byte, as VTK's do).
pub(crate) fn cell_types_from_indices(
    err: ErrAt<'_>,
    place: &str,
    codes: Vec<u64>,
) -> Result<Vec<u8>, LoadError> {
    codes
        .into_iter()
        .enumerate()
        .map(|(i, c)| {
            u8::try_from(c).map_err(|_| err.at(place, format!("cell {i} has cell type {c}")))
        })
        .collect()
}

/// Cells from offsets and connectivity. `offsets` are cell *ends* as VTK XML writes them
/// (`n_cells` values) or, as legacy 5.x writes them, with a leading 0 (`n_cells + 1`).
/// They must not decrease and must stay within `connectivity`.
pub(crate) fn cells_from_offsets(
    err: ErrAt<'_>,
    place: &str,
    types: Vec<u8>,
    offsets: &[u64],
    connectivity: Vec<u64>,
) -> Result<RawCells, LoadError> {
    let n = types.len();
    let ends = if offsets.len() == n + 1 && offsets.first() == Some(&0) {
        &offsets[1..]
    } else if offsets.len() == n {
        offsets
    } else {
        return Err(err.at(
            place,
            format!(
                "{} offsets for {n} cells (expected {n}, or {} starting with 0)",
                offsets.len(),
                n + 1
            ),
        ));
    };
    let mut out = Vec::with_capacity(n + 1);
    out.push(0usize);
    let mut prev = 0u64;
    for (i, &end) in ends.iter().enumerate() {
        if end < prev || end > connectivity.len() as u64 {
            return Err(err.at(
                place,
                format!(
                    "offset of cell {i} is {end}: offsets must not decrease and must stay \
                     within the {} connectivity entries",
                    connectivity.len()
                ),
            ));
        }
        out.push(end as usize);
        prev = end;
    }
    Ok(RawCells {
        types,
        offsets: out,
        connectivity,
    })
}

/// Cells from the legacy layout `n, v1 .. vn` per cell.
pub(crate) fn cells_from_legacy(
    err: ErrAt<'_>,
    place: &str,
    types: Vec<u8>,
    vertices: &[u32],
) -> Result<RawCells, LoadError> {
    let mut cells = RawCells::default();
    cells.offsets.push(0);
    let mut pos = 0usize;
    for (i, &t) in types.iter().enumerate() {
        let Some(&k) = vertices.get(pos) else {
            return Err(err.at(
                place,
                format!("the list ends at cell {i} of {}", types.len()),
            ));
        };
        let nodes = vertices.get(pos + 1..pos + 1 + k as usize).ok_or_else(|| {
            err.at(
                place,
                format!("cell {i} declares {k} points but the list ends first"),
            )
        })?;
        cells.types.push(t);
        cells
            .connectivity
            .extend(nodes.iter().map(|&v| u64::from(v)));
        cells.offsets.push(cells.connectivity.len());
        pos += 1 + k as usize;
    }
    if pos != vertices.len() {
        return Err(err.at(
            place,
            format!(
                "declares {} values but its {} cells use {pos}",
                vertices.len(),
                types.len()
            ),
        ));
    }
    Ok(cells)
}

/// Cells from vtkio's vertex numbers, either layout; `types` are the cell type codes.
pub(crate) fn cells_from_vertex_numbers(
    err: ErrAt<'_>,
    place: &str,
    types: Vec<u8>,
    vn: VertexNumbers,
) -> Result<RawCells, LoadError> {
    match vn {
        VertexNumbers::Legacy { vertices, .. } => cells_from_legacy(err, place, types, &vertices),
        VertexNumbers::XML {
            connectivity,
            offsets,
        } => cells_from_offsets(err, place, types, &offsets, connectivity),
    }
}

/// Point or cell arrays from vtkio attributes, for `n` points or cells. Lookup tables are
/// not per-element data and are left out; so are FIELD arrays whose tuple count is not
/// `n` (a note says so). `what` is "point" or "cell".
pub(crate) fn arrays_from_attributes(
    attrs: Vec<Attribute>,
    n: usize,
    what: &str,
    notes: &mut Vec<String>,
) -> Vec<RawArray> {
    let mut out = Vec::new();
    for a in attrs {
        match a {
            Attribute::DataArray(d) => {
                let comps = match d.elem {
                    ElementType::LookupTable => continue,
                    ElementType::Scalars { num_comp, .. } => num_comp as usize,
                    ElementType::ColorScalars(c) | ElementType::TCoords(c) => c as usize,
                    ElementType::Vectors | ElementType::Normals => 3,
                    ElementType::Tensors => 9,
                    ElementType::Generic(c) => c as usize,
                };
                let values = buffer_to_f64(d.data, n * comps);
                out.push(RawArray::new(d.name, comps, values));
            }
            Attribute::Field { data_array, .. } => {
                for f in data_array {
                    let comps = (f.elem as usize).max(1);
                    let len = f.data.len();
                    let tuples = match &f.data {
                        // Packed binary bits: ceil(n × comps / 8) bytes.
                        IOBuffer::Bit(v) if v.len() < n * comps => {
                            if v.len() == (n * comps).div_ceil(8) {
                                n
                            } else {
                                v.len() * 8 / comps
                            }
                        }
                        _ => len / comps,
                    };
                    if tuples != n && !(f.data.is_empty() && n == 0) {
                        notes.push(format!(
                            "FIELD array \"{}\" has {tuples} tuples, not one per {what} ({n}): \
                             ignored",
                            f.name
                        ));
                        continue;
                    }
                    let values = buffer_to_f64(f.data, n * comps);
                    out.push(RawArray::new(f.name, comps, values));
                }
            }
        }
    }
    out
}

/// VTK XML type names (`type="Float32"`); `None` for a name that is not a numeric type.
pub(crate) fn scalar_type_from_xml(name: &str) -> Option<ScalarType> {
    Some(match name {
        "Int8" | "Char" => ScalarType::I8,
        "UInt8" | "UChar" => ScalarType::U8,
        "Int16" | "Short" => ScalarType::I16,
        "UInt16" | "UShort" => ScalarType::U16,
        "Int32" | "Int" => ScalarType::I32,
        "UInt32" | "UInt" => ScalarType::U32,
        "Int64" | "Long" | "IdType" => ScalarType::I64,
        "UInt64" | "ULong" => ScalarType::U64,
        "Float32" | "Float" => ScalarType::F32,
        "Float64" | "Double" => ScalarType::F64,
        _ => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    #[test]
    fn offsets_with_and_without_leading_zero_agree() {
        let err = ErrAt(Path::new("t.vtu"));
        let a = cells_from_offsets(err, "c", vec![10, 5], &[4, 7], (0..7).collect()).unwrap();
        let b = cells_from_offsets(err, "c", vec![10, 5], &[0, 4, 7], (0..7).collect()).unwrap();
        assert_eq!(a, b);
        assert_eq!(a.offsets, [0, 4, 7]);
        let e = cells_from_offsets(err, "c", vec![10, 5], &[4, 9], (0..7).collect()).unwrap_err();
        assert!(e.problem.contains("offset of cell 1 is 9"), "{e}");
        let e = cells_from_offsets(err, "c", vec![10], &[4, 2], (0..7).collect()).unwrap_err();
        assert!(e.problem.contains("2 offsets for 1 cells"), "{e}");
    }

    #[test]
    fn legacy_cells_are_checked() {
        let err = ErrAt(Path::new("t.vtk"));
        let c = cells_from_legacy(err, "CELLS", vec![5, 3], &[3, 0, 1, 2, 2, 1, 2]).unwrap();
        assert_eq!(c.cell(1), [1, 2]);
        let e = cells_from_legacy(err, "CELLS", vec![5, 3], &[3, 0, 1, 2, 9, 1]).unwrap_err();
        assert!(e.problem.contains("cell 1 declares 9 points"), "{e}");
        let e = cells_from_legacy(err, "CELLS", vec![3], &[2, 0, 1, 7]).unwrap_err();
        assert!(e.problem.contains("declares 4 values"), "{e}");
    }

    #[test]
    fn packed_bits_unpack_high_bit_first() {
        assert_eq!(
            buffer_to_f64(IOBuffer::Bit(vec![0b1010_0000]), 3),
            [1.0, 0.0, 1.0]
        );
        let err = ErrAt(Path::new("t"));
        assert!(buffer_to_indices(err, "p", IOBuffer::I32(vec![1, -2])).is_err());
    }
}
