#!/usr/bin/env bash
# Sets up coopt in ./.venv: system packages for headless rendering, torch (CPU build), the core and
# every built-in plugin (editable). Safe to run again.
set -euo pipefail
cd "$(dirname "$0")/.."

if command -v apt-get >/dev/null 2>&1 && [ "$(id -u)" = 0 ]; then
  if ! dpkg -s libosmesa6 >/dev/null 2>&1 || ! command -v ffmpeg >/dev/null 2>&1; then
    apt-get update -qq >/dev/null
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libosmesa6 ffmpeg >/dev/null
  fi
  # headless Chromium, for the test that opens report.html in a browser; optional (the test is skipped without it)
  if ! command -v chromium >/dev/null 2>&1; then
    { apt-get update -qq >/dev/null && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null; } \
      2>/dev/null || echo "setup: chromium was not installed; tests/test_report_html.py will be skipped" >&2
  fi
fi

PY=${PYTHON:-python3}
[ -x .venv/bin/python ] || "$PY" -m venv .venv
.venv/bin/python -m pip install -q --upgrade pip >/dev/null
# torch first, pinned: an unpinned torch would pull a multi-GB CUDA build.
.venv/bin/python -c "import torch" 2>/dev/null || .venv/bin/python -m pip install -q "torch==2.13.0" 2>&1 \
  | grep -v "^WARNING: Location" || true

# Built-in plugins install exactly like third-party ones; order does not matter within one pip call.
plugins=()
for p in plugins/*/; do
  [ -f "$p/pyproject.toml" ] && plugins+=(-e "${p%/}[test]")
done
.venv/bin/python -m pip install -q -e ".[test,cluster]" "${plugins[@]}" 2>&1 | grep -v -E "^(WARNING: Location|  )" || true
.venv/bin/python -c "import coopt_core" # fail loudly if the install did not work
