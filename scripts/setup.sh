#!/usr/bin/env bash
# Install POLo on a fresh machine: CPU torch first (so nothing pulls a multi-GB CUDA build), then
# the package. Usage: scripts/setup.sh [--dev]   (--dev adds test, lint and benchmark tools and
# the Optuna sweeper of experiment=tune_polonet)
set -euo pipefail
cd "$(dirname "$0")/.."
PIP="python -m pip"
export PIP_DISABLE_PIP_VERSION_CHECK=1

# open3d (benchmarks, one visibility test) needs Debian's libusb; install it when we can.
if [[ "${1:-}" == "--dev" ]] && command -v apt-get >/dev/null 2>&1 && [[ $(id -u) == 0 ]]; then
  if ! ldconfig -p 2>/dev/null | grep -q libusb-1.0; then
    (apt-get install -y -qq libusb-1.0-0 >/dev/null 2>&1 ||
      (apt-get update -qq >/dev/null 2>&1 && apt-get install -y -qq libusb-1.0-0 >/dev/null 2>&1)) ||
      echo "warning: could not install libusb-1.0-0; open3d tests will be skipped" >&2
  fi
fi

if ! python -c "import torch" >/dev/null 2>&1; then
  if command -v nvidia-smi >/dev/null 2>&1; then
    $PIP install -q "torch>=2.2"          # a GPU machine: the default (CUDA) build
  else
    $PIP install -q "torch==2.13.0"       # CPU build
  fi
fi
if [[ "${1:-}" == "--dev" ]]; then
  $PIP install -q -e ".[dev,bench,tune]"
else
  $PIP install -q -e .
fi
