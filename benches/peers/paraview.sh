#!/usr/bin/env bash
# ParaView side by side with tetcast (see README.md here). Not part of CI.
#
#   benches/peers/paraview.sh                       # cube and forebody at 512², np 1 2 4
#   SIZES="256x256 512x512" NPS="1 2" benches/peers/paraview.sh
#
# For each set, size and np: ParaView 5.11's pvbatch (Debian's OpenMPI build, under
# mpiexec.openmpi, in an Xvfb) renders with its projected-tetrahedra and Bunyk ray-cast
# unstructured volume mappers (paraview_peer.py); tetcast renders the same frame with
# --partitions NP in one process and under MPICH's mpiexec with NP ranks; every image is
# compared with tetcast's f64 reference, ParaView's with its own np = 1 image too.
#
# Environment:
#   TETCAST   tetcast binary (default: a private copy of target/ci/tetcast, made at the
#             start, since that file is rebuilt by others while this runs)
#   SIZES     space-separated WxH list (default "512x512")
#   SETS      space-separated data sets from {cube, forebody} (default both)
#   NPS       rank counts (default "1 2 4")
#   FRAMES    timed ParaView frames after a warm-up, and tetcast's --repeat (default 3)
#   MAPPERS   comma list for paraview_peer.py --mappers (default projected,raycast)
#   OUT       output root (default target/peers/paraview); one folder per set and size
#   PIXEL_MAP none (default) or full: paraview_peer.py --pixel-map (ray caster only)
#   PV_TIMEOUT  seconds one pvbatch run may take before it is killed (default 1800)
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
cd "$root"

as_root() { if [ "$(id -u)" = 0 ]; then "$@"; else sudo "$@"; fi; }

# Debian's ParaView (5.11, OpenMPI build); it brings OpenMPI's launcher.
if ! command -v pvbatch >/dev/null || ! command -v mpiexec.openmpi >/dev/null; then
    as_root apt-get install -y paraview || { as_root apt-get update && as_root apt-get install -y paraview; }
fi
if ! command -v Xvfb >/dev/null; then
    as_root apt-get install -y xvfb || { as_root apt-get update && as_root apt-get install -y xvfb; }
fi
if ! command -v mpiexec.mpich >/dev/null; then
    as_root apt-get install -y mpich || { as_root apt-get update && as_root apt-get install -y mpich; }
fi
# Installing paraview makes OpenMPI the system's `mpiexec` and `mpicc` (Debian's
# alternatives); tetcast links MPICH and its tests and build call those names, so give
# them back to MPICH. This script names both launchers explicitly.
if [ -x /usr/bin/mpirun.mpich ]; then
    as_root update-alternatives --set mpirun /usr/bin/mpirun.mpich >/dev/null || true
fi
if [ -x /usr/bin/mpicc.mpich ]; then
    as_root update-alternatives --set mpi /usr/bin/mpicc.mpich >/dev/null || true
fi

# OpenMPI's launcher, by name: MPICH's mpiexec is on PATH too (and may be `mpiexec`).
ompi=""
for cand in mpiexec.openmpi mpirun.openmpi; do
    if command -v "$cand" >/dev/null; then ompi="$cand"; break; fi
done
[ -n "$ompi" ] || { echo "no OpenMPI launcher (mpiexec.openmpi / mpirun.openmpi)" >&2; exit 1; }
ompi_flags=()
if [ "$(id -u)" = 0 ]; then ompi_flags=(--allow-run-as-root --oversubscribe); else ompi_flags=(--oversubscribe); fi

work="$(mktemp -d /tmp/pvpeer.XXXXXX)"
xvfb_pid=""
cleanup() {
    if [ -n "$xvfb_pid" ]; then kill "$xvfb_pid" 2>/dev/null || true; wait "$xvfb_pid" 2>/dev/null || true; fi
    rm -rf "$work"
}
trap cleanup EXIT
trap 'exit 130' INT TERM

if [ -z "${TETCAST:-}" ]; then
    [ -x target/ci/tetcast ] || { echo "no target/ci/tetcast: scripts/test.sh builds it, or set TETCAST" >&2; exit 1; }
    cp target/ci/tetcast "$work/tetcast"
    TETCAST="$work/tetcast"
fi
TETCAST="$(cd "$(dirname "$TETCAST")" && pwd)/$(basename "$TETCAST")"

# A free display number, then Xvfb with -noreset (pvbatch opens and closes the display per
# rank; without -noreset the server resets when the last client leaves).
disp=97
while [ -e "/tmp/.X$disp-lock" ] || [ -e "/tmp/.X11-unix/X$disp" ]; do disp=$((disp + 1)); done
Xvfb ":$disp" -noreset -screen 0 1024x768x24 >"$work/xvfb.log" 2>&1 &
xvfb_pid=$!
for _ in $(seq 50); do [ -e "/tmp/.X11-unix/X$disp" ] && break; sleep 0.1; done
[ -e "/tmp/.X11-unix/X$disp" ] || { echo "Xvfb :$disp did not start:" >&2; cat "$work/xvfb.log" >&2; exit 1; }
export DISPLAY=":$disp"

frames="${FRAMES:-3}"
nps="${NPS:-1 2 4}"
out_root="${OUT:-$root/target/peers/paraview}"
mappers=()
if [ -n "${MAPPERS:-}" ]; then mappers=(--mappers "$MAPPERS"); fi
mappers+=(--pixel-map "${PIXEL_MAP:-none}")
peer="$root/benches/peers/paraview_peer.py"
# shellcheck disable=SC2086
first_np="$(set -- $nps; echo "$1")"
[ "$first_np" = 1 ] || echo "note: NPS does not start with 1: no 'against np = 1' column" >&2

cpu="$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2- | sed 's/^ *//')"
echo "ParaView $(dpkg-query -W -f='${Version}' paraview 2>/dev/null || echo '?'), $ompi, tetcast $TETCAST"
echo "CPU: $cpu, $(nproc) cores, load average $(cut -d' ' -f1-3 /proc/loadavg)"

table="$work/table.md"
: >"$table"
for set in ${SETS:-cube forebody}; do
    case "$set" in
        cube)     mesh=data/cube.vtu;     cam=data/cam_cube.json; tf=data/tf_cube.json ;;
        forebody) mesh=data/forebody.vtu; cam=data/cam_fb.json;   tf=data/tf_fb.json ;;
        *) echo "unknown set $set (cube, forebody)" >&2; exit 1 ;;
    esac
    for size in ${SIZES:-512x512}; do
        out="$out_root/$set-$size"
        rm -rf "$out"
        mkdir -p "$out"
        echo "== $set $size"
        echo "+ tetcast reference (cpu, f64)"
        "$TETCAST" render "$mesh" --backend cpu --camera "$cam" --tf "$tf" --size "$size" \
            -o "$out/ref.exr" --stats "$out/ref.json"
        for np in $nps; do
            echo "+ ParaView np $np"
            timeout "${PV_TIMEOUT:-1800}" "$ompi" "${ompi_flags[@]}" -n "$np" \
                pvbatch --symmetric "$peer" "$root/$mesh" "$root/$cam" "$root/$tf" \
                --size "$size" --frames "$frames" --out "$out" ${mappers[@]+"${mappers[@]}"} || true
            [ -f "$out/pv_np$np.json" ] || { echo "pvbatch at np $np wrote no pv_np$np.json" >&2; exit 1; }
            echo "+ tetcast --partitions $np"
            "$TETCAST" render "$mesh" --camera "$cam" --tf "$tf" --size "$size" --partitions "$np" \
                --repeat "$frames" --stats "$out/tc_part_np$np.json" -o "$out/tc_part_np$np.exr"
            echo "+ mpiexec.mpich -n $np tetcast"
            mpiexec.mpich -n "$np" "$TETCAST" render "$mesh" --camera "$cam" --tf "$tf" \
                --size "$size" --repeat "$frames" --stats "$out/tc_mpi_np$np.json" \
                -o "$out/tc_mpi_np$np.exr"
        done
        # shellcheck disable=SC2086
        python3 "$peer" --summarize "$out" "$TETCAST" $nps | tee -a "$table"
        echo "wrote $out/summary.json"
    done
done

echo
echo "ParaView frame s = median of $frames frames after a warm-up (Render() on rank 0); dB / max:"
echo "PSNR over premultiplied RGBA (peak 1) / max abs error in 8-bit codes; tetcast s = its"
echo "GPU frame (seconds.frame, median of $frames) with --partitions NP / under mpiexec.mpich -n NP."
echo
echo "| set | np | mapper | ParaView s | vs reference dB / max | vs ParaView np 1 dB / max | tetcast partitions s | tetcast MPI s | / partitions | / MPI |"
echo "|---|---|---|---|---|---|---|---|---|---|"
grep '^|' "$table" || true
grep '^#' "$table" | sed 's/^# *//' || true
