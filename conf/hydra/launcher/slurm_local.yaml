# The Slurm launcher's local twin: the same plugin (submitit) and per-job resources as slurm.yaml,
# with the jobs run as processes of this machine by submitit's local executor (no Slurm). Check a
# sharded sweep end to end before submitting it to a cluster:
#   python run.py -m +row=fbe runner.episodes=2 'runner.shard=range(2)' runner.num_shards=2 \
#     hydra/launcher=slurm_local
# Every job starts at once (there is no array_parallelism here): keep such sweeps small.
defaults:
  - submitit_local
  - _self_

timeout_min: 240         # per job, as on the cluster
cpus_per_task: 2
mem_gb: 8
gpus_per_node: 0
