#!/bin/bash
# N-LIMB vs the random-design baseline on Flat at equal budget, one core each, side by side, then the
# universal controller's generalization over training (thesis figures 4.5 and 4.6).
#
# Usage: bash bench/grammar/nlimb_vs_random.sh [workdir] [env_steps] [seed] [mode_percent] [methods]
#   workdir       run directories nlimb/ and random/ go here (default /tmp/nlimb_bench)
#   env_steps     budget of each method (default 1000000: about 30 minutes on 2 cores, both at once)
#   mode_percent  share of N-LIMB's budget spent on the final phase at the mode (default 10)
#   methods       "nlimb random" (default), or one of them alone, or "random2": the baseline as two
#                 halves side by side (10 designs each, seeds SEED and SEED+1; random/ and random_b/),
#                 for when N-LIMB already ran and both cores are free
# N-LIMB: warm-up 10% of the budget (the thesis: 100M of 1B), then the design distribution is
# trained until the final phase on the mode; random: 20 uniform designs, each with its own
# controller trained on 1/20 of the budget. The figure-4.6 step runs when both runs are there.
# Measured result: docs/grammar_results.md.
set -e
HERE=$(cd "$(dirname "$0")" && pwd)
WORK=${1:-/tmp/nlimb_bench}
STEPS=${2:-1000000}
SEED=${3:-0}
MODE_PERCENT=${4:-10}
METHODS=${5:-nlimb random}
export MUJOCO_GL=${MUJOCO_GL:-osmesa} OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
mkdir -p "$WORK" && cd "$WORK"
COMMON="+space=hexapod_grammar +sim=mujoco seed=$SEED threads=1 progress=false"
PIDS=()
if [[ " $METHODS " == *" nlimb "* ]]; then
    /usr/bin/time -v coopt run $COMMON hydra.run.dir=nlimb \
        algorithm.total_steps=$STEPS algorithm.warmup_steps=$((STEPS / 10)) \
        algorithm.mode_steps=$((STEPS * MODE_PERCENT / 100)) \
        'keep_checkpoints=[0.05,0.1,0.3,0.6,0.9]' > nlimb.log 2>&1 &
    PIDS+=($!)
fi
if [[ " $METHODS " == *" random "* ]]; then
    /usr/bin/time -v coopt run $COMMON hydra.run.dir=random +algorithm=random_search \
        algorithm.total_steps=$STEPS algorithm.num_designs=20 > random.log 2>&1 &
    PIDS+=($!)
fi
if [[ " $METHODS " == *" random2 "* ]]; then
    for half in 0 1; do
        /usr/bin/time -v coopt run +space=hexapod_grammar +sim=mujoco seed=$((SEED + half)) threads=1 \
            progress=false hydra.run.dir=random$([[ $half == 1 ]] && echo _b) +algorithm=random_search \
            algorithm.total_steps=$((STEPS / 2)) algorithm.num_designs=10 > random$half.log 2>&1 &
        PIDS+=($!)
    done
fi
for pid in "${PIDS[@]}"; do wait "$pid"; done
tail -n 3 ./*.log
if [[ -d nlimb && -d random ]]; then
    python "$HERE/generalization.py" nlimb random $([[ -d random_b ]] && echo random_b) | tee generalization.log
fi
