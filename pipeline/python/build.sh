#!/usr/bin/env bash
# Builds the `reel` Python module into the project venv (`import reel`): maturin develop. It shares
# the main workspace's target folder: crates built with the same features and profile (renderer,
# exr, rayon, ...) are reused, and the ones that differ (pyo3 with `extension-module`, and what
# depends on it) get their own artifacts beside the main build's, so neither build invalidates the
# other (see Cargo.toml beside this file). Incremental after the first run. Run it through
# pipeline/bootstrap.sh, or with REEL_VENV set.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
venv="${REEL_VENV:-$root/.venv}"
export VIRTUAL_ENV="$venv"
export PYO3_PYTHON="$venv/bin/python"
export CARGO_TARGET_DIR="$root/target"
exec "$venv/bin/maturin" develop --quiet --manifest-path "$root/pipeline/python/Cargo.toml" "$@"
