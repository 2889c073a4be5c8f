# POLoNet data pairs written by runner=datagen (train/, val/, test/ below data_dir).
_target_: polo.learning.data.PoloNetDataModule
data_dir: ${paths.polonet_data}  # the datagen runner.output_dir
batch_size: 8
num_workers: 0          # 0 on a shared 2-core machine; 4-8 per GPU at paper scale
augment: true           # random 90-degree rotations + flips + translation (false = ablation)
max_shift: 8            # largest random translation, cells (0.8 m)
val_fraction: 0.1       # only when data_dir/val is missing: held-out fraction of train houses
label_scale: null       # null = per-channel 0.995 quantile of the train labels (stored in ckpt)
scale_quantile: 0.995
train_pairs: null      # train on this many pairs only (whole episodes, nested subsets; null = all)
cache_dir: null         # uncompressed memmap caches; null = <data_dir>/<split>/cache
seed: ${seed}
