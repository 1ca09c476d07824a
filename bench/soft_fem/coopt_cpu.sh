#!/bin/bash
# CPU-scale soft-crawler co-optimization (SAC + Gibbs, thesis algorithm 3) on both cores, then the
# learned top designs against the tuned expert baseline (thesis figures 5.5-5.7).
#
# Usage: bash bench/soft_fem/coopt_cpu.sh [workdir] [env_steps] [seed]
#   env_steps  default 80000 (8% of the thesis's 1M; estimated at 2-3 h on 2 cores: a 20-s episode of
#              a reduced crawler costs 3-5 s of CPU, and the batch steps on both cores)
# The Gibbs schedule is the thesis's, scaled to the budget: uniform for the first 20%, entropy down to
# 0 by 95%. Writes WORK/coopt (the run: plots/weighted_returns.png, designs/best/gait.mp4, ...),
# WORK/expert (the phase sweep) and WORK/top_designs.json (each top design's deterministic distance).
set -e
HERE=$(cd "$(dirname "$0")" && pwd)
WORK=${1:-/tmp/soft_coopt_bench}
STEPS=${2:-80000}
SEED=${3:-0}
export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
mkdir -p "$WORK" && cd "$WORK"
/usr/bin/time -v coopt run +space=soft_crawler seed=$SEED progress=false hydra.run.dir=coopt \
    algorithm.total_steps=$STEPS algorithm.designs_per_iter=16 algorithm.steps_per_iter=320 \
    distribution.decay_start=$((STEPS / 5)) distribution.decay_end=$((STEPS * 95 / 100)) \
    trainer.learning_starts=$((STEPS / 10)) trainer.batch_size=512 > coopt.log 2>&1
coopt run +space=soft_crawler +algorithm=expert_gait progress=false hydra.run.dir=expert > expert.log 2>&1
python "$HERE/eval_top_designs.py" coopt expert | tee top_designs.log
