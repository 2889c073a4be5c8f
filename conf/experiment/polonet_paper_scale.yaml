# @package _global_
# POLoNet at paper scale (~20k train pairs; paper: 19,726 train / 1,464 test) on GPUs.
# 1) data, dense labels, fanned out over 32 jobs writing into one directory (~2,000 train
#    episodes x ~10 snapshots; resumable per episode):
#      python run.py -m runner=datagen runner.splits.train=2000 runner.splits.val=100 \
#        runner.splits.test=150 runner.label_stride=1 runner.max_steps=300 runner.snapshot_every=30 \
#        runner.output_dir=$PWD/outputs/polonet_data_paper runner.num_shards=32 \
#        'runner.shard=range(32)' hydra/launcher=submitit_slurm     # or hydra/launcher=joblib
# 2) training (this file): 4 GPUs with DDP, mixed precision, a wider network:
#      python run.py runner=train experiment=polonet_paper_scale
#    ablations: add model=unet_noskip, or data.augment=false
# 3) evaluation: python run.py runner=eval_polonet runner.data_dir=$PWD/outputs/polonet_data_paper
defaults:
  - override /runner: train

model:
  base_channels: 32
  max_channels: 256
  depth: 4

paths:
  polonet_data: ${hydra:runtime.cwd}/outputs/polonet_data_paper

data:
  batch_size: 16           # per GPU
  num_workers: 8           # per GPU
  max_shift: 16

runner:
  accelerator: gpu
  devices: 4
  strategy: ddp
  precision: 16-mixed
  max_epochs: 60
  lr: 1.0e-3
  warmup_steps: 500
  num_threads: 4
