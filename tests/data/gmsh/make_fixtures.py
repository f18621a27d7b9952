#!/usr/bin/env python3
"""Writes the Gmsh `.msh` and tetra `.off` fixtures of tests/read_gmsh_off.rs.

Written with gmsh 4.15.2 (Python API), numpy 2.4.6 and meshio 5.3.5 (meshio is not used
for any file here: every .msh is written by gmsh itself). CI never runs this script; the
files it wrote are committed. Run it from anywhere:

    python tests/data/gmsh/make_fixtures.py

What writes what:
- box.msh, box_bin.msh   gmsh: a [0,2]x[0,1]x[0,1] box, Delaunay tets (with the surface
                         triangles, lines and points gmsh saves too), $NodeData "temperature"
                         (scalar, two time steps: the reader must take the last),
                         $NodeData "velocity" (3 components), $ElementData "pressure"
                         (scalar, volume elements only), $ElementNodeData "corner_x" (each
                         tet gives its nodes their x). MSH 4.1 ASCII / binary little-endian.
- box_be.msh             this script: box_bin.msh with every binary number byte-swapped
                         (gmsh only writes native little-endian; the format allows both).
- mixed.msh              gmsh: three unit boxes in a row sharing faces: hexahedra (extruded,
                         recombined), tets with pyramids on the quad face they share with the
                         hexahedra, prisms extruded from the tets' triangulated far face.
- mixed2.msh             gmsh: a coarser mesh of the same three boxes raised to order 2,
                         complete (hex27, prism18, pyramid14, tet10).
- mixed2i.msh            gmsh: the same, incomplete (hex20, prism15, pyramid13, tet10).
- tet10.msh              gmsh: box.msh's mesh raised to order 2 (tet10, tri6, line3).
- sparse.msh             gmsh: a small box mesh whose nodes were re-added with sparse,
                         shuffled tags (and elements with sparse tags), $NodeData "f" on
                         every other node only, $ElementData "g".
- permuted.msh           gmsh: the same mesh with the node tags 1..N in shuffled file order
                         (contiguous tags that must still be mapped, not assumed in order).
- partitioned.msh        gmsh: a unit cube, x faces periodic, split in 2 partitions
                         ($PartitionedEntities, $Periodic, partition entities).
- v22.msh, v40.msh       gmsh: a small box in MSH 2.2 and 4.0 (the reader must refuse them).
- ../off/box.off         this script: box.msh's tets and its last "temperature" step as the
                         point scalar, in the benchmark tetra .off layout (0-based).
"""
import os
import struct

import gmsh
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
OFF_DIR = os.path.join(HERE, "..", "off")


def init():
    gmsh.initialize(["-noenv"], readConfigFiles=False)
    gmsh.option.setNumber("General.Terminal", 0)
    gmsh.option.setNumber("General.NumThreads", 1)
    gmsh.option.setNumber("Mesh.RandomSeed", 1.0)
    gmsh.option.setNumber("Mesh.Algorithm3D", 1)


def write_mesh(path, version=4.1, binary=False):
    gmsh.option.setNumber("Mesh.MshFileVersion", version)
    gmsh.option.setNumber("Mesh.Binary", 1 if binary else 0)
    gmsh.write(path)


def write_view(v, path):
    gmsh.option.setNumber("PostProcessing.SaveMesh", 0)
    gmsh.view.write(v, path, append=True)


def box_model(size=0.6):
    gmsh.model.add("box")
    gmsh.model.occ.addBox(0, 0, 0, 2, 1, 1)
    gmsh.model.occ.synchronize()
    gmsh.option.setNumber("Mesh.MeshSizeMin", size)
    gmsh.option.setNumber("Mesh.MeshSizeMax", size)
    gmsh.model.mesh.generate(3)


def node_coords():
    tags, coords, _ = gmsh.model.mesh.getNodes()
    return tags, coords.reshape(-1, 3)


def temperature(p, step):
    return p[:, 0] + 2.0 * p[:, 1] + 3.0 * p[:, 2] + 10.0 * step


def velocity(p):
    return np.stack([p[:, 1], -p[:, 0], 0.5 + p[:, 2]], axis=1)


def add_box_views(path):
    tags, p = node_coords()
    t = gmsh.view.add("temperature")
    for step in (0, 1):
        gmsh.view.addHomogeneousModelData(
            t, step, "box", "NodeData", tags, temperature(p, step), time=0.5 * step, numComponents=1
        )
    v = gmsh.view.add("velocity")
    gmsh.view.addHomogeneousModelData(
        v, 0, "box", "NodeData", tags, velocity(p).ravel(), numComponents=3
    )
    etypes, etags, enodes = gmsh.model.mesh.getElements(3)
    e = gmsh.view.add("pressure")
    etags = np.concatenate(etags)
    # Element tag as its value: the test can check the mapping exactly.
    gmsh.view.addHomogeneousModelData(
        e, 0, "box", "ElementData", etags, etags.astype(float) * 0.25, numComponents=1
    )
    # ElementNodeData: each tet gives its nodes their x coordinate (averaged: x again).
    coord = {int(tag): q for tag, q in zip(tags, p)}
    xs = np.array([coord[int(n)][0] for n in enodes[0]])
    x = gmsh.view.add("corner_x")
    gmsh.view.addHomogeneousModelData(x, 0, "box", "ElementNodeData", etags, xs, numComponents=1)
    for view in (t, v, e, x):
        write_view(view, path)


def make_box():
    init()
    box_model()
    for name, binary in (("box.msh", False), ("box_bin.msh", True)):
        path = os.path.join(HERE, name)
        write_mesh(path, binary=binary)
        add_box_views(path)
    # The .off twin: the tets and the last temperature step.
    tags, p = node_coords()
    index = {int(t): i for i, t in enumerate(tags)}
    _, _, enodes = gmsh.model.mesh.getElements(3)
    tets = np.array([index[int(n)] for n in enodes[0]]).reshape(-1, 4)
    s = temperature(p, 1)
    os.makedirs(OFF_DIR, exist_ok=True)
    with open(os.path.join(OFF_DIR, "box.off"), "w") as f:
        f.write("# box.msh's mesh as a tetra .off: n_points n_tets, x y z scalar, a b c d\n")
        f.write(f"{len(p)} {len(tets)}\n")
        for q, v in zip(p, s):
            f.write(" ".join(repr(float(x)) for x in (*q, v)) + "\n")
        for t in tets:
            f.write(" ".join(str(i) for i in t) + "\n")
    gmsh.finalize()
    # Second order, on a coarser mesh: tet10 (and tri6 / line3 on the boundary).
    init()
    box_model(size=1.0)
    gmsh.model.mesh.setOrder(2)
    write_mesh(os.path.join(HERE, "tet10.msh"))
    gmsh.finalize()


def mixed_model(points_per_edge, size):
    gmsh.model.add("mixed")
    geo = gmsh.model.geo
    # Unit square at x = 0, structured quads.
    pts = [geo.addPoint(0, y, z) for (y, z) in ((0, 0), (1, 0), (1, 1), (0, 1))]
    lines = [geo.addLine(pts[i], pts[(i + 1) % 4]) for i in range(4)]
    loop = geo.addCurveLoop(lines)
    s0 = geo.addPlaneSurface([loop])
    for l in lines:
        geo.mesh.setTransfiniteCurve(l, points_per_edge)
    geo.mesh.setTransfiniteSurface(s0)
    geo.mesh.setRecombine(2, s0)
    # Hexahedra: extrude the quads by 2 layers, recombined.
    ext = geo.extrude([(2, s0)], 1, 0, 0, numElements=[2], recombine=True)
    s1 = ext[0][1]
    # Tets (with pyramids on s1, whose mesh is quads): a plain extrusion of the geometry.
    ext2 = geo.extrude([(2, s1)], 1, 0, 0)
    s2 = ext2[0][1]
    # Prisms: the triangles of s2 extruded by 2 layers.
    geo.extrude([(2, s2)], 1, 0, 0, numElements=[2], recombine=True)
    geo.synchronize()
    gmsh.option.setNumber("Mesh.MeshSizeMin", size)
    gmsh.option.setNumber("Mesh.MeshSizeMax", size)
    gmsh.model.mesh.generate(3)


def make_mixed():
    init()
    mixed_model(3, 0.7)
    write_mesh(os.path.join(HERE, "mixed.msh"))
    gmsh.finalize()
    # Second order on a coarser mixed mesh, complete and incomplete.
    for name, incomplete in (("mixed2.msh", 0), ("mixed2i.msh", 1)):
        init()
        mixed_model(2, 1.0)
        gmsh.option.setNumber("Mesh.SecondOrderIncomplete", incomplete)
        gmsh.model.mesh.setOrder(2)
        write_mesh(os.path.join(HERE, name))
        gmsh.finalize()


def make_retagged():
    init()
    box_model(size=0.8)
    tags, p = node_coords()
    etypes, etags, enodes = gmsh.model.mesh.getElements(3)
    tets = enodes[0].reshape(-1, 4)
    gmsh.finalize()
    rng = np.random.default_rng(5)
    # sparse.msh: sparse tags; permuted.msh: the tags 1..N, but not in file order.
    for name, new_tags, elem_tags in (
        ("sparse.msh", 1000 + 7 * np.arange(len(tags)), 50 + 3 * np.arange(len(tets))),
        ("permuted.msh", 1 + np.arange(len(tags)), 1 + np.arange(len(tets))),
    ):
        init()
        gmsh.model.add("retagged")
        gmsh.model.addDiscreteEntity(3, 7)
        new_tag = {int(t): int(n) for t, n in zip(rng.permutation(tags), new_tags)}
        order = rng.permutation(len(tags))
        ntags = np.array([new_tag[int(tags[i])] for i in order], dtype=np.uint64)
        gmsh.model.mesh.addNodes(3, 7, ntags, p[order].ravel())
        etags = np.array(elem_tags, dtype=np.uint64)
        conn = np.array([new_tag[int(n)] for n in tets.ravel()], dtype=np.uint64)
        gmsh.model.mesh.addElementsByType(7, 4, etags, conn)
        path = os.path.join(HERE, name)
        gmsh.option.setNumber("Mesh.SaveAll", 1)
        write_mesh(path)
        if name == "sparse.msh":
            # "f" = x + 10 y + 100 z on every other node only (the rest: no value).
            some = ntags[::2]
            coord = {int(t): q for t, q in zip(ntags, p[order])}
            f = np.array([coord[int(t)] @ np.array([1.0, 10.0, 100.0]) for t in some])
            vf = gmsh.view.add("f")
            gmsh.view.addHomogeneousModelData(vf, 0, "retagged", "NodeData", some, f, numComponents=1)
            vg = gmsh.view.add("g")
            gmsh.view.addHomogeneousModelData(
                vg, 0, "retagged", "ElementData", etags, etags.astype(float), numComponents=1
            )
            write_view(vf, path)
            write_view(vg, path)
        gmsh.finalize()


def make_partitioned():
    init()
    gmsh.model.add("partitioned")
    gmsh.model.occ.addBox(0, 0, 0, 1, 1, 1)
    gmsh.model.occ.synchronize()
    # x = 1 face periodic with x = 0 (surfaces 2 and 1 of the OCC box).
    shift = [1, 0, 0, 1, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]
    gmsh.model.mesh.setPeriodic(2, [2], [1], shift)
    gmsh.option.setNumber("Mesh.MeshSizeMin", 0.7)
    gmsh.option.setNumber("Mesh.MeshSizeMax", 0.7)
    gmsh.model.mesh.generate(3)
    gmsh.model.mesh.partition(2)
    write_mesh(os.path.join(HERE, "partitioned.msh"))
    gmsh.finalize()


def make_old_versions():
    init()
    box_model(size=1.0)
    write_mesh(os.path.join(HERE, "v22.msh"), version=2.2)
    write_mesh(os.path.join(HERE, "v40.msh"), version=4.0)
    gmsh.finalize()


class Reader:
    """Walks a little-endian binary MSH 4.1 file and writes it back big-endian."""

    def __init__(self, data):
        self.data = data
        self.pos = 0
        self.out = bytearray()

    def copy_line(self):
        end = self.data.index(b"\n", self.pos) + 1
        line = self.data[self.pos:end]
        self.out += line
        self.pos = end
        return line.decode().strip()

    def swap(self, fmt, n=1):
        size = struct.calcsize("<" + fmt)
        values = struct.unpack_from("<" + fmt * n, self.data, self.pos)
        self.out += struct.pack(">" + fmt * n, *values)
        self.pos += size * n
        return values if n != 1 else values[0]


def make_big_endian():
    src = open(os.path.join(HERE, "box_bin.msh"), "rb").read()
    r = Reader(src)
    init()
    props = {}

    def nodes_of(t):
        if t not in props:
            props[t] = gmsh.model.mesh.getElementProperties(t)[3]
        return props[t]

    while r.pos < len(src):
        head = r.copy_line()
        if not head:
            continue
        name = head[1:]
        if name == "MeshFormat":
            r.copy_line()
            r.swap("i")
            r.copy_line()  # the newline after the int
        elif name == "Entities":
            counts = r.swap("Q", 4)
            for dim, n in enumerate(counts):
                for _ in range(n):
                    r.swap("i")
                    r.swap("d", 3 if dim == 0 else 6)
                    r.swap("i", r.swap("Q"))
                    if dim > 0:
                        r.swap("i", r.swap("Q"))
        elif name == "Nodes":
            blocks = r.swap("Q", 4)[0]
            for _ in range(blocks):
                _, _, param, n = r.swap("i", 3) + (r.swap("Q"),)
                assert param == 0
                if n:
                    r.swap("Q", n)
                    r.swap("d", 3 * n)
        elif name == "Elements":
            blocks = r.swap("Q", 4)[0]
            for _ in range(blocks):
                _, _, etype = r.swap("i", 3)
                n = r.swap("Q")
                r.swap("Q", n * (1 + nodes_of(etype)))
        elif name in ("NodeData", "ElementData", "ElementNodeData"):
            ints = []
            for _ in range(3):
                k = int(r.copy_line())
                tags = [r.copy_line() for _ in range(k)]
                ints.append(tags)
            ncomp, nent = int(ints[2][1]), int(ints[2][2])
            for _ in range(nent):
                r.swap("i")
                per = r.swap("i") if name == "ElementNodeData" else 1
                r.swap("d", per * ncomp)
        else:
            pass  # a text section ($InterpolationScheme, ...)
        # The rest of the section up to its end line is text.
        while not r.copy_line().startswith("$End"):
            pass
    gmsh.finalize()
    open(os.path.join(HERE, "box_be.msh"), "wb").write(bytes(r.out))


if __name__ == "__main__":
    make_box()
    make_mixed()
    make_retagged()
    make_partitioned()
    make_old_versions()
    make_big_endian()
    for d in (HERE, OFF_DIR):
        for f in sorted(os.listdir(d)):
            if not f.endswith(".py"):
                print(f"{os.path.join(os.path.basename(d), f)}: {os.path.getsize(os.path.join(d, f))} bytes")
