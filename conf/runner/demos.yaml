# Expert demonstrations for the RL baseline: FBE and POLo-R on train episodes, recorded in the RL
# policy's observation (the ObsSpec of runner=train_rl) with the expert's action at every step.
# One file per (expert, episode) under <run dir>/demos/; summary.json. Same command = resume.
#   nice -n 10 python run.py runner=demos runner.episodes=20 runner.max_steps=500
defaults:
  - /agent@agents.fbe: fbe
  - /agent@agents.polo_r: polo_r
  - /runner@_global_.train_rl: train_rl  # not run: the source of the RL observation settings
  - _self_

_target_: runners.demos.DemosRunner
sim: ${sim}
detector: ${detector}
mapper: ${mapper}
experts: [fbe, polo_r]     # keys of agents (non-privileged agents only)
output_dir: ${hydra:runtime.output_dir}
episodes: 20               # the first N train episodes; every expert runs each
shard: 0                   # run episodes i with i % num_shards == shard
num_shards: 1
max_steps: 500             # expert rollout limit
checked_distance: 1.5      # m, coverage metric of the episode loop (not stored)
obs_width: ${train_rl.obs_width}        # the RL policy's observation, as runner=train_rl builds it
obs_height: ${train_rl.obs_height}
obs_max_steps: ${train_rl.max_steps}    # the step fraction is relative to the training horizon
obs_prev_action: ${train_rl.obs_prev_action}
obs_receptacle: ${train_rl.obs_receptacle}
driver: null               # a runner=train_rl policy zip: it drives, the experts label (DAgger)
driver_mix: 0.0            # with a driver: probability that a step executes the expert's action
start: episode             # episode | near_goal: the same episodes restarted near their goal
near_goal_distance: [1.0, 4.0]   # m of geodesic to the success region, with start=near_goal
step_offset_max: 0         # recorded step count starts at a per-episode draw in [0, this]
replay_from: null          # a demos/ dir: re-render its files in this observation (no experts run)
progress: true
seed: ${seed}
