# @package _global_
# Results-table row: POLoNet (tuned on val), detic_like perception; agent.beta, agent.lambda_
# are the best trial's of the tuning study on the val split in multirun/tune_polonet
# (conf/experiment/tune_polonet.yaml), written by
#   python scripts/tuned_row.py multirun/tune_polonet --write
# Study tune_polonet: the best of 12 complete trials (trial 13), success 0.720 on 50 val episodes.
# Run it on the test split (the table never tunes on test):
#   python run.py experiment=paper_table '+row=polonet_tuned'
defaults:
  - override /agent: polonet
  - override /detector: detic_like
  - _self_

agent:
  name: polonet_tuned
  beta: 0.5081710438952918
  lambda_: 0.010961169704858411
