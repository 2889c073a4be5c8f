# Train POLoNet (Lightning) on datagen pairs; exports <run dir>/polonet.pt (+ export_path).
# Same command = resume from <run dir>/checkpoints/last.ckpt.
#   nice -n 10 python run.py runner=train                        # default (CPU) scale
#   python run.py runner=train model=unet_noskip                 # ablation: w/o skip connections
#   python run.py runner=train data.augment=false                # ablation: w/o augmentation
#   python run.py runner=train runner.accelerator=gpu runner.devices=4 runner.strategy=ddp
defaults:
  - /model@_global_.model: unet
  - /data@_global_.data: polonet
  - _self_

_target_: runners.train.TrainRunner
net: ${model}
data: ${data}
logger: ${logger}
output_dir: ${hydra:runtime.output_dir}
max_epochs: 40
max_steps: -1              # -1 = no step limit
max_time_min: null         # wall-clock limit (minutes); training stops cleanly and exports
lr: 2.0e-3                 # AdamW, linear warm-up then cosine decay over the run
weight_decay: 1.0e-4
warmup_steps: 50
accelerator: cpu           # cpu | gpu | auto
devices: 1                 # >1 with strategy=ddp for several GPUs
strategy: auto             # auto | ddp | ddp_find_unused_parameters_false | ...
num_nodes: 1
precision: auto            # auto = bf16-mixed where the CPU/GPU runs bf16 natively (AVX-512 BF16 /
                           # AMX), else 32-true | bf16 | fp32 | any Lightning precision string
num_threads: null          # torch CPU threads; null = torch's default
check_val_every_n_epoch: 1
val_check_interval: null   # validate (and export epochs/step-NNNNNN.pt) every n optimizer steps
                           # instead of every epoch: the same cadence for every train-set size
log_every_n_steps: 10
exploit_weight: 5.0        # L1 weight of the exploitation channel (the authors scaled that target x5)
rank_weight: 0.1           # weight of the listwise decision loss (0 = masked L1 only)
betas: [1.0, 3.0, 5.0]     # betas of the decision loss and of the validation regret
lambda_: 0.1               # path-cost decay of the decision loss and regret, 1/m (= agent.lambda_)
tau: 0.05                  # decision-loss softmax temperature, in units of the pair's best score
monitor: val/regret        # checkpoint selection: val/regret (mean over betas) | val/mae
init_checkpoint: null      # start from these polonet-v1 weights (e.g. the shipped model)
export_path: null          # also write the exported checkpoint here (e.g. polo/assets/polonet/polonet.pt)
export_epochs: true        # also export each validation's weights to <run dir>/epochs/ (for the curves)
resume: true               # continue from checkpoints/last.ckpt when present
fast_dev_run: false
progress: true
seed: ${seed}
