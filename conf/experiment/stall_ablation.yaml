# @package _global_
# Stall ablation: each search-protocol option alone and combined, paired on the same val episodes
# (docs/search.md). One sweep per agent and detector into one sweep dir, e.g.
#
#   python run.py experiment=stall_ablation agent=polo_r detector=gt hydra/launcher=joblib hydra.launcher.n_jobs=2
#   python run.py experiment=stall_ablation agent=polonet detector=gt '+arm=baseline,passage,look,checked,combined'
#   python scripts/stall_ablation.py multirun/stall_ablation     # -> ablation.md
#
# (the elevation arm needs a scorer with a ray set: not POLoNet, whose network learned the full one)
#
# Every arm is protocol v1 (the baseline) plus its options, whatever the default protocol.
defaults:
  - override /protocol: v1
  - _self_

hydra:
  mode: MULTIRUN
  sweep:
    dir: multirun/stall_ablation
  sweeper:
    params:
      +arm: baseline,passage,look,checked,elevation,wide,replan,combined
  job:
    config:
      override_dirname:
        exclude_keys: [experiment, runner.episodes, runner.progress, hydra.launcher.n_jobs, logger,
                       recorder]
runner:
  split: val
  episodes: 30
  progress: false
