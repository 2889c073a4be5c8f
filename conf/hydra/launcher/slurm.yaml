# Slurm cluster through submitit: one Slurm array task per job. Choose with
#   python run.py experiment=paper_table hydra/launcher=slurm hydra.launcher.partition=<name>
# Eval jobs are CPU-bound (MuJoCo rendering, mapping, scoring) and single-GPU at most (POLoNet);
# fan a slow row out with runner.shard / runner.num_shards rather than raising timeout_min.
# Every job resumes from its episodes.jsonl, so a timed-out or pre-empted array can be resubmitted
# with the same command. Try a sweep on this machine first with hydra/launcher=slurm_local.
defaults:
  - submitit_slurm
  - _self_

partition: null          # your cluster's partition (sbatch --partition)
account: null            # sbatch --account, where the cluster wants one
qos: null
timeout_min: 240         # per job; 200 episodes of the slower POLo agents need a few shards
cpus_per_task: 2
mem_gb: 8
gpus_per_node: 0         # 1 for POLoNet rows if you want the U-Net on a GPU (agent scorer device)
tasks_per_node: 1
nodes: 1
array_parallelism: 64    # most jobs running at once
max_num_timeout: 3       # resubmit a job that hit the time limit (results resume per episode)
setup:                   # run in the sbatch script before the job starts
  - export MUJOCO_GL=egl
