# @package _global_
# The paper's Table II as one multirun, plus POLo exact and ground-truth
# perception rows. Each job is one `row` (conf/row/<name>.yaml sets agent, beta and detector), so
# rows with different betas and detectors sweep as one list instead of a cartesian product:
#
#   python run.py experiment=paper_table hydra/launcher=joblib hydra.launcher.n_jobs=2
#
# The sweep dir is fixed (multirun/paper_table): re-running the same command resumes every row,
# skipping finished episodes. At the end the table callback writes table.md, table.csv and
# curves.png into it (or run `python run.py runner=table runner.sweep_dir=multirun/paper_table`).
# Fan a row out over jobs with episode shards (merged into one table row):
#   python run.py experiment=paper_table 'runner.shard=range(4)' runner.num_shards=4 ...
# A subset of rows: python run.py experiment=paper_table '+row=fbe,fbe_gt'
#
# The table's search protocol is v11 (conf/protocol/v11.yaml: v9 with POLo-2D's floor fixed (v10)
# and its column probability from the surfaces an object can rest on; every other row's config is
# the same under v9), named here so the table keeps it when
# the default moves on; docs/search.md says what each protocol changes. The v1 table's records are
# in docs/results/test200_v1 (re-run them with `protocol=v1` after `experiment=paper_table`).
defaults:
  - override /protocol: v11
  - _self_

hydra:
  mode: MULTIRUN
  sweep:
    dir: multirun/paper_table
  sweeper:
    params:
      # slowest first, so parallel launchers finish together (table order is conf/table/paper.yaml)
      +row: polo_exact,rl,polo_r,polonet_b1,polonet_b3,polonet_b5,polonet_b5_gt,polo_2d,max_coverage,max_prob,fbe,fbe_gt
  job:
    config:
      override_dirname:
        # as in config.yaml, plus `experiment`: run dirs are named by row (and shard) only
        exclude_keys: [experiment, runner.episodes, runner.progress, hydra.launcher.n_jobs, logger,
                       recorder, runner.seed_records, runner.accept_code_change]

runner:
  # a row's run dir starts from its committed records (same config, e.g. unsharded), so a new
  # machine resumes the published table instead of starting over; missing = from scratch
  seed_records: ${paths.results}/test200/episodes_${hydra:runtime.choices.row}.jsonl.gz
  split: test
  episodes: 200     # the paper's test set: 200 episodes over 12 houses
  progress: false   # one bar per job interleaves badly in a sweep; episodes.jsonl shows progress
