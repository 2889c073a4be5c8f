# Where the project's files live, each named once: the components read them by interpolation
# (`${paths.polonet_data}`), so a run's identity counts each value where it lands, not this node.
# Point one elsewhere for every runner at once: `paths.polonet_data=/data/polo_pairs`.
polonet_data: ${hydra:runtime.cwd}/outputs/polonet_data  # POLoNet's training pairs: runner=datagen writes, data.data_dir and runner=eval_polonet read
results: docs/results  # the published records, tables and figures (committed): experiment=paper_table seeds its rows from here
