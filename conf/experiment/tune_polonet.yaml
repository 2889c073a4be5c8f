# @package _global_
# Beyond the paper: POLoNet's beta and lambda tuned on the val split with Hydra's Optuna sweeper
# (TPE, seeded), maximising success over a fixed set of 50 val episodes. Needs the tune extra
# (pip install -e '.[tune]'; scripts/setup.sh --dev installs it):
#
#   python run.py experiment=tune_polonet                  # 20 trials, 2 at a time (joblib)
#   python scripts/tuned_row.py multirun/tune_polonet      # the best trial and its test row
#   python scripts/tuned_row.py multirun/tune_polonet --write   # -> conf/row/polonet_tuned.yaml
#   python run.py experiment=paper_table '+row=polonet_tuned'   # the row, on the test split
#
# POLoNet has no delta to tune: the network predicts the two POLo sums, split at the delta of its
# training labels (runner=datagen's scorer.delta). Tune delta with a scorer that has one, e.g.
# POLo-R (a command-line sweep adds to the search space; p0 < delta is checked at start-up):
#   python run.py experiment=tune_polonet agent=polo_r hydra.sweep.dir=multirun/tune_polo_r \
#     'agent.scorer.delta=tag(log, interval(0.005, 0.3))'
#
# The study lives in the sweep dir (optuna.db) and every trial is a run dir named by its
# parameters: the same command resumes an interrupted study (hydra_plugins/polo_optuna_sweeper.py;
# hydra.sweeper.n_trials=40 extends it to 40). Other launchers: hydra/launcher=slurm
# hydra.sweeper.n_jobs=10 (trials per batch, sampled together, run at once).
# The committed tuned row (conf/row/polonet_tuned.yaml) was tuned under search protocol v1, the
# table's; tune under another with protocol=<v> on the command line.
defaults:
  - override /protocol: v1
  - override /agent: polonet
  - override /hydra/sweeper: optuna
  - override /hydra/launcher: local
  - _self_

objective: success   # each trial returns its mean success over the episodes (polo.config)

hydra:
  mode: MULTIRUN
  sweep:
    dir: multirun/tune_polonet
  sweeper:
    _target_: hydra_plugins.polo_optuna_sweeper.ResumableOptunaSweeper
    direction: maximize
    study_name: tune_polonet
    storage: sqlite:///${hydra.sweep.dir}/optuna.db
    n_trials: 20
    n_jobs: 2        # trials asked per batch: what the launcher runs at once
    sampler:
      seed: 0        # TPE, seeded: the same study, trial for trial, on every machine
    params:
      agent.beta: tag(log, interval(0.5, 20.0))       # weight of exploitation (paper: 1, 3, 5)
      agent.lambda_: tag(log, interval(0.01, 1.0))    # path-cost decay, 1/m (default 0.1)
  hydra_logging:
    loggers:
      alembic:        # optuna's SQLite storage runs alembic, which logs every plugin it loads
        level: WARNING
  job:
    config:
      override_dirname:
        # as in config.yaml, plus `experiment`: trial run dirs are named by their parameters
        exclude_keys: [experiment, runner.episodes, runner.progress, hydra.launcher.n_jobs, logger,
                       recorder]

runner:
  split: val
  episodes: 50      # the same 50 val episodes for every trial
  progress: false
