#!/bin/bash
# Measures the viewer's responsiveness targets (issue 12) on this machine: the forebody
# in a 1280x800 window under Xvfb, a 5 s drag with motion every 10 ms (a mouse reports
# at 60-125 Hz; one xdotool process, since a process per move managed only ~34 Hz and
# so capped the UI rate at the input rate), then idle. From the viewer's --log-frames
# lines it prints the UI frames a second while dragging, the previews a second, and the
# time from the last input to the first full-quality frame; then the CLI's frame time
# for the same image size. Needs Xvfb and xdotool (apt-get install xvfb xdotool).
#
# usage: scripts/measure_viewer.sh [VIEWER] [TETCAST]   (default: target/release/...)
set -euo pipefail
cd "$(dirname "$0")/.."
VIEWER=$(realpath "${1:-target/release/tetcast-viewer}")
TETCAST=$(realpath "${2:-target/release/tetcast}")
for tool in Xvfb xdotool; do
  command -v $tool >/dev/null || { echo "$tool is missing: apt-get install xvfb xdotool" >&2; exit 1; }
done
export XDG_RUNTIME_DIR=${XDG_RUNTIME_DIR:-/tmp/xdg-$(id -u)}
mkdir -p -m 0700 "$XDG_RUNTIME_DIR"
LOG=$(mktemp)
Xvfb :97 -screen 0 1280x800x24 >/dev/null 2>&1 &
XPID=$!
trap 'kill $XPID 2>/dev/null || true' EXIT
sleep 2
DISPLAY=:97 "$VIEWER" data/forebody.vtu --camera data/cam_fb.json --tf data/tf_fb.json \
  --log-frames 2> "$LOG" &
VPID=$!
sleep 30  # open, build the renderer, first full-quality frame
export DISPLAY=:97
xdotool mousemove 800 400 mousedown 1
xdotool $(for i in $(seq 500); do echo "mousemove_relative -- 1 0 sleep 0.01"; done)
xdotool mouseup 1
sleep 8
kill $VPID
python3 - "$LOG" <<'PY'
import re, sys
lines = [l.split(None, 1) for l in open(sys.argv[1]) if re.match(r'^\d+\.\d+ ', l)]
lines = [(float(t), s.strip()) for t, s in lines]
inputs = [t for t, s in lines if s == 'input']
if not inputs:
    sys.exit("no input reached the viewer")
t0, t1 = inputs[0], inputs[-1]
ui = [t for t, s in lines if s.startswith('ui ') and t0 <= t <= t1]
previews = [t for t, s in lines if 'preview=true' in s and t0 <= t <= t1]
print(f"drag {t1 - t0:.2f} s: UI {(len(ui) - 1) / (t1 - t0):.1f} frames/s, "
      f"{len(previews) / (t1 - t0):.1f} previews/s")
full = [(t, s) for t, s in lines if 'preview=false' in s and t > t1]
if full:
    print(f"full quality {full[0][0] - t1:.2f} s after the last input ({full[0][1]})")
size = full[0][1].split()[2] if full else "962x800"
print(f"CLI frame at {size}:")
PY
SIZE=$(grep -o 'preview=false [0-9]*x[0-9]*' "$LOG" | tail -1 | cut -d' ' -f2)
"$TETCAST" render data/forebody.vtu --camera data/cam_fb.json --tf data/tf_fb.json \
  --size "${SIZE:-962x800}" --repeat 5 -o "$(mktemp --suffix .png)" | tail -1
rm -f "$LOG"
