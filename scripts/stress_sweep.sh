#!/usr/bin/env bash
# The stress sweep of issue 9 (not in CI: hours on a 2-core machine): the reported view
# of the forebody and three other axis views at every square size from 64² to 1024²,
# judged without the f64 reference renderer (src/stress/sweep.rs):
# - every size: the faces the march's Plücker signs enter must all be proposed by the
#   GPU's raster and by the CPU twin's, and their number must equal the f64 count of
#   boundary faces entered, away from edges;
# - every MARCH_EVERY-th size (and the last): the GPU image under constant τ against
#   1 − exp(−τL), L the f64 chord.
# Usage: scripts/stress_sweep.sh [VIEWS] [SIZES] [MARCH_EVERY]
#   defaults: all 64..1024 16. Writes stress-sweep.json and stress-sweep.txt; exits
#   non-zero if a size fails.
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/setup.sh
views=${1:-all}
sizes=${2:-64..1024}
every=${3:-16}
cargo build --profile ci --bin tetcast --features mpi
target/ci/tetcast stress --sweep "$views" --sizes "$sizes" --march-every "$every" \
  --json stress-sweep.json | tee stress-sweep.txt
