# The paper's Table I (Wang & Soh, ICRA 2024): POLoNet's test-set MAE and its ablation rows, beside
# ours in runner=eval_polonet's polonet_eval.md. Row key (as in runner.checkpoints) -> the row's
# name and the paper's MAE, on the paper's own label scale (compare ratios between rows, not
# values). Never fill in a number that is not in the paper.
rows:
  polonet: {name: POLoNet, mae: 0.0117}
  wo_skip: {name: w/o skip connections, mae: 0.0258}
  wo_augment: {name: w/o data augmentation, mae: 0.0190}
