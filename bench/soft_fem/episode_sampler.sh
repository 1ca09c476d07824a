#!/bin/bash
# Time the 20-s 6-leg reduced episode every few minutes over a session, pausing other jobs meanwhile.
#
# Usage: bash bench/soft_fem/episode_sampler.sh [samples] [minutes_between] [pause_pattern] >> times.log
#   pause_pattern  pgrep -f pattern of jobs to SIGSTOP while timing (default: "coopt run|transfer_eval")
# Each sample: one warm-up episode, then three 20-s episodes under random pressures (the environment of
# bench_reduction.py --stage episode), printed as "HH:MM CPU s1 s2 s3 load L". A shared VM's speed
# drifts; one sample is a point, a session's samples are the distribution.
HERE=$(cd "$(dirname "$0")" && pwd)
N=${1:-10}
GAP=${2:-12}
PAT=${3:-"coopt run|transfer_eval"}
export OMP_NUM_THREADS=1
# The jobs matching PAT, less this script and its ancestors (whose command lines hold PAT when it is
# given as an argument: pkill -f alone would stop the sampler itself).
others() {
  local p=$$ own="$BASHPID"
  while [ "${p:-1}" -gt 1 ]; do own="$own $p"; p=$(ps -o ppid= -p "$p" | tr -d ' '); done
  for q in $(pgrep -f "$PAT"); do case " $own " in *" $q "*) ;; *) echo "$q" ;; esac; done
}
for i in $(seq 1 "$N"); do
  paused=$(others)
  [ -n "$paused" ] && kill -STOP $paused; sleep 2
  python - "$HERE" <<'P'
import datetime, os, sys, time
import numpy as np
sys.path.insert(0, sys.argv[1])
from bench_reduction import episode_env, run_episode
env, rng = episode_env(), np.random.default_rng(0)
run_episode(env, rng)
cpus = []
for _ in range(3):
    c0 = time.process_time()
    run_episode(env, rng)
    cpus.append(time.process_time() - c0)
print(datetime.datetime.now(datetime.timezone.utc).strftime("%H:%M"), "CPU", " ".join(f"{c:.2f}" for c in cpus),
      "load", f"{os.getloadavg()[0]:.2f}", flush=True)
P
  [ -n "$paused" ] && kill -CONT $paused
  [ "$i" -lt "$N" ] && sleep $((GAP * 60))
done
