#!/bin/bash
# Co-optimization against the default design (and, optionally, the per-design searches) on the
# Roboschool Hopper, level ground, at one budget and several seeds: one core per run, PARALLEL runs
# (default 2) at a time from a queue, so both cores stay busy.
#   bash bench/rl/hopper_coopt_vs_default.sh OUT_DIR [STEPS=6000000] [SEEDS="0 1 2"] [OVERRIDE ...]
#   METHODS="random_search bayesopt" bash bench/rl/hopper_coopt_vs_default.sh OUT_DIR ...
#   coopt compare OUT_DIR/*_s*                   (the table)
# Co-optimization: GMM lr 0.3, the distribution frozen for the first 20% of the budget (until the shared
# controller hops), a component pruned every STEPS/25, the last 50% on the mode (docs/rl_results.md:
# at 6M it beats the default design on every seed). random_search / bayesopt: 10 designs, each its own
# controller for STEPS/10. OVERRIDEs (e.g. trainer.target_kl=0.02, algorithm.mode_steps=1500000) go to
# every run and win.
set -euo pipefail
OUT=$(realpath -m "${1:-runs/hopper_coopt_vs_default}")
STEPS=${2:-6000000}
SEEDS=${3:-0 1 2}
METHODS=${METHODS:-coopt fixed_design}
PARALLEL=${PARALLEL:-2}
shift $(( $# < 3 ? $# : 3 ))
mkdir -p "$OUT"
export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 MUJOCO_GL=${MUJOCO_GL:-osmesa}
COMMON="+space=hopper threads=1 progress=false algorithm.total_steps=$STEPS"
EXTRA="$*"  # last, so they win over the settings below
declare -A ARGS=(
  [coopt]="+algorithm=coopt algorithm.warmup_steps=$((STEPS / 5)) algorithm.mode_steps=$((STEPS / 2)) distribution.prune_every=$((STEPS / 25)) distribution.lr=0.3"
  [fixed_design]="+algorithm=fixed_design"
  [random_search]="+algorithm=random_search algorithm.num_designs=10"
  [bayesopt]="+algorithm=bayesopt algorithm.num_designs=10"
)
JOBS="$OUT/jobs_${METHODS// /_}.txt"  # one queue file per METHODS, so two invocations can share OUT
: > "$JOBS"
for s in $SEEDS; do
  for m in $METHODS; do
    echo "coopt run $COMMON ${ARGS[$m]} $EXTRA seed=$s hydra.run.dir=$OUT/${m}_s$s > $OUT/${m}_s$s.log 2>&1" >> "$JOBS"
  done
done
tr '\n' '\0' < "$JOBS" | xargs -0 -P "$PARALLEL" -I{} bash -c "{}"
coopt compare "$OUT"/*_s* --out "$OUT"
