#!/usr/bin/env python3
"""VTK side by side with tetcast: time and error of VTK's unstructured volume mappers.

Renders one mesh, camera, image size and simple transfer function (TF) with tetcast's
f64 CPU reference (`tetcast render --backend cpu`, written as EXR) and with VTK's
`vtkUnstructuredGridVolumeRayCastMapper` (several ray integrators) and
`vtkProjectedTetrahedraMapper`, offscreen through OSMesa; times VTK's frames (one warm-up
render, then N timed ones), measures each VTK image against tetcast's reference with
`tetcast compare --json`, and prints a table with the ratios of the frame times.

VTK's conventions are matched to tetcast's first (see README.md beside this file):
- TF: tetcast's simple TF is RGB(s) and extinction tau(s) per unit length, piecewise
  linear. VTK's unstructured integrators use tau(s) = a(s) / d0 with a(s) the scalar
  opacity function (piecewise linear) and d0 the ScalarOpacityUnitDistance, so the TF maps
  exactly: a = tau * d0. VTK wants a <= 1, so d0 = 1 / max tau when max tau > 1, else 1.
  The linear and partial pre-integration integrators only read part of the opacity
  function's breakpoints, so both functions get the union of all breakpoints (colour and
  tau evaluated there; the functions stay exactly the same piecewise-linear functions).
- Pixels: tetcast shoots rays through pixel centres. VTK's ray caster shoots ray k through
  NDC 2k/W - 1 (a pixel corner) and then draws its ray image as a texture whose
  coordinates run from the first texel's centre to the last's: a half-pixel shift *and* a
  W/(W-1) magnification (with bilinear resampling). camera.SetWindowCenter(1/W, 1/H)
  (--pixel-map centre) undoes the shift only; the default (--pixel-map full) puts a
  clip-space user transform x -> x (W-1)/W - 1/W on the camera for the ray caster, which
  undoes both (the bilinear resampling stays). The projected-tetrahedra mapper rasterises
  (OpenGL samples pixel centres) and gets neither.
- Rows: VTK's image rows start at the bottom; they are flipped (row 0 = top).
- Colour: VTK composites premultiplied RGB over the black background (alpha-0 clear), so
  the framebuffer's RGB is already premultiplied RGB and its alpha is A = 1 - T. Both are
  8-bit, which caps PSNR near 57-61 dB. OpenGL (projected tetrahedra) rounds, so /255 is
  used as is; the ray caster truncates its float colour to 8 bits (its mean error is
  -1/2 code), so its non-zero codes c become (c + 1/2)/255. The plain /255 image's PSNR
  is reported too ("raw dB").
- Clipping range: the camera JSON's, else tetcast's default [0, inf). VTK needs a finite
  near > 0 (perspective) and a finite far, so a default range becomes the mesh bounding
  box's extent along the view direction, widened by 1% (it includes the whole mesh, so it
  clips nothing the default would keep unless the camera sits inside the bounding box).
"""

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

# Offscreen OSMesa window; must be set before vtkmodules.vtkRenderingOpenGL2 loads.
os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkOSOpenGLRenderWindow")

import numpy as np  # noqa: E402

# Every mapper this script knows: name -> (kind, ray integrator class name or None).
MAPPERS = {
    "raycast": ("raycast", None),  # the mapper's own default integrator
    "raycast-homogeneous": ("raycast", "vtkUnstructuredGridHomogeneousRayIntegrator"),
    "raycast-linear": ("raycast", "vtkUnstructuredGridLinearRayIntegrator"),
    "raycast-partial": ("raycast", "vtkUnstructuredGridPartialPreIntegration"),
    "raycast-preint": ("raycast", "vtkUnstructuredGridPreIntegration"),
    "projected-tetra": ("pt", None),
    # Resampled to an N³ grid over the mesh's box (one-off, timed apart as resample_s),
    # then VTK's GPU ray caster on the grid (here OpenGL through OSMesa's llvmpipe).
    "resample-64": ("resample", 64),
    "resample-128": ("resample", 128),
    "resample-256": ("resample", 256),
}
DEFAULT_MAPPERS = ("raycast,raycast-homogeneous,raycast-linear,raycast-partial,projected-tetra,"
                   "resample-64,resample-128,resample-256,raycast@2,resample-64@2,"
                   "resample-128@2")


def default_tetcast():
    env = os.environ.get("TETCAST")
    if env:
        return env
    root = Path(__file__).resolve().parents[2]
    for profile in ("release", "ci"):
        cand = root / "target" / profile / "tetcast"
        if cand.exists():
            return str(cand)
    found = shutil.which("tetcast")
    return found or str(root / "target" / "release" / "tetcast")


def parse_args():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("mesh", help="mesh file (.vtu, read by both tetcast and VTK)")
    p.add_argument("camera", help="VTK-style camera JSON (tetcast's format)")
    p.add_argument("tf", help='simple TF JSON {"color": [[s,r,g,b]...], "opacity": [[s,tau]...]}')
    p.add_argument("--size", default="512x512", help="image size WxH (default 512x512)")
    p.add_argument("--frames", type=int, default=3, help="timed VTK frames after one warm-up (default 3)")
    p.add_argument("--ref-repeat", type=int, default=None,
                   help="tetcast --repeat for the reference (default: --frames)")
    p.add_argument("--field", default=None, help="point field (default: the mesh's first point field)")
    p.add_argument("--tetcast", default=default_tetcast(),
                   help="tetcast binary (default: $TETCAST, else target/release or target/ci)")
    p.add_argument("--gpu-integrators", default="exact,fixed",
                   help="render with tetcast's GPU backend (default settings, --repeat = "
                        "max(frames, 5)) with each of these integrators in this run, and give "
                        "VTK's frame as a ratio to the first one's ('' for none)")
    p.add_argument("--gpu-stats", default=None,
                   help="a tetcast GPU --stats JSON of the same render; adds a ratio column to its frame time")
    p.add_argument("--mappers", default=DEFAULT_MAPPERS,
                   help=f"comma list from {','.join(MAPPERS)} (default {DEFAULT_MAPPERS})")
    p.add_argument("--pixel-map", choices=["full", "centre", "none"], default="full",
                   help="how VTK's ray-cast pixels are put on tetcast's pixel centres: full (shift and "
                        "W/(W-1) scale, default), centre (SetWindowCenter(1/W, 1/H) only), none")
    p.add_argument("--out", default="target/peers/out", help="output folder")
    a = p.parse_args()
    try:
        w, h = (int(v) for v in a.size.lower().split("x"))
    except ValueError:
        p.error(f"--size wants WxH, got {a.size!r}")
    a.width, a.height = w, h
    a.mappers = [m.strip() for m in a.mappers.split(",") if m.strip()]
    for m in a.mappers:
        base, _, isd = m.partition("@")
        if base not in MAPPERS:
            p.error(f"unknown mapper {m!r}; known: {', '.join(MAPPERS)}")
        if isd and (not isd.isdigit() or int(isd) < 1 or MAPPERS[base][0] == "pt"):
            p.error(f"{m!r}: @K is an image sample distance >= 1 of a ray-cast or resample mapper")
    if a.frames < 1:
        p.error("--frames must be >= 1")
    return a


# ---------------------------------------------------------------- transfer function

def piecewise(points, s):
    """Piecewise-linear interpolation of [[s, v...], ...] at s, clamped outside."""
    xs = [pt[0] for pt in points]
    cols = list(zip(*[pt[1:] for pt in points]))
    return [float(np.interp(s, xs, c)) for c in cols]


def vtk_tf(tf_path):
    """The simple TF as VTK breakpoints: (s, r, g, b, a) on the union of breakpoints, d0."""
    tf = json.loads(Path(tf_path).read_text())
    if "color" not in tf or "opacity" not in tf:
        sys.exit(f"{tf_path}: only the simple TF format {{\"color\": ..., \"opacity\": ...}} is supported")
    color = sorted(tf["color"], key=lambda p: p[0])
    opacity = sorted(tf["opacity"], key=lambda p: p[0])
    knots = sorted({float(p[0]) for p in color} | {float(p[0]) for p in opacity})
    rows = [(s, *piecewise(color, s), piecewise(opacity, s)[0]) for s in knots]
    tau_max = max(r[4] for r in rows)
    d0 = 1.0 / tau_max if tau_max > 1.0 else 1.0
    return [(s, r, g, b, tau * d0) for (s, r, g, b, tau) in rows], d0, tau_max


# ---------------------------------------------------------------- tetcast

def run_json(cmd):
    res = subprocess.run(cmd, capture_output=True, text=True)
    if res.returncode != 0:
        sys.exit(f"failed ({res.returncode}): {' '.join(cmd)}\n{res.stderr}")
    return res.stdout


def tetcast_reference(a, field, out):
    ref_exr, ref_json = out / "ref.exr", out / "ref.json"
    repeat = a.ref_repeat if a.ref_repeat is not None else a.frames
    cmd = [a.tetcast, "render", a.mesh, "--backend", "cpu", "--field", field, "--tf", a.tf,
           "--camera", a.camera, "--size", f"{a.width}x{a.height}", "-o", str(ref_exr),
           "--stats", str(ref_json), "--repeat", str(repeat)]
    print("+", " ".join(cmd), flush=True)
    run_json(cmd)
    stats = json.loads(ref_json.read_text())
    return ref_exr, stats


def tetcast_gpu(a, field, out, ref_exr, integrator):
    """One tetcast GPU render with default settings but the integrator: its stats and
    its comparison with the reference."""
    exr, stats_json = out / f"gpu_{integrator}.exr", out / f"gpu_{integrator}.json"
    cmd = [a.tetcast, "render", a.mesh, "--backend", "gpu", "--integrator", integrator,
           "--field", field, "--tf", a.tf, "--camera", a.camera,
           "--size", f"{a.width}x{a.height}", "-o", str(exr), "--stats", str(stats_json),
           "--repeat", str(max(a.frames, 5))]
    print("+", " ".join(cmd), flush=True)
    run_json(cmd)
    stats = json.loads(stats_json.read_text())
    return dict(integrator=integrator, frame_s=stats["seconds"]["frame"], stats=stats,
                compare=compare(a, ref_exr, exr))


def psnr(c):
    """PSNR in dB from a `tetcast compare --json` object (inf when identical)."""
    v = c.get("psnr_db")
    return float("inf") if v is None else float(v)


def compare(a, ref_exr, img_npy):
    return json.loads(run_json([a.tetcast, "compare", "--json", str(ref_exr), str(img_npy)]))


# ---------------------------------------------------------------- VTK scene

def clipping_range(cam, bounds):
    """(near, far) for VTK: the JSON's, with [0, inf) parts replaced by the mesh's extent."""
    pos = np.array(cam["position"], float)
    fwd = np.array(cam["focal_point"], float) - pos
    fwd /= np.linalg.norm(fwd)
    corners = np.array([[x, y, z] for x in bounds[0:2] for y in bounds[2:4] for z in bounds[4:6]])
    depth = (corners - pos) @ fwd
    dmin, dmax = float(depth.min()), float(depth.max())
    margin = 0.01 * max(dmax - dmin, 1e-12)
    far_mesh = dmax + margin
    near_mesh = max(dmin - margin, 1e-3 * far_mesh)
    near, far = 0.0, float("inf")
    if cam.get("clipping_range") is not None:
        near = float(cam["clipping_range"][0])
        far_v = cam["clipping_range"][1]
        far = float("inf") if far_v is None else float(far_v)
    return max(near, near_mesh), min(far, far_mesh)


def build_scene(a):
    import vtkmodules.vtkRenderingOpenGL2  # noqa: F401  (OpenGL back end, OSMesa window)
    import vtkmodules.vtkRenderingVolumeOpenGL2  # noqa: F401
    from vtkmodules.vtkIOXML import vtkXMLUnstructuredGridReader
    from vtkmodules.vtkRenderingCore import vtkRenderWindow, vtkRenderer

    t0 = time.perf_counter()
    reader = vtkXMLUnstructuredGridReader()
    reader.SetFileName(a.mesh)
    reader.Update()
    grid = reader.GetOutput()
    pd = grid.GetPointData()
    field = a.field or (pd.GetArrayName(0) if pd.GetNumberOfArrays() else None)
    if field is None or pd.GetArray(field) is None:
        sys.exit(f"{a.mesh}: no point field {field!r}")
    pd.SetActiveScalars(field)
    load_s = time.perf_counter() - t0

    knots, d0, tau_max = vtk_tf(a.tf)
    prop = volume_property(knots, d0)

    cam_json = json.loads(Path(a.camera).read_text())
    ren = vtkRenderer()
    ren.SetBackground(0.0, 0.0, 0.0)
    ren.SetBackgroundAlpha(0.0)
    cam = ren.GetActiveCamera()
    cam.SetPosition(*cam_json["position"])
    cam.SetFocalPoint(*cam_json["focal_point"])
    cam.SetViewUp(*cam_json["up"])
    cam.SetViewAngle(float(cam_json.get("view_angle", 30.0)))
    cam.SetParallelProjection(bool(cam_json.get("parallel", False)))
    cam.SetParallelScale(float(cam_json.get("parallel_scale", 1.0)))
    near, far = clipping_range(cam_json, grid.GetBounds())
    cam.SetClippingRange(near, far)
    cam.OrthogonalizeViewUp()

    win = vtkRenderWindow()
    win.SetOffScreenRendering(1)
    win.SetAlphaBitPlanes(1)
    win.SetMultiSamples(0)
    win.SetSize(a.width, a.height)
    win.AddRenderer(ren)
    return dict(grid=grid, field=field, prop=prop, ren=ren, win=win, cam=cam, d0=d0,
                tau_max=tau_max, knots=len(knots), clip=(near, far), load_s=load_s,
                window_class=win.GetClassName())


def raycast_pixel_transform(w, h):
    """A clip-space transform that puts VTK's ray-cast pixels on tetcast's pixel centres.

    VTK's ray caster shoots ray k through NDC 2k/W - 1 (a pixel corner), then draws its
    W-ray image as a texture whose coordinates run from the first texel's centre to the
    last's, so output pixel p reads the (bilinearly interpolated) ray image at
    t = (p + 1/2)(W - 1)/W: a half-pixel shift and a W/(W-1) magnification. Mapping NDC
    x -> x (W-1)/W - 1/W (and likewise in y) makes t = p exactly correspond to tetcast's
    pixel centre 2(p + 1/2)/W - 1. The bilinear resampling of VTK's texture stays.
    """
    from vtkmodules.vtkCommonMath import vtkMatrix4x4
    from vtkmodules.vtkCommonTransforms import vtkTransform
    m = vtkMatrix4x4()
    m.SetElement(0, 0, (w - 1) / w)
    m.SetElement(0, 3, -1.0 / w)
    m.SetElement(1, 1, (h - 1) / h)
    m.SetElement(1, 3, -1.0 / h)
    t = vtkTransform()
    t.SetMatrix(m)
    return t


def resample(grid, field, n):
    """`grid`'s field on an n³ grid over its bounding box, and the seconds it took.

    Points outside the mesh (vtkValidPointMask 0) get a scalar below the TF's range, where
    the TF is made transparent (`resample_property`): VTK has no mask in its grid mapper,
    and the interpolation between such a point and the mesh is the method's own error.
    """
    from vtkmodules.vtkFiltersCore import vtkResampleToImage
    from vtkmodules.util.numpy_support import vtk_to_numpy
    t0 = time.perf_counter()
    r = vtkResampleToImage()
    r.SetInputDataObject(grid)
    r.SetUseInputBounds(True)
    r.SetSamplingDimensions(n, n, n)
    r.Update()
    img = r.GetOutput()
    pd = img.GetPointData()
    values = vtk_to_numpy(pd.GetArray(field))
    mask = vtk_to_numpy(pd.GetArray("vtkValidPointMask"))
    lo, hi = grid.GetPointData().GetArray(field).GetRange()
    outside = lo - max(hi - lo, 1e-12)
    values[mask == 0] = outside
    pd.GetArray(field).Modified()
    pd.SetActiveScalars(field)
    return img, outside, time.perf_counter() - t0


def volume_property(knots, d0):
    """A linear, unshaded vtkVolumeProperty of (s, r, g, b, opacity) breakpoints and unit
    distance d0."""
    from vtkmodules.vtkRenderingCore import vtkColorTransferFunction, vtkVolumeProperty
    from vtkmodules.vtkCommonDataModel import vtkPiecewiseFunction
    ctf, otf = vtkColorTransferFunction(), vtkPiecewiseFunction()
    for s, r, g, b, alpha in knots:
        ctf.AddRGBPoint(s, r, g, b)
        otf.AddPoint(s, alpha)
    prop = vtkVolumeProperty()
    prop.SetColor(ctf)
    prop.SetScalarOpacity(otf)
    prop.SetScalarOpacityUnitDistance(d0)
    prop.SetInterpolationTypeToLinear()
    prop.ShadeOff()
    return prop


def resample_property(tf_path, outside, spacing):
    """The TF for VTK's grid ray caster, whose opacity per sample of length dt is
    1 - (1 - a)^(dt / d0): a(s) = 1 - exp(-tau(s) d0) gives exactly exp(-tau dt), at
    breakpoints refined 16-fold so that the curve follows tau's lines. Transparent at
    `outside` (the points off the mesh)."""
    tf = json.loads(Path(tf_path).read_text())
    color = sorted(tf["color"], key=lambda p: p[0])
    opacity = sorted(tf["opacity"], key=lambda p: p[0])
    knots = sorted({float(p[0]) for p in color} | {float(p[0]) for p in opacity})
    fine = []
    for k0, k1 in zip(knots, knots[1:]):
        fine.extend(k0 + (k1 - k0) * i / 16 for i in range(16))
    fine.append(knots[-1])
    d0 = spacing
    # Below the TF's first breakpoint the TF is constant (tetcast clamps); the step up
    # from the outside value sits just under it.
    first = fine[0] - 1e-6 * max(abs(fine[0]), 1.0)
    knots = [(outside, 0.0, 0.0, 0.0, 0.0)]
    for x, at in [(first, fine[0])] + [(x, x) for x in fine]:
        r, g, b = piecewise(color, at)
        knots.append((x, r, g, b, 1.0 - float(np.exp(-piecewise(opacity, at)[0] * d0))))
    return volume_property(knots, d0)


def mapper_kind(name):
    """(kind, integrator or grid size, image sample distance) of a mapper name; `NAME@K`
    casts one ray per K x K pixels (VTK's ImageSampleDistance, interpolated by VTK)."""
    base, _, isd = name.partition("@")
    kind, integrator = MAPPERS[base]
    return kind, integrator, int(isd) if isd else 1


def make_mapper(name, grid):
    import vtkmodules.vtkRenderingVolume as rv
    kind, integrator, isd = mapper_kind(name)
    if kind == "resample":
        from vtkmodules.vtkRenderingVolumeOpenGL2 import vtkOpenGLGPUVolumeRayCastMapper
        m = vtkOpenGLGPUVolumeRayCastMapper()
        spacing = min(grid.GetSpacing())
        m.SetAutoAdjustSampleDistances(0)
        m.SetSampleDistance(spacing / 2.0)
        m.SetImageSampleDistance(float(isd))
        m.SetInputData(grid)
        return m
    if kind == "pt":
        from vtkmodules.vtkRenderingVolumeOpenGL2 import vtkOpenGLProjectedTetrahedraMapper
        m = vtkOpenGLProjectedTetrahedraMapper()
    else:
        m = rv.vtkUnstructuredGridVolumeRayCastMapper()
        m.SetAutoAdjustSampleDistances(0)  # rays per pixel fixed, whatever the frame time
        m.SetImageSampleDistance(float(isd))
        if integrator:
            m.SetRayIntegrator(getattr(rv, integrator)())
    m.SetInputData(grid)
    return m


def grab(win):
    """The framebuffer as float32 [H, W, 4] premultiplied RGBA, row 0 at the top."""
    from vtkmodules.vtkRenderingCore import vtkWindowToImageFilter
    from vtkmodules.util.numpy_support import vtk_to_numpy
    w2i = vtkWindowToImageFilter()
    w2i.SetInput(win)
    w2i.SetInputBufferTypeToRGBA()
    w2i.ReadFrontBufferOff()
    w2i.Update()
    img = w2i.GetOutput()
    w, h, _ = img.GetDimensions()
    arr = vtk_to_numpy(img.GetPointData().GetScalars()).reshape(h, w, 4)
    return np.ascontiguousarray(arr[::-1].astype("<f4") / np.float32(255.0))


def render_mapper(a, scene, name, out):
    from vtkmodules.vtkRenderingCore import vtkVolume
    ren, win, cam = scene["ren"], scene["win"], scene["cam"]
    kind, integrator, isd = mapper_kind(name)
    # Pixel centres: only VTK's ray caster samples pixel corners.
    cam.SetWindowCenter(0.0, 0.0)
    cam.SetUserTransform(None)
    if kind == "raycast" and a.pixel_map == "centre":
        cam.SetWindowCenter(1.0 / a.width, 1.0 / a.height)
    elif kind == "raycast" and a.pixel_map == "full":
        # The ray image is W/K rays wide at image sample distance K.
        cam.SetUserTransform(raycast_pixel_transform(a.width // isd, a.height // isd))
    resample_s = None
    prop = scene["prop"]
    if kind == "resample":
        img, outside, resample_s = resample(scene["grid"], scene["field"], integrator)
        mapper = make_mapper(name, img)
        prop = resample_property(a.tf, outside, min(img.GetSpacing()))
    else:
        mapper = make_mapper(name, scene["grid"])
    vol = vtkVolume()
    vol.SetMapper(mapper)
    vol.SetProperty(prop)
    ren.RemoveAllViewProps()
    ren.AddVolume(vol)

    t0 = time.perf_counter()
    win.Render()
    win.WaitForCompletion()
    warm_s = time.perf_counter() - t0
    frames = []
    for _ in range(a.frames):
        t0 = time.perf_counter()
        win.Render()
        win.WaitForCompletion()
        frames.append(time.perf_counter() - t0)
    raw = grab(win)
    npy = out / f"vtk_{name}.npy"
    raw_npy = None
    if kind == "raycast":
        # VTK's ray caster truncates its float RGBA to 8 bits (mean error -1/2 code);
        # the mid-point of each non-zero code undoes that bias. The plain /255 image is
        # kept beside it (vtk_<mapper>_raw.npy) and its error reported too.
        codes = np.rint(raw * 255.0)
        img = np.where(codes > 0, (codes + 0.5) / 255.0, 0.0).astype("<f4")
        raw_npy = out / f"vtk_{name}_raw.npy"
        np.save(raw_npy, raw)
    else:
        img = raw  # OpenGL rounds to 8 bits: /255 is already unbiased
    np.save(npy, img)
    ren.RemoveAllViewProps()
    label = (f"GPU ray cast of {integrator}³, resampled in {resample_s:.1f} s"
             if kind == "resample" else integrator or "(mapper default)")
    if isd > 1:
        label += f", image sample distance {isd}"
    return dict(mapper=name, integrator=label, resample_s=resample_s, warmup_s=warm_s,
                frames_s=frames, mean_s=statistics.fmean(frames),
                median_s=statistics.median(frames), image=str(npy),
                raw_image=(str(raw_npy) if raw_npy else None),
                alpha_max=float(img[..., 3].max()), img=img)


# ---------------------------------------------------------------- main

def main():
    a = parse_args()
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    if not Path(a.tetcast).exists() and shutil.which(a.tetcast) is None:
        sys.exit(f"tetcast binary {a.tetcast!r} not found (pass --tetcast or set TETCAST)")

    from vtkmodules.vtkCommonCore import vtkVersion
    scene = build_scene(a)
    ref_exr, ref_stats = tetcast_reference(a, scene["field"], out)
    ref_frame = ref_stats["seconds"]["frame"]
    gpu_frame, gpu_stats = None, None
    gpu_runs = [tetcast_gpu(a, scene["field"], out, ref_exr, i)
                for i in (x.strip() for x in a.gpu_integrators.split(",")) if i]
    if gpu_runs:
        gpu_frame, gpu_stats = gpu_runs[0]["frame_s"], gpu_runs[0]["stats"]
    elif a.gpu_stats:
        gpu_stats = json.loads(Path(a.gpu_stats).read_text())
        gpu_frame = gpu_stats["seconds"]["frame"]

    print(f"VTK {vtkVersion.GetVTKVersion()} ({scene['window_class']}), {a.mesh}, "
          f"field {scene['field']}, {a.width}x{a.height}, {scene['knots']} TF breakpoints, "
          f"max tau {scene['tau_max']:g}, d0 {scene['d0']:g}, "
          f"clipping [{scene['clip'][0]:.4g}, {scene['clip'][1]:.4g}]", flush=True)

    results = []
    for name in a.mappers:
        r = render_mapper(a, scene, name, out)
        r["compare"] = compare(a, ref_exr, r["image"])
        r["compare_raw"] = compare(a, ref_exr, r["raw_image"]) if r["raw_image"] else r["compare"]
        results.append(r)
        print(f"  {name}: median {r['median_s']:.3f} s, PSNR {psnr(r['compare']):.2f} dB",
              flush=True)
    # Name the ray caster's default integrator when its image equals an explicit one's.
    base = next((r for r in results if r["mapper"] == "raycast"), None)
    if base is not None:
        for r in results:
            if r is not base and mapper_kind(r["mapper"])[:3:2] == ("raycast", 1) \
                    and np.array_equal(r["img"], base["img"]):
                base["integrator"] = f"(default = {mapper_kind(r['mapper'])[1]})"
    for r in results:
        del r["img"]

    hdr = (f"{'mapper':<22}{'frame s':>9}{'mean s':>9}{'PSNR dB':>9}{'max abs':>9}"
           f"{'raw dB':>8}{'/ ref':>8}")
    if gpu_frame:
        hdr += f"{'/ gpu':>8}"
    print()
    print(f"tetcast reference (cpu, f64): frame {ref_frame:.3f} s (median of {ref_stats['repeat']})"
          + (f"; tetcast gpu ({(gpu_stats.get('adapter') or {}).get('name')}): frame {gpu_frame:.4f} s"
             if gpu_frame else ""))
    for g in gpu_runs:
        st = g["stats"]
        print(f"  tetcast gpu {g['integrator']:<6} frame {g['frame_s']:.4f} s (median of "
              f"{st['repeat']}), PSNR {psnr(g['compare']):.2f} dB, max abs "
              f"{g['compare']['max_abs']:.2e}, {st['tet_steps'] / g['frame_s'] / 1e6:.1f} M tet "
              f"steps/s, termination {st['termination']:.3f}")
    print(hdr)
    for r in results:
        c = r["compare"]
        line = (f"{r['mapper']:<22}{r['median_s']:>9.3f}{r['mean_s']:>9.3f}{psnr(c):>9.2f}"
                f"{c['max_abs']:>9.4f}{psnr(r['compare_raw']):>8.2f}{r['median_s'] / ref_frame:>8.2f}")
        if gpu_frame:
            line += f"{r['median_s'] / gpu_frame:>8.1f}"
        print(line)
    print("frame s = median of VTK frames after one warm-up; '/ ref' = VTK frame / tetcast "
          "reference frame; raw dB = PSNR of the plain /255 image (ray caster: before undoing "
          "its 8-bit truncation)" + ("; '/ gpu' = VTK frame / tetcast GPU frame (the first "
                                "integrator's)" if gpu_frame else ""))

    summary = dict(
        mesh=a.mesh, camera=a.camera, tf=a.tf, field=scene["field"], size=[a.width, a.height],
        frames=a.frames, vtk_version=vtkVersion.GetVTKVersion(), vtk_window=scene["window_class"],
        cpu_count=os.cpu_count(), d0=scene["d0"], tau_max=scene["tau_max"],
        tf_breakpoints=scene["knots"], clipping_range=list(scene["clip"]),
        raycast_pixel_map=a.pixel_map, vtk_load_s=scene["load_s"],
        reference=dict(image=str(ref_exr), frame_s=ref_frame, stats=ref_stats),
        gpu=(dict(frame_s=gpu_frame, stats=gpu_stats) if gpu_frame else None),
        gpu_runs=gpu_runs,
        vtk=[dict(r, ratio_to_ref=r["median_s"] / ref_frame,
                  ratio_to_gpu=(r["median_s"] / gpu_frame if gpu_frame else None))
             for r in results],
    )
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    print(f"wrote {out / 'summary.json'}")


if __name__ == "__main__":
    main()
