#!/usr/bin/env bash
# The whole test suite, from a fresh Debian 12 machine: set-up, then every test of the
# workspace with every feature (MPI included) in the optimised `ci` profile.
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/setup.sh

if cargo nextest --version >/dev/null 2>&1; then
  cargo nextest run --workspace --all-features --cargo-profile ci --no-fail-fast
else
  cargo test --workspace --all-features --profile ci --no-fail-fast
fi
