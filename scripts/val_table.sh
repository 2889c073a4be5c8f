#!/usr/bin/env bash
# Validation table of the non-learned agents (issue 4) and POLoNet beta 1/3/5 (issue 6):
# 50 val episodes per row, both detectors for the map-based baselines, two parallel jobs.
# Resumable: re-running skips finished episodes. Table: outputs/val50/table.{md,csv}, curves.png.
#   bash scripts/val_table.sh [episodes] [exact_episodes]
set -euo pipefail
cd "$(dirname "$0")/.."
N=${1:-50}
NX=${2:-$N}
export MUJOCO_GL=egl NUMBA_NUM_THREADS=1 OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
common=(runner.split=val runner.progress=false hydra/launcher=joblib hydra.launcher.n_jobs=2
        hydra.sweep.dir=outputs/val50)
python run.py -m agent=polo_r,max_prob,max_coverage,polo_2d,fbe detector=detic_like,gt \
  runner.episodes="$N" "${common[@]}"
python run.py -m agent=polonet agent.beta=1,3,5 detector=detic_like runner.episodes="$N" "${common[@]}"
python run.py -m agent=polo_exact detector=gt,detic_like runner.episodes="$NX" \
  runner.num_shards=2 'runner.shard=0,1' "${common[@]}"
