#!/usr/bin/env bash
# Runs a command inside Reel's project environment, creating it first when needed.
#
#   pipeline/bootstrap.sh cargo run --release -p pipeline -- demo
#
# The environment is a project-local virtual environment, .venv, holding usd-core, numpy and the
# official OpenEXR bindings (usd_bridge/requirements.txt). It is (re)built when missing or when the
# requirements change. PYO3_PYTHON points pyo3 at the venv's interpreter so the bridge links the
# same libpython it later loads; REEL_VENV tells the embedded interpreter where usd-core lives.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="$root/.venv"
req="$root/usd_bridge/requirements.txt"
stamp="$venv/.reel-requirements"
python="${REEL_BOOTSTRAP_PYTHON:-python3}"

if [ ! -x "$venv/bin/python" ] || ! cmp -s "$req" "$stamp"; then
  echo "reel: setting up $venv (usd-core, numpy, OpenEXR) ..." >&2
  "$python" -m venv "$venv"
  "$venv/bin/python" -m pip install --disable-pip-version-check -q -r "$req"
  cp "$req" "$stamp"
fi

export PYO3_PYTHON="$venv/bin/python"
export REEL_VENV="$venv"
export REEL_PYTHON="$venv/bin/python"
cd "$root"
exec "$@"
