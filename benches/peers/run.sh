#!/usr/bin/env bash
# VTK side by side with tetcast (see README.md here). Not part of CI.
#
#   benches/peers/run.sh                 # cube and forebody at 256² and 512²
#   SIZES="256x256" FRAMES=1 benches/peers/run.sh
#
# Environment:
#   TETCAST     tetcast binary (default target/release/tetcast, else target/ci/tetcast)
#   PEERS_VENV  the venv to make / use (default target/peers-venv)
#   PYTHON      use this interpreter instead of making a venv (it needs vtk 9.7 and numpy)
#   SIZES       space-separated WxH list (default "256x256 512x512")
#   SETS        space-separated data sets from {cube, forebody} (default both)
#   FRAMES      timed VTK frames after a warm-up (default 3)
#   MAPPERS     comma list passed to --mappers (default: the script's)
#   OUT         output root (default target/peers); one folder per set and size
#   GPU_STATS_DIR  folder with tetcast GPU stats named <set>-<W>x<H>.json (optional)
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
cd "$root"

# OSMesa, for VTK's offscreen window without a display.
if ! ldconfig -p 2>/dev/null | grep -q 'libOSMesa\.so'; then
    if [ "$(id -u)" = 0 ]; then
        apt-get install -y libosmesa6 || { apt-get update && apt-get install -y libosmesa6; }
    else
        sudo apt-get install -y libosmesa6 || { sudo apt-get update && sudo apt-get install -y libosmesa6; }
    fi
fi

if [ -z "${PYTHON:-}" ]; then
    venv="${PEERS_VENV:-$root/target/peers-venv}"
    if [ ! -x "$venv/bin/python" ]; then
        python3 -m venv "$venv"
    fi
    if ! "$venv/bin/python" -c 'import vtk, numpy' 2>/dev/null; then
        "$venv/bin/pip" install --upgrade pip
        "$venv/bin/pip" install "vtk>=9.7,<9.8" numpy
    fi
    PYTHON="$venv/bin/python"
fi

if [ -z "${TETCAST:-}" ]; then
    for cand in target/release/tetcast target/ci/tetcast; do
        if [ -x "$cand" ]; then TETCAST="$root/$cand"; break; fi
    done
fi
if [ -z "${TETCAST:-}" ]; then
    echo "no tetcast binary: cargo build --release first, or set TETCAST" >&2
    exit 1
fi
export TETCAST
export VTK_DEFAULT_OPENGL_WINDOW=vtkOSOpenGLRenderWindow

out_root="${OUT:-$root/target/peers}"
extra=()
if [ -n "${MAPPERS:-}" ]; then extra+=(--mappers "$MAPPERS"); fi

for set in ${SETS:-cube forebody}; do
    case "$set" in
        cube)     mesh=data/cube.vtu;     cam=data/cam_cube.json; tf=data/tf_cube.json ;;
        forebody) mesh=data/forebody.vtu; cam=data/cam_fb.json;   tf=data/tf_fb.json ;;
        *) echo "unknown set $set (cube, forebody)" >&2; exit 1 ;;
    esac
    for size in ${SIZES:-256x256 512x512}; do
        gpu=()
        if [ -n "${GPU_STATS_DIR:-}" ] && [ -f "$GPU_STATS_DIR/$set-$size.json" ]; then
            gpu=(--gpu-stats "$GPU_STATS_DIR/$set-$size.json")
        fi
        echo "== $set $size"
        "$PYTHON" benches/peers/vtk_peer.py "$mesh" "$cam" "$tf" --size "$size" \
            --frames "${FRAMES:-3}" --tetcast "$TETCAST" --out "$out_root/$set-$size" \
            ${extra[@]+"${extra[@]}"} ${gpu[@]+"${gpu[@]}"}
    done
done
