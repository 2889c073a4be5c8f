# POLoNet data pairs: rollouts of a mix of agents in the simulator's train (val, test) houses;
# every snapshot_every steps the map crop around the robot is labelled by exact POLo.
# Same command = resume. Shard over jobs: runner.shard=i runner.num_shards=n (same output_dir).
#   nice -n 10 python run.py runner=datagen
defaults:
  - /scorer@scorer: polo
  - /agent@agents.polo_r: polo_r
  - /agent@agents.polonet: polonet
  - /agent@agents.fbe: fbe
  - /agent@agents.oracle: oracle
  - _self_

_target_: runners.datagen.DatagenRunner
sim: ${sim}
detector: ${detector}
mapper: ${mapper}
output_dir: ${paths.polonet_data}  # shared by all shard jobs; = data.data_dir
splits:                    # episodes per split (splits use disjoint houses)
  train: 40
  val: 4
  test: 8
episode_stride: 5          # every 5th episode of the split: more houses (10 episodes per house)
snapshot_every: 20         # steps between snapshots (first at step 0)
max_steps: 500             # rollout length (episodes STOP earlier when the agent thinks it found the goal)
label_stride: 2            # label every 2nd navigable cell along y and x (1 = dense)
label_cells: 150           # label this many uniformly drawn navigable cells (paper: 150; null = the
                           # label_stride lattice)
promising_cells: 50        # + up to this many cells near promising voxels (p >= scorer.delta)
promising_radius: 2.0      # m around promising columns
min_labels: 16             # skip snapshots with fewer labelled cells
size: 192                  # crop side, cells of 10 cm
shard: 0
num_shards: 1
shard_size: 64             # pairs per compressed shard
progress: true
seed: ${seed}
# on-policy mix: the states the POLo agents visit. polonet drives with the current checkpoint
# (runner.agents.polonet.scorer.checkpoint): its own states labelled exactly = a DAgger round
agent_cycle: [polo_r, polonet, polo_r, polonet, fbe, oracle]
