#!/bin/bash
# N-LIMB vs the random-design baseline on Flat, default budget (200k env steps each), seed 0.
# Usage: bash bench/grammar/nlimb_vs_random.sh [workdir]   (run directories go under workdir/runs)
# Measured result: docs/grammar_results.md.
set -e
export MUJOCO_GL=${MUJOCO_GL:-osmesa} OMP_NUM_THREADS=1
mkdir -p "${1:-/tmp/nlimb_bench}" && cd "${1:-/tmp/nlimb_bench}"
coopt run +space=hexapod_grammar +sim=mujoco seed=0 2>&1 | tee nlimb.log
coopt run +space=hexapod_grammar +sim=mujoco +algorithm=random_search seed=0 2>&1 | tee random.log
