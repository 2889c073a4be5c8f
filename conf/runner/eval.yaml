# Evaluate an agent on N episodes; writes episodes.jsonl + summary.json into the run dir.
_target_: runners.eval.EvalRunner
sim: ${sim}
detector: ${detector}
mapper: ${mapper}
agent: ${agent}
recorder: ${recorder}
logger: ${logger}
output_dir: ${hydra:runtime.output_dir}
split: val          # train | val | test
episodes: 10        # number of episodes of the split (null = all)
shard: 0            # run episodes i with i % num_shards == shard
num_shards: 1
max_steps: null     # null = the simulator's limit (1250)
checked_distance: 1.5  # m, CP/D: a promising cell is checked once seen within this distance
progress: true      # tqdm progress bar
accept_code_change: false  # true: resume a run dir whose episodes came from other code
seed_records: null  # records (.jsonl[.gz]) an empty run dir starts from (this config's episodes only)
trace: false        # true: a step trace per episode in <run dir>/traces/ (goal selections, realised gain)
seed: ${seed}
labels:
  agent: ${agent.name}
  beta: ${oc.select:agent.beta,null}
  detector: ${hydra:runtime.choices.detector}
