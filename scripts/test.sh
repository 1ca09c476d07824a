#!/usr/bin/env bash
# The test suite: the core's tests and every plugin's own tests.
set -euo pipefail
cd "$(dirname "$0")/.."
export MUJOCO_GL=${MUJOCO_GL:-osmesa} PYOPENGL_PLATFORM=${PYOPENGL_PLATFORM:-osmesa}
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-1} MPLBACKEND=Agg
paths=(tests examples/*/tests)
export PYTHONPATH="$PWD/examples/coopt-pendulum-example${PYTHONPATH:+:$PYTHONPATH}"
for p in plugins/*/tests; do [ -d "$p" ] && paths+=("$p"); done
# The core stays lint- and type-clean.
.venv/bin/ruff check coopt_core tests examples
.venv/bin/mypy coopt_core --no-error-summary
# One worker per logical CPU (pytest-xdist): the suite is mostly single-threaded processes. `-n 0` (or
# COOPT_TEST_WORKERS=0) runs it in one process, e.g. to debug with pdb. The 15 slowest tests are listed
# at the end, to keep CI's time in view.
exec .venv/bin/python -m pytest -n "${COOPT_TEST_WORKERS:-logical}" --durations=15 "${paths[@]}" "$@"
