# POLoNet test-set MAE (paper's ablation rows) + decision regret; writes polonet_eval.{md,json}.
#   python run.py runner=eval_polonet runner.checkpoints.wo_skip=<noskip run dir>/polonet.pt \
#     runner.checkpoints.wo_augment=<no-augmentation run dir>/polonet.pt
defaults:
  - /table@paper: polonet_ablation   # the paper's Table I rows: conf/table/polonet_ablation.yaml
  - _self_

_target_: runners.eval_polonet.EvalPolonetRunner
data_dir: ${paths.polonet_data}  # datagen output dir (its test/ split is used)
output_dir: ${hydra:runtime.output_dir}
split: test
checkpoints:                                  # row -> polonet-v1 checkpoint (a bare name: of polo/assets/polonet; null: row skipped, except the first)
  polonet: null                               # POLoNet; null = the shipped network, as scorer=polonet's null
  wo_skip: null                               # w/o skip connections (model=unet_noskip)
  wo_augment: null                            # w/o data augmentation (data.augment=false)
betas: [1.0, 3.0, 5.0]
lambdas: [0.1]                                # path-cost decay (1/m), as agent.lambda_
batch_size: 8
max_pairs: null                               # null = every test pair
device: cpu
num_threads: null
precision: fp32                               # fp32 (same on every CPU) | bf16 | auto (bf16 where native)
sample_candidates: 150                        # reference row: exact POLo on this many random cells (POLo-R)
metrics_path: null                            # also write metrics.json here (docs/results/polonet/metrics.json)
seed: ${seed}
