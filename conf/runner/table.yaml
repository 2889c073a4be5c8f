# Aggregate a sweep dir into table.md, table.csv and curves.png (also run by the table callback at
# the end of every multirun):
#   python run.py runner=table runner.sweep_dir=multirun/paper_table
defaults:
  - /table@paper: paper
  - _self_

_target_: runners.table.TableRunner
sweep_dir: ???       # the Hydra sweep dir to read
output_dir: null     # null = write into the sweep dir
accept_code_change: false  # true: build rows whose episodes came from different code
plot: true           # curves.png (explored / checked area vs step, the paper's Figure 3)
