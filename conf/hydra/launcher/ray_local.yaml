# Optional Ray launcher (not installed by default):
#   pip install -e '.[ray]'          # hydra-ray-launcher 1.2.2, ray 2.61.0, cloudpickle<3
#   python run.py experiment=paper_table hydra/launcher=ray_local
# Starts a local Ray cluster (or joins one with hydra.launcher.ray.init.address=auto); tested on
# a 2-CPU local cluster (tests/test_sweep.py, -m slow; hydra.launcher.ray.init.num_cpus=2).
defaults:
  - ray
  - _self_

ray:
  init:
    address: null    # null = start a local cluster; "auto" = join a running one
    num_cpus: null   # null = all cores
  remote:
    num_cpus: 1      # cores per job
    max_calls: 1     # a fresh worker process per job (MuJoCo / Numba state is per process)
