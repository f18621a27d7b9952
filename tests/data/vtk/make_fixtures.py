#!/usr/bin/env python3
"""Writes the VTK reader fixtures of tests/read_vtk.rs: one small mixed mesh in every
VTK variant tetcast reads, so that every file must give the same tet mesh.

Run: /path/to/python make_fixtures.py   (writes next to this script; CI never runs it,
the files are committed). Tools, measured when the fixtures were made:
  VTK 9.7.2 (pip `vtk`), meshio 5.3.5, numpy 2.4.

The mesh (23 points, 11 cells -> 18 tets): the unit cube [0,1]^3 as 6 Kuhn tets, a
triangle on its x = 0 face (lower-dimensional: skipped), a hexahedron [1,2]x[0,1]^2, a
pyramid on the hexahedron's top face, a wedge and a quadratic tet (tet10, whose midside
nodes are bent off the edges: they become unused points) in [2,3]x[0,1]^2.
Fields: point "temperature" = x + 2y + 3z (Float64), point vector "velocity" =
(y, -x, z/2) (Float32), cell "material" (Int32).

Who wrote what:
  legacy_2.0_ascii.vtk, legacy_3.0_ascii_crlf.vtk   this script, by hand (2.0: VTK 2.0
      layout; 3.0: CRLF line ends, CELL_DATA before POINT_DATA, NORMALS, a LOOKUP_TABLE
      section, FIELD arrays, a dataset-level FIELD block, METADATA, an empty title)
  legacy_4.2_ascii.vtk, legacy_4.2_binary.vtk        vtkUnstructuredGridWriter, FileVersion 42
  legacy_5.1_vtk_binary.vtk                          vtkUnstructuredGridWriter, FileVersion 51
  legacy_5.1_ascii.vtk, legacy_5.1_binary.vtk        meshio 5.3.5 (vtktypeint64 type names)
  vtu_ascii.vtu, vtu_binary.vtu, vtu_binary_zlib.vtu,
  vtu_appended_base64.vtu, vtu_appended_raw.vtu, vtu_raw_zlib.vtu, vtu_raw_lz4.vtu,
  vtu_raw_lzma.vtu, vtu_uint64_zlib.vtu, vtu_raw_zlib_blocks.vtu
                                                     vtkXMLUnstructuredGridWriter
      (vtu_raw_zlib_blocks: 96-byte blocks, so arrays span several compressed blocks)
  vtu_meshio.vtu                                     meshio 5.3.5 (base64 inline, zlib)
  vtu_be_raw_uint64_zlib.vtu, vtu_be_base64.vtu, vtu_two_pieces.vtu
                                                     this script, by hand (VTK writes only
      native byte order; two_pieces: the mesh as two Pieces of one file)
  mesh.pvtu + mesh/mesh_0.vtu, mesh/mesh_1.vtu       .pvtu by hand; pieces by
      vtkXMLUnstructuredGridWriter (piece 0 appended raw zlib, piece 1 inline base64).
      Piece 0 holds the cube's tets and the triangle plus the hexahedron as a ghost cell;
      piece 1 one cube tet as a ghost plus the rest. vtkGhostType marks the ghosts
      (cells: 1 = duplicate cell; points: 1 = duplicate point). Merged, the pieces share
      the 4 points of the plane x = 1.
"""

import base64
import os
import struct
import zlib

import meshio
import numpy as np
import vtk
from vtk.util import numpy_support as ns

HERE = os.path.dirname(os.path.abspath(__file__))

# ---------------------------------------------------------------- the mesh


def make_mesh():
    pts = []
    for x in (0, 1):
        for y in (0, 1):
            for z in (0, 1):
                pts.append((x, y, z))  # index x*4 + y*2 + z
    pts += [(2, 0, 0), (2, 1, 0), (2, 0, 1), (2, 1, 1)]  # 8..11
    pts += [(1.5, 0.5, 1.3)]  # 12 pyramid apex
    pts += [(3, 0, 0), (3, 0, 1)]  # 13, 14
    pts += [(3, 1, 0), (3, 1, 1)]  # 15, 16
    tet10 = [13, 15, 9, 16]
    for a, b in [(0, 1), (1, 2), (0, 2), (0, 3), (1, 3), (2, 3)]:
        pa, pb = np.array(pts[tet10[a]]), np.array(pts[tet10[b]])
        pts.append(tuple(0.5 * (pa + pb) + np.array([0.05, 0.05, 0.05])))  # 17..22
    points = np.array(pts, dtype=np.float64)

    def v(x, y, z):
        return x * 4 + y * 2 + z

    cells = []
    e = [(1, 0, 0), (0, 1, 0), (0, 0, 1)]
    for a, b in [(0, 1), (0, 2), (1, 0), (1, 2), (2, 0), (2, 1)]:
        p1 = e[a]
        p2 = tuple(e[a][i] + e[b][i] for i in range(3))
        cells.append((10, [v(0, 0, 0), v(*p1), v(*p2), v(1, 1, 1)]))
    cells.append((5, [v(0, 0, 0), v(0, 1, 0), v(0, 0, 1)]))
    cells.append((12, [4, 8, 9, 6, 5, 10, 11, 7]))
    cells.append((14, [5, 10, 11, 7, 12]))
    cells.append((13, [8, 13, 9, 10, 14, 11]))
    cells.append((24, tet10 + list(range(17, 23))))
    material = np.array([1, 1, 1, 1, 1, 1, 7, 2, 3, 4, 5], dtype=np.int32)
    x, y, z = points[:, 0], points[:, 1], points[:, 2]
    temperature = x + 2 * y + 3 * z
    velocity = np.stack([y, -x, 0.5 * z], axis=1).astype(np.float32)
    return points, cells, temperature, velocity, material


POINTS, CELLS, TEMPERATURE, VELOCITY, MATERIAL = make_mesh()


def path(name):
    return os.path.join(HERE, name)


# ---------------------------------------------------------------- VTK objects


def vtk_grid(points, cells, point_arrays, cell_arrays, points_f32=True):
    g = vtk.vtkUnstructuredGrid()
    p = vtk.vtkPoints()
    p.SetData(ns.numpy_to_vtk(points.astype(np.float32 if points_f32 else np.float64), deep=1))
    g.SetPoints(p)
    for t, nodes in cells:
        ids = vtk.vtkIdList()
        for n in nodes:
            ids.InsertNextId(int(n))
        g.InsertNextCell(t, ids)
    for i, (name, arr) in enumerate(point_arrays):
        a = ns.numpy_to_vtk(arr, deep=1)
        a.SetName(name)
        g.GetPointData().AddArray(a)
    for name, arr in cell_arrays:
        a = ns.numpy_to_vtk(arr, deep=1)
        a.SetName(name)
        g.GetCellData().AddArray(a)
    return g


def full_grid():
    g = vtk_grid(
        POINTS,
        CELLS,
        [("temperature", TEMPERATURE), ("velocity", VELOCITY)],
        [("material", MATERIAL)],
    )
    g.GetPointData().SetActiveScalars("temperature")
    g.GetPointData().SetActiveVectors("velocity")
    g.GetCellData().SetActiveScalars("material")
    return g


def write_legacy_vtk(name, binary, version):
    w = vtk.vtkUnstructuredGridWriter()
    w.SetFileName(path(name))
    w.SetInputData(full_grid())
    w.SetFileVersion(version)
    if binary:
        w.SetFileTypeToBinary()
    else:
        w.SetFileTypeToASCII()
    assert w.Write() == 1


def write_xml(name, grid, mode, compressor=None, encode=True, header64=False, block=None):
    w = vtk.vtkXMLUnstructuredGridWriter()
    w.SetFileName(path(name))
    w.SetInputData(grid)
    {"ascii": w.SetDataModeToAscii, "binary": w.SetDataModeToBinary,
     "appended": w.SetDataModeToAppended}[mode]()
    {None: w.SetCompressorTypeToNone, "zlib": w.SetCompressorTypeToZLib,
     "lz4": w.SetCompressorTypeToLZ4, "lzma": w.SetCompressorTypeToLZMA}[compressor]()
    w.SetEncodeAppendedData(1 if encode else 0)
    if header64:
        w.SetHeaderTypeToUInt64()
    if block:
        w.SetBlockSize(block)
    assert w.Write() == 1


# ---------------------------------------------------------------- hand-written legacy


def fmt(v):
    return repr(float(v)) if isinstance(v, (float, np.floating)) else str(v)


def lines_of(values, per_line):
    vals = [fmt(v) for v in values]
    return [" ".join(vals[i:i + per_line]) for i in range(0, len(vals), per_line)]


def legacy_2_0():
    out = ["# vtk DataFile Version 2.0", "tetcast fixture, VTK 2.0 layout", "ASCII",
           "DATASET UNSTRUCTURED_GRID", f"POINTS {len(POINTS)} float"]
    out += lines_of(POINTS.astype(np.float32).reshape(-1), 9)
    size = sum(len(n) + 1 for _, n in CELLS)
    out.append(f"CELLS {len(CELLS)} {size}")
    out += [" ".join(str(x) for x in [len(n)] + n) for _, n in CELLS]
    out.append(f"CELL_TYPES {len(CELLS)}")
    out += [str(t) for t, _ in CELLS]
    out.append(f"POINT_DATA {len(POINTS)}")
    out += ["SCALARS temperature double 1", "LOOKUP_TABLE default"]
    out += lines_of(TEMPERATURE, 6)
    out.append("VECTORS velocity float")
    out += lines_of(VELOCITY.reshape(-1), 9)
    out.append(f"CELL_DATA {len(CELLS)}")
    out += ["SCALARS material int", "LOOKUP_TABLE default"]
    out += lines_of(MATERIAL, 20)
    with open(path("legacy_2.0_ascii.vtk"), "w", newline="\n") as f:
        f.write("\n".join(out) + "\n")


def legacy_3_0_crlf():
    # Empty title, CRLF, dataset-level FIELD, METADATA after POINTS, CELL_DATA first,
    # SCALARS with its own lookup table and the table itself, NORMALS, FIELD arrays.
    out = ["# vtk DataFile Version 3.0", "", "ASCII", "", "DATASET UNSTRUCTURED_GRID",
           "FIELD FieldData 1", "TIME 1 1 double", "0.5",
           f"POINTS {len(POINTS)} double"]
    out += lines_of(POINTS.reshape(-1), 3)
    out += ["METADATA", "INFORMATION 0", ""]
    size = sum(len(n) + 1 for _, n in CELLS)
    out.append(f"CELLS {len(CELLS)} {size}")
    out += [" ".join(str(x) for x in [len(n)] + n) for _, n in CELLS]
    out.append(f"CELL_TYPES {len(CELLS)}")
    out.append(" ".join(str(t) for t, _ in CELLS))
    out.append(f"CELL_DATA {len(CELLS)}")
    out.append("FIELD FieldData 1")
    out.append(f"material 1 {len(CELLS)} int")
    out += lines_of(MATERIAL, 4)
    out.append(f"POINT_DATA {len(POINTS)}")
    out += ["SCALARS temperature float 1", "LOOKUP_TABLE my_table"]
    out += lines_of(TEMPERATURE.astype(np.float32), 5)
    out += ["LOOKUP_TABLE my_table 2", "0 0 0 1", "1 1 1 1"]
    n = np.tile(np.array([0.0, 0.0, 1.0]), (len(POINTS), 1))
    out.append("NORMALS normals float")
    out += lines_of(n.reshape(-1), 3)
    out.append("FIELD FieldData 1")
    out.append(f"velocity 3 {len(POINTS)} float")
    out += lines_of(VELOCITY.reshape(-1), 3)
    with open(path("legacy_3.0_ascii_crlf.vtk"), "w", newline="\r\n") as f:
        f.write("\n".join(out) + "\n")


# ---------------------------------------------------------------- hand-written XML


VTK_TYPES = {np.dtype("float32"): "Float32", np.dtype("float64"): "Float64",
             np.dtype("int32"): "Int32", np.dtype("int64"): "Int64",
             np.dtype("uint8"): "UInt8"}


def vtu_by_hand(name, pieces, order, header, encoding, compressor, block=64):
    """pieces: list of (points, cells, point_arrays, cell_arrays). encoding: 'raw',
    'base64' (appended) or 'inline' (binary DataArrays)."""
    bo = ">" if order == "BigEndian" else "<"
    hdt = "Q" if header == "UInt64" else "I"
    appended = bytearray()

    def frame(raw):
        if compressor is None:
            return struct.pack(bo + hdt, len(raw)) + raw, None
        blocks = [raw[i:i + block] for i in range(0, len(raw), block)] or [b""]
        comp = [zlib.compress(b) for b in blocks]
        last = len(blocks[-1]) if len(blocks[-1]) != block else 0
        h = struct.pack(bo + hdt * (3 + len(comp)), len(comp), block, last,
                        *[len(c) for c in comp])
        return h, b"".join(comp)

    def data_array(arr, name, comps):
        arr = np.ascontiguousarray(arr)
        t = VTK_TYPES[arr.dtype]
        raw = arr.astype(arr.dtype.newbyteorder(bo)).tobytes()
        h, body = frame(raw)
        attrs = f'type="{t}" Name="{name}" NumberOfComponents="{comps}"'
        if encoding == "inline":
            if body is None:
                text = base64.b64encode(h).decode()  # header and data in one stream
            else:
                text = base64.b64encode(h).decode() + base64.b64encode(body).decode()
            return f'<DataArray {attrs} format="binary">\n{text}\n</DataArray>'
        off = len(appended)
        blob = h + (body or b"")
        appended.extend(blob if encoding == "raw" else base64.b64encode(blob))
        return f'<DataArray {attrs} format="appended" offset="{off}"/>'

    comp_attr = f' compressor="vtkZLibDataCompressor"' if compressor else ""
    xml = [f'<?xml version="1.0"?>',
           f'<VTKFile type="UnstructuredGrid" version="1.0" byte_order="{order}" '
           f'header_type="{header}"{comp_attr}>', "<UnstructuredGrid>"]
    for pts, cells, parrs, carrs in pieces:
        xml.append(f'<Piece NumberOfPoints="{len(pts)}" NumberOfCells="{len(cells)}">')
        xml.append("<PointData>")
        xml += [data_array(a, n, 1 if a.ndim == 1 else a.shape[1]) for n, a in parrs]
        xml.append("</PointData>\n<CellData>")
        xml += [data_array(a, n, 1) for n, a in carrs]
        xml.append("</CellData>\n<Points>")
        xml.append(data_array(pts, "Points", 3))
        xml.append("</Points>\n<Cells>")
        conn = np.array([i for _, n in cells for i in n], dtype=np.int64)
        offs = np.cumsum([len(n) for _, n in cells]).astype(np.int64)
        types = np.array([t for t, _ in cells], dtype=np.uint8)
        xml += [data_array(conn, "connectivity", 1), data_array(offs, "offsets", 1),
                data_array(types, "types", 1)]
        xml.append("</Cells>\n</Piece>")
    xml.append("</UnstructuredGrid>")
    out = "\n".join(xml).encode()
    if encoding != "inline":
        out += f'\n<AppendedData encoding="{encoding}">\n_'.encode() + bytes(appended)
        out += b"\n</AppendedData>"
    out += b"\n</VTKFile>\n"
    with open(path(name), "wb") as f:
        f.write(out)


def whole_piece():
    return (POINTS, CELLS, [("temperature", TEMPERATURE), ("velocity", VELOCITY)],
            [("material", MATERIAL)])


def sub_piece(cell_ids, ghost_cells):
    """The cells `cell_ids` with local point numbers in global order, plus ghost flags."""
    used = sorted({i for c in cell_ids for i in CELLS[c][1]})
    local = {g: l for l, g in enumerate(used)}
    cells = [(CELLS[c][0], [local[i] for i in CELLS[c][1]]) for c in cell_ids]
    owned = {i for c in cell_ids if c not in ghost_cells for i in CELLS[c][1]}
    pghost = np.array([0 if g in owned else 1 for g in used], dtype=np.uint8)
    cghost = np.array([1 if c in ghost_cells else 0 for c in cell_ids], dtype=np.uint8)
    return (POINTS[used], cells, [("temperature", TEMPERATURE[used]),
                                  ("velocity", VELOCITY[used]), ("vtkGhostType", pghost)],
            [("material", MATERIAL[cell_ids]), ("vtkGhostType", cghost)])


def pvtu():
    os.makedirs(path("mesh"), exist_ok=True)
    p0 = sub_piece([0, 1, 2, 3, 4, 5, 6, 7], ghost_cells={7})
    p1 = sub_piece([2, 7, 8, 9, 10], ghost_cells={2})
    for i, (p, mode) in enumerate([(p0, "raw"), (p1, "binary")]):
        pts, cells, parrs, carrs = p
        g = vtk_grid(pts, cells, parrs, carrs)
        if mode == "raw":
            write_xml(f"mesh/mesh_{i}.vtu", g, "appended", "zlib", encode=False)
        else:
            write_xml(f"mesh/mesh_{i}.vtu", g, "binary")
    text = """<?xml version="1.0"?>
<VTKFile type="PUnstructuredGrid" version="1.0" byte_order="LittleEndian" header_type="UInt32">
  <PUnstructuredGrid GhostLevel="1">
    <PPointData>
      <PDataArray type="Float64" Name="temperature"/>
      <PDataArray type="Float32" Name="velocity" NumberOfComponents="3"/>
      <PDataArray type="UInt8" Name="vtkGhostType"/>
    </PPointData>
    <PCellData>
      <PDataArray type="Int32" Name="material"/>
      <PDataArray type="UInt8" Name="vtkGhostType"/>
    </PCellData>
    <PPoints>
      <PDataArray type="Float32" Name="Points" NumberOfComponents="3"/>
    </PPoints>
    <Piece Source="mesh/mesh_0.vtu"/>
    <Piece Source="mesh/mesh_1.vtu"/>
  </PUnstructuredGrid>
</VTKFile>
"""
    with open(path("mesh.pvtu"), "w") as f:
        f.write(text)


def meshio_mesh():
    blocks, data = [], []
    # meshio groups cells into blocks of one type; keep the file's cell order by making
    # a block per run of equal types.
    for t, nodes in CELLS:
        kind = {10: "tetra", 5: "triangle", 12: "hexahedron", 14: "pyramid", 13: "wedge",
                24: "tetra10"}[t]
        if blocks and blocks[-1][0] == kind:
            blocks[-1][1].append(nodes)
        else:
            blocks.append((kind, [nodes]))
    i = 0
    for kind, cs in blocks:
        data.append(MATERIAL[i:i + len(cs)])
        i += len(cs)
    return meshio.Mesh(POINTS, [(k, np.array(c)) for k, c in blocks],
                       point_data={"temperature": TEMPERATURE, "velocity": VELOCITY},
                       cell_data={"material": data})


def main():
    legacy_2_0()
    legacy_3_0_crlf()
    write_legacy_vtk("legacy_4.2_ascii.vtk", False, 42)
    write_legacy_vtk("legacy_4.2_binary.vtk", True, 42)
    write_legacy_vtk("legacy_5.1_vtk_binary.vtk", True, 51)
    m = meshio_mesh()
    meshio.vtk.write(path("legacy_5.1_ascii.vtk"), m, fmt_version="5.1", binary=False)
    meshio.vtk.write(path("legacy_5.1_binary.vtk"), m, fmt_version="5.1", binary=True)
    meshio.vtu.write(path("vtu_meshio.vtu"), m, binary=True, compression="zlib")

    g = full_grid()
    write_xml("vtu_ascii.vtu", g, "ascii")
    write_xml("vtu_binary.vtu", g, "binary")
    write_xml("vtu_binary_zlib.vtu", g, "binary", "zlib")
    write_xml("vtu_appended_base64.vtu", g, "appended")
    write_xml("vtu_appended_raw.vtu", g, "appended", encode=False)
    write_xml("vtu_raw_zlib.vtu", g, "appended", "zlib", encode=False)
    write_xml("vtu_raw_zlib_blocks.vtu", g, "appended", "zlib", encode=False, block=96)
    write_xml("vtu_raw_lz4.vtu", g, "appended", "lz4", encode=False)
    write_xml("vtu_raw_lzma.vtu", g, "appended", "lzma", encode=False)
    write_xml("vtu_uint64_zlib.vtu", g, "appended", "zlib", encode=True, header64=True)

    vtu_by_hand("vtu_be_raw_uint64_zlib.vtu", [whole_piece()], "BigEndian", "UInt64",
                "raw", "zlib")
    vtu_by_hand("vtu_be_base64.vtu", [whole_piece()], "BigEndian", "UInt32", "inline", None)
    vtu_by_hand("vtu_two_pieces.vtu",
                [sub_piece([0, 1, 2, 3, 4, 5, 6], set())[:2] + ([], []),
                 sub_piece([7, 8, 9, 10], set())[:2] + ([], [])],
                "LittleEndian", "UInt32", "base64", None)
    pvtu()


if __name__ == "__main__":
    main()
