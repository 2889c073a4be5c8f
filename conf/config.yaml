# POLo main config. Every component is a config group; pick options on the command line:
#   python run.py agent=oracle runner.episodes=5
#   python run.py runner=house sim.seed=7
defaults:
  - sim: mujoco_house
  - detector: detic_like
  - mapper: voxel3d
  - planner: fmm
  - agent: polonet
  - recorder: none
  - logger: none
  - runner: eval
  - paths: default  # where the project's files live (conf/paths/default.yaml)
  - protocol: v12  # the search protocol (conf/protocol/): v1 = the paper-era tables', v12 = the stall
                   # ablation's (docs/search.md); experiment=paper_table names its own
  - _self_
  - experiment: null

seed: 0  # global seed salt (episode seeds derive from episode ids and this)
# what run.py returns to a Hydra sweeper: null = the runner's result (eval: its summary dict); a
# key of that result (success, spl, e_d, ...) = that value as a float, the objective of an
# optimising sweeper (conf/experiment/tune_polonet.yaml). It changes no result (not in the run
# dir's config identity).
objective: null

hydra:
  callbacks:
    sweep_name:  # the default sweep dir is named after the -m command's overrides (resumable)
      _target_: runners.callbacks.SweepNameCallback
    table:  # at the end of every multirun: table.md, table.csv, curves.png in the sweep dir
      _target_: runners.callbacks.TableCallback
  job:
    name: run  # the log file is run.log, whichever entry point (run.py, python -m polo, polo)
    chdir: false
    config:
      override_dirname:
        # keys that may change without changing the results a run dir holds (resume with more)
        exclude_keys: [runner.episodes, runner.progress, hydra.launcher.n_jobs, logger, recorder]
  run:
    # deterministic: the same command resumes in the same directory
    dir: outputs/${hydra:runtime.choices.runner}/${polo_dirname:${hydra.job.override_dirname}}
  sweep:
    # deterministic: the same -m command resumes in the same directory (pass hydra.sweep.dir to
    # choose one)
    dir: multirun/${polo_sweepname:${hydra.overrides.task}}
    subdir: ${polo_dirname:${hydra.job.override_dirname}}
