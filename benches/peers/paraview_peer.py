"""ParaView side by side with tetcast: one pvbatch run of ParaView's unstructured volume mappers.

Run by ParaView's pvbatch in symmetric mode, on np ranks (OpenMPI's launcher; see
paraview.sh beside this file, which drives it, runs tetcast and compares the images):

    mpiexec.openmpi -n NP pvbatch --symmetric benches/peers/paraview_peer.py \
        MESH CAM.json TF.json --size 512x512 --frames 3 --out DIR [--mappers projected,raycast]

Every rank runs this script (--symmetric), so per-rank settings (the ray caster's sample
distances, the optional pixel-centre camera transform) reach every rank. The .vtu is read
by rank 0 alone (a single-piece file), then ParaView's RedistributeDataSet filter (kd-tree
cuts, each cell assigned to one region) spreads the cells over the ranks, so each rank
volume-renders its own part and IceT composites a real distributed volume.

For each mapper it renders one warm-up frame and N timed frames (Render(view), timed on
rank 0; the render is collective), grabs the composited framebuffer on rank 0 and writes:
    DIR/pv_<mapper>_np<NP>.npy      float32 [H, W, 4] premultiplied RGBA, row 0 at the top
    DIR/pv_<mapper>_np<NP>_raw.npy  (ray caster) the plain /255 image
    DIR/pv_np<NP>.json              timings and settings

Conventions (the same as vtk_peer.py's; see README.md): tau -> scalar opacity a = tau * d0
with ScalarOpacityUnitDistance d0 = 1 / max tau when max tau > 1, else 1, on the union of
the colour and opacity breakpoints; rows are flipped; the framebuffer's RGB is
premultiplied colour over black / alpha 0; the ray caster's truncated 8-bit codes c > 0
become (c + 1/2)/255, other images are /255. The ray caster's pixel-corner rays are left
as they are by default: vtk_peer.py's clip-space camera transform x -> x (W-1)/W - 1/W
(--pixel-map full, set on every rank) is right at np = 1 but not through ParaView's
parallel (IceT) render path at np > 1 (see README.md).

pvbatch's Python (Debian's python3, without numpy here) cannot import the pip VTK that
vtk_peer.py uses, and vtk_peer.py sets VTK_DEFAULT_OPENGL_WINDOW to OSMesa at import,
so the few plain-Python helpers it needs are copied from vtk_peer.py (vtk_tf, piecewise)
and the .npy files are written without numpy.
"""

import argparse
import json
import os
import statistics
import struct
import sys
import time
from pathlib import Path

import subprocess

# ParaView's name of each unstructured-grid volume mapper (rep.SelectMapper in 5.11).
MAPPERS = {
    "projected": "Projected tetra",    # vtkProjectedTetrahedraMapper
    "raycast": "Bunyk ray cast",       # vtkUnstructuredGridVolumeRayCastMapper
    "zsweep": "Z sweep",               # vtkUnstructuredGridVolumeZSweepMapper
}
DEFAULT_MAPPERS = "projected,raycast"


def parse_args():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("mesh")
    p.add_argument("camera")
    p.add_argument("tf")
    p.add_argument("--size", default="512x512")
    p.add_argument("--frames", type=int, default=3)
    p.add_argument("--field", default=None)
    p.add_argument("--mappers", default=DEFAULT_MAPPERS,
                   help=f"comma list from {','.join(MAPPERS)} (default {DEFAULT_MAPPERS})")
    p.add_argument("--pixel-map", choices=["full", "none"], default="none",
                   help="ray caster: none (ParaView as it is, default) or full: the camera "
                        "transform of vtk_peer.py that puts its rays on pixel centres (right at "
                        "np = 1 only: at np > 1 ParaView's image with it is off by up to ~29/255)")
    p.add_argument("--no-redistribute", action="store_true",
                   help="skip RedistributeDataSet (all cells stay on rank 0)")
    p.add_argument("--out", default="target/peers/paraview/out")
    a = p.parse_args()
    w, h = (int(v) for v in a.size.lower().split("x"))
    a.width, a.height = w, h
    a.mappers = [m.strip() for m in a.mappers.split(",") if m.strip()]
    for m in a.mappers:
        if m not in MAPPERS:
            p.error(f"unknown mapper {m!r}; known: {', '.join(MAPPERS)}")
    return a


# ------------------------------------------------ copied from vtk_peer.py (no numpy here)

def interp(xs, ys, s):
    """numpy.interp: piecewise linear, clamped outside."""
    if s <= xs[0]:
        return float(ys[0])
    if s >= xs[-1]:
        return float(ys[-1])
    for i in range(1, len(xs)):
        if s <= xs[i]:
            x0, x1 = xs[i - 1], xs[i]
            if x1 == x0:
                return float(ys[i])
            t = (s - x0) / (x1 - x0)
            return float(ys[i - 1] + t * (ys[i] - ys[i - 1]))
    return float(ys[-1])


def piecewise(points, s):
    xs = [pt[0] for pt in points]
    cols = list(zip(*[pt[1:] for pt in points]))
    return [interp(xs, c, s) for c in cols]


def vtk_tf(tf_path):
    """The simple TF as VTK breakpoints: (s, r, g, b, a) on the union of breakpoints, d0."""
    tf = json.loads(Path(tf_path).read_text())
    if "color" not in tf or "opacity" not in tf:
        sys.exit(f"{tf_path}: only the simple TF format is supported")
    color = sorted(tf["color"], key=lambda p: p[0])
    opacity = sorted(tf["opacity"], key=lambda p: p[0])
    knots = sorted({float(p[0]) for p in color} | {float(p[0]) for p in opacity})
    rows = [(s, *piecewise(color, s), piecewise(opacity, s)[0]) for s in knots]
    tau_max = max(r[4] for r in rows)
    d0 = 1.0 / tau_max if tau_max > 1.0 else 1.0
    return [(s, r, g, b, tau * d0) for (s, r, g, b, tau) in rows], d0, tau_max


# ------------------------------------------------ images

def save_npy(path, values, h, w):
    """float32 [h, w, 4] little-endian .npy (format 1.0) from a flat list of floats."""
    header = "{'descr': '<f4', 'fortran_order': False, 'shape': (%d, %d, 4), }" % (h, w)
    pad = 64 - (10 + len(header) + 1) % 64
    header = header + " " * pad + "\n"
    with open(path, "wb") as f:
        f.write(b"\x93NUMPY\x01\x00" + struct.pack("<H", len(header)) + header.encode("latin1"))
        f.write(struct.pack("<%df" % len(values), *values))


def grab_codes(view):
    """Rank 0's composited framebuffer as 8-bit RGBA codes, row 0 at the top."""
    from paraview.vtk.vtkRenderingCore import vtkWindowToImageFilter
    win = view.GetRenderWindow()
    w2i = vtkWindowToImageFilter()
    w2i.SetInput(win)
    w2i.SetInputBufferTypeToRGBA()
    w2i.ReadFrontBufferOff()
    w2i.ShouldRerenderOff()  # a re-render here would be local, without IceT
    w2i.Update()
    img = w2i.GetOutput()
    w, h, _ = img.GetDimensions()
    sc = img.GetPointData().GetScalars()
    flat = bytes(memoryview(sc))
    rows = [flat[(h - 1 - y) * w * 4:(h - y) * w * 4] for y in range(h)]
    return b"".join(rows), w, h


def pixel_transform(w, h):
    from paraview.vtk.vtkCommonMath import vtkMatrix4x4
    from paraview.vtk.vtkCommonTransforms import vtkTransform
    m = vtkMatrix4x4()
    m.SetElement(0, 0, (w - 1) / w)
    m.SetElement(0, 3, -1.0 / w)
    m.SetElement(1, 1, (h - 1) / h)
    m.SetElement(1, 3, -1.0 / h)
    t = vtkTransform()
    t.SetMatrix(m)
    return t


# ------------------------------------------------ main

def main():
    from paraview.simple import (CreateRenderView, GetColorTransferFunction,
                                 GetOpacityTransferFunction, Render, RedistributeDataSet, Show,
                                 XMLUnstructuredGridReader)
    from paraview.modules.vtkRemotingCore import vtkProcessModule
    import paraview.simple
    from vtkmodules.vtkRenderingVolume import vtkUnstructuredGridVolumeRayCastMapper  # noqa: F401

    # paraview.simple.Render resets the camera on a view's first render; keep the JSON's.
    paraview.simple._DisableFirstRenderCameraReset()
    a = parse_args()
    pm = vtkProcessModule.GetProcessModule()
    rank, nranks = pm.GetPartitionId(), pm.GetNumberOfLocalPartitions()
    t_start = time.perf_counter()

    def trace(msg):
        if os.environ.get("PVPEER_TRACE"):
            print(f"[rank {rank} {time.perf_counter() - t_start:8.3f}s] {msg}", file=sys.stderr,
                  flush=True)
    if nranks > 1 and not pm.GetSymmetricMPIMode():
        sys.exit("run pvbatch with --symmetric (the camera transform is set on every rank)")
    out = Path(a.out)
    if rank == 0:
        out.mkdir(parents=True, exist_ok=True)

    t0 = time.perf_counter()
    reader = XMLUnstructuredGridReader(FileName=[a.mesh])
    reader.UpdatePipeline()
    trace("read")
    # Only rank 0 holds cells here, so take the field from the file's header (all ranks).
    field = a.field or (list(reader.PointArrayStatus) or [None])[0]
    if field is None:
        sys.exit(f"{a.mesh}: no point field")
    src = reader
    if not a.no_redistribute and nranks > 1:
        src = RedistributeDataSet(Input=reader)
        src.BoundaryMode = "Assign to one region"
        src.UpdatePipeline()
        trace("redistributed")
    load_s = time.perf_counter() - t0
    local_cells = src.GetClientSideObject().GetOutputDataObject(0).GetNumberOfCells()
    trace("data info")

    knots, d0, tau_max = vtk_tf(a.tf)
    cam_json = json.loads(Path(a.camera).read_text())

    view = CreateRenderView()
    view.ViewSize = [a.width, a.height]
    view.OrientationAxesVisibility = 0
    for k, v in (("UseColorPaletteForBackground", 0), ("BackgroundColorMode", "Single Color"),
                 ("Background", [0.0, 0.0, 0.0]), ("UseFXAA", 0), ("UseToneMapping", 0),
                 ("MultiSamples", 0), ("AlphaBitPlanes", 1), ("EnableRayTracing", 0)):
        try:
            setattr(view, k, v)
        except (AttributeError, ValueError):
            pass
    rep = Show(src, view)
    rep.SetRepresentationType("Volume")
    rep.ColorArrayName = ["POINTS", field]
    lut = GetColorTransferFunction(field)
    lut.ColorSpace = "RGB"
    lut.Discretize = 0
    lut.UseLogScale = 0
    lut.AutomaticRescaleRangeMode = "Never"
    lut.RGBPoints = [v for (s, r, g, b, _) in knots for v in (s, r, g, b)]
    pwf = GetOpacityTransferFunction(field)
    pwf.Points = [v for (s, _, _, _, al) in knots for v in (s, al, 0.5, 0.0)]
    lut.ScalarRangeInitialized = 1
    pwf.ScalarRangeInitialized = 1
    rep.LookupTable = lut
    rep.ScalarOpacityFunction = pwf
    rep.ScalarOpacityUnitDistance = d0
    rep.MapScalars = 1
    trace("rep set up")

    view.CameraPosition = [float(v) for v in cam_json["position"]]
    view.CameraFocalPoint = [float(v) for v in cam_json["focal_point"]]
    view.CameraViewUp = [float(v) for v in cam_json["up"]]
    view.CameraViewAngle = float(cam_json.get("view_angle", 30.0))
    view.CameraParallelProjection = int(bool(cam_json.get("parallel", False)))
    view.CameraParallelScale = float(cam_json.get("parallel_scale", 1.0))
    cam = view.GetActiveCamera()
    cam.OrthogonalizeViewUp()
    # The clipping range is ParaView's own: it resets it to the visible data's global bounds
    # before each render (so it clips nothing; recorded in pv_np<NP>.json).

    results = []
    for name in a.mappers:
        rep.SelectMapper = MAPPERS[name]
        cam.SetUserTransform(pixel_transform(a.width, a.height)
                             if name == "raycast" and a.pixel_map == "full" else None)
        mapper = rep.GetClientSideObject().GetActiveRepresentation().GetActiveVolumeMapper()
        if mapper is not None and mapper.IsA("vtkUnstructuredGridVolumeRayCastMapper"):
            # as in vtk_peer.py: one ray per pixel, whatever the frame time (every rank)
            mapper.SetAutoAdjustSampleDistances(0)
            mapper.SetImageSampleDistance(1.0)
        t = time.perf_counter()
        Render(view)
        warm_s = time.perf_counter() - t
        trace("warm-up rendered")
        frames = []
        for _ in range(a.frames):
            t = time.perf_counter()
            Render(view)
            frames.append(time.perf_counter() - t)
            trace("frame")
        mclass = mapper.GetClassName() if mapper is not None else None
        extra = {}
        if mapper is not None and mapper.IsA("vtkUnstructuredGridVolumeRayCastMapper"):
            integ = mapper.GetRayIntegrator()
            extra = dict(auto_adjust=mapper.GetAutoAdjustSampleDistances(),
                         image_sample_distance=mapper.GetImageSampleDistance(),
                         integrator=integ.GetClassName() if integ else "(mapper default)")
        if rank == 0:
            codes, w, h = grab_codes(view)
            npy = out / f"pv_{name}_np{nranks}.npy"
            raw_npy = None
            if name == "raycast":
                raw_npy = out / f"pv_{name}_np{nranks}_raw.npy"
                save_npy(raw_npy, [c / 255.0 for c in codes], h, w)
                save_npy(npy, [(c + 0.5) / 255.0 if c else 0.0 for c in codes], h, w)
            else:
                save_npy(npy, [c / 255.0 for c in codes], h, w)
            results.append(dict(mapper=name, paraview_mapper=MAPPERS[name], vtk_class=mclass,
                                warmup_s=warm_s, frames_s=frames,
                                median_s=statistics.median(frames),
                                mean_s=statistics.fmean(frames), image=str(npy),
                                raw_image=str(raw_npy) if raw_npy else None,
                                alpha_max=max(codes[3::4]) / 255.0, **extra))
            print(f"  np {nranks} {name} ({mclass}): median {statistics.median(frames):.3f} s "
                  f"of {a.frames}, warm-up {warm_s:.3f} s", flush=True)

    cells = pm.GetGlobalController()
    per_rank = [local_cells]
    if cells is not None and nranks > 1:
        from paraview.vtk.vtkCommonCore import vtkIdTypeArray
        send, recv = vtkIdTypeArray(), vtkIdTypeArray()
        send.InsertNextValue(local_cells)
        recv.SetNumberOfTuples(nranks)
        cells.AllGather(send, recv)
        per_rank = [recv.GetValue(i) for i in range(nranks)]
    if rank == 0:
        from paraview.simple import GetParaViewSourceVersion
        summary = dict(paraview_version=GetParaViewSourceVersion(),
                       np=nranks, mesh=a.mesh, camera=a.camera, tf=a.tf, field=field,
                       size=[a.width, a.height], frames=a.frames, d0=d0, tau_max=tau_max,
                       tf_breakpoints=len(knots), clipping_range=list(cam.GetClippingRange()),
                       redistributed=(not a.no_redistribute and nranks > 1),
                       cells_total=sum(per_rank), cells_per_rank=per_rank, load_s=load_s,
                       raycast_pixel_map=a.pixel_map, window=view.GetRenderWindow().GetClassName(),
                       mappers=results)
        (out / f"pv_np{nranks}.json").write_text(json.dumps(summary, indent=2) + "\n")


# ------------------------------------------------ summary (plain python3, after the runs)

def summarize(argv):
    """python3 paraview_peer.py --summarize DIR TETCAST NP...: compares the images in DIR
    (ParaView's against tetcast's reference and against ParaView's own np = 1 image,
    tetcast's against the reference), writes DIR/summary.json and prints the table rows."""
    out, tetcast, nps = Path(argv[0]), argv[1], [int(n) for n in argv[2:]]
    ref = out / "ref.exr"

    def cmp(x, y):
        res = subprocess.run([tetcast, "compare", "--json", str(x), str(y)],
                             capture_output=True, text=True)
        if res.returncode != 0:
            sys.exit(f"tetcast compare {x} {y} failed:\n{res.stderr}")
        c = json.loads(res.stdout)
        return dict(psnr_db=c.get("psnr_db"), max_abs=c["max_abs"], rmse=c.get("rmse"))

    def load(p):
        return json.loads(p.read_text()) if p.exists() else None

    def db(c):
        v = c["psnr_db"] if c else None
        return "inf" if c and v is None else ("-" if v is None else f"{v:.1f}")

    ref_stats = load(out / "ref.json")
    rows, runs = [], []
    pv1 = load(out / "pv_np1.json")
    pv1_img = {m["mapper"]: m["image"] for m in (pv1 or {}).get("mappers", [])}
    settings = None
    for n in nps:
        pv = load(out / f"pv_np{n}.json")
        tc = {}
        for kind, tag in (("partitions", "part"), ("mpi", "mpi")):
            st = load(out / f"tc_{tag}_np{n}.json")
            if st:
                tc[kind] = dict(frame_s=st["seconds"]["frame"], repeat=st.get("repeat"),
                                adapter=(st.get("adapter") or {}).get("name"),
                                image=str(out / f"tc_{tag}_np{n}.exr"),
                                vs_ref=cmp(ref, out / f"tc_{tag}_np{n}.exr"), stats=st)
        run = dict(np=n, tetcast=tc, paraview=[])
        if pv:
            settings = settings or {k: v for k, v in pv.items() if k not in ("mappers", "np")}
            run["paraview_cells_per_rank"] = pv["cells_per_rank"]
            run["paraview_clipping_range"] = pv["clipping_range"]
            for m in pv["mappers"]:
                m = dict(m)
                m["vs_ref"] = cmp(ref, m["image"])
                m["vs_ref_raw"] = cmp(ref, m["raw_image"]) if m.get("raw_image") else None
                m["vs_np1"] = cmp(pv1_img[m["mapper"]], m["image"]) \
                    if m["mapper"] in pv1_img else None
                for kind in tc:
                    m[f"ratio_to_tetcast_{kind}"] = m["median_s"] / tc[kind]["frame_s"]
                run["paraview"].append(m)
                rows.append((n, m, tc))
        runs.append(run)
    summary = dict(out=str(out), nps=nps, paraview=settings,
                   reference=dict(image=str(ref), stats=ref_stats), runs=runs)
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")

    def s_(v):
        return "-" if v is None else f"{v:.3f}"

    name = out.name
    for n, m, tc in rows:
        part, mpi = tc.get("partitions"), tc.get("mpi")
        print(f"| {name} | {n} | {m['mapper']} | {m['median_s']:.3f} | {db(m['vs_ref'])} / "
              f"{m['vs_ref']['max_abs'] * 255:.0f} | "
              f"{db(m['vs_np1'])} / {(m['vs_np1'] or {}).get('max_abs', 0) * 255:.0f} | "
              f"{s_(part and part['frame_s'])} | {s_(mpi and mpi['frame_s'])} | "
              f"{m.get('ratio_to_tetcast_partitions', 0):.1f} | "
              f"{m.get('ratio_to_tetcast_mpi', 0):.1f} |")
    for run in runs:
        for kind, t in run["tetcast"].items():
            print(f"#   tetcast {kind} np {run['np']}: frame {t['frame_s']:.3f} s "
                  f"({t['adapter']}), {db(t['vs_ref'])} dB / max abs "
                  f"{t['vs_ref']['max_abs']:.1e} against the reference")


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "--summarize":
        summarize(sys.argv[2:])
        sys.exit(0)
    try:
        main()
    except SystemExit as e:
        if e.code not in (None, 0):
            print(e.code if isinstance(e.code, str) else f"exit {e.code}", file=sys.stderr,
                  flush=True)
            os._exit(1 if not isinstance(e.code, int) else e.code)
        raise
    except BaseException:
        # A rank that fails alone would leave the others waiting in a collective call:
        # exit hard, so that mpiexec ends the whole job.
        import traceback
        traceback.print_exc()
        sys.stderr.flush()
        os._exit(1)
