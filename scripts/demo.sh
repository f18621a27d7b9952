#!/usr/bin/env bash
# The built-in demo, from a fresh Debian 12 machine: set-up, build, then render the demo
# meshes shipped in data/ with their cameras and transfer functions to PNG (and report
# what the forebody mesh holds).
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/setup.sh
# tetcast (with MPI) and the viewer, tetcast-viewer, in one build.
cargo build --profile ci --features tetcast/mpi -p tetcast -p tetcast-viewer --bins
tetcast=target/ci/tetcast
mkdir -p demo-output
"$tetcast" info data/forebody.vtu
"$tetcast" render data/forebody.vtu --tf data/tf_fb.json --camera data/cam_fb.json \
  --size 512x512 -o demo-output/forebody.png --stats demo-output/forebody-stats.json
"$tetcast" render data/cube.vtu --tf data/tf_cube.json --camera data/cam_cube.json \
  --size 512x512 -o demo-output/cube.png
echo "demo images in demo-output/"
echo "interactive viewer: $tetcast view data/forebody.vtu (or target/ci/tetcast-viewer)"
