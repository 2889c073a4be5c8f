# One top-down picture per episode: <run dir>/pictures/<episode_id>.png (the house, the path
# driven, the exploration goals chosen, where it ended). No viewer needed; ~1 s per episode.
_target_: polo.viz.png_recorder.PngRecorder
output_dir: ${hydra:runtime.output_dir}  # run dir; pictures go to <output_dir>/pictures/
episodes: null  # draw at most this many episodes of the run (null = all of them)
