#!/usr/bin/env bash
# The built-in demo, from a fresh Debian 12 machine: set-up, build, then load the demo
# meshes shipped in data/ and report what they hold. (Rendering arrives with the
# renderer issues; until then the demo is the loader's and topology's report.)
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/setup.sh
cargo build --profile ci --bin tetcast
tetcast=target/ci/tetcast
"$tetcast" info data/forebody.vtu
"$tetcast" generate cavity --cells 12 -o target/demo-cavity.vtu
"$tetcast" info target/demo-cavity.vtu
