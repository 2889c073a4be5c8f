#!/usr/bin/env bash
# POLoNet data at scale, one deterministic, resumable command (re-run = resume; same command on
# any machine = the same pairs). Writes $D/{val,test,train}; see polo/assets/polonet/README.md.
#
#   scripts/polonet_data.sh [DATA_DIR] [JOBS]       (defaults: outputs/polonet_data_v6, 2)
#
# The labels and rollouts follow the default search protocol (v8, whose labels are v6's); the
# shipped checkpoints were made with DATAGEN_EXTRA="protocol=v6 ..." and "protocol=v1"
# (polo/assets/polonet/README.md). TRAIN_EPISODES (default 630) sets the train episodes,
# VAL_EPISODES (12) and TEST_EPISODES (110) the others.
#
# val / test: labels on 500 uniform + 100 near-promising cells per pair (denser, so the decision
#   regret of the network and of POLo-R's 150-cell sample is measured against most of the crop);
#   val = 12 episodes (6 houses), test = 110 episodes of the 12 held-out test houses.
# train: 150 uniform + 50 near-promising cells per pair (the paper's density), 630 episodes
#   (every 5th of the split: 315 houses), the on-policy agent mix of conf/runner/datagen.yaml
#   (POLo-R, POLoNet with the shipped checkpoint = a DAgger round, FBE, oracle).
# Extra overrides (e.g. runner.agents.polonet.scorer.checkpoint=... for the next DAgger round)
# go in $DATAGEN_EXTRA.
set -euo pipefail
cd "$(dirname "$0")/.."
D="${1:-outputs/polonet_data_v6}"
JOBS="${2:-2}"
TRAIN_EPISODES="${TRAIN_EPISODES:-630}"
VAL_EPISODES="${VAL_EPISODES:-12}" TEST_EPISODES="${TEST_EPISODES:-110}"
export MUJOCO_GL="${MUJOCO_GL:-egl}" NUMBA_NUM_THREADS=1 OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
case "$D" in /*) ;; *) D="$PWD/$D" ;; esac
dense="runner.label_cells=500 runner.promising_cells=100"
none="runner.splits.train=0 runner.splits.val=0 runner.splits.test=0"
mkdir -p "$D"  # before the jobs: their logs ($D.job<s>.log) go beside it
pids=()
for ((s = 0; s < JOBS; s++)); do
  (
    c="runner=datagen runner.output_dir=$D runner.shard=$s runner.num_shards=$JOBS runner.progress=false ${DATAGEN_EXTRA:-}"
    python run.py $c $none runner.splits.val="$VAL_EPISODES" runner.episode_stride=5 $dense hydra.run.dir="$D/logs/val-$s"
    python run.py $c $none runner.splits.test="$TEST_EPISODES" runner.episode_stride=1 $dense hydra.run.dir="$D/logs/test-$s"
    python run.py $c $none runner.splits.train="$TRAIN_EPISODES" runner.episode_stride=5 hydra.run.dir="$D/logs/train-$s"
  ) > "$D.job$s.log" 2>&1 &
  pids+=($!)
done
for ((s = 0; s < JOBS; s++)); do
  wait "${pids[s]}" || { echo "datagen job $s failed: see $D.job$s.log" >&2; exit 1; }
done
echo "POLoNet data in $D"
