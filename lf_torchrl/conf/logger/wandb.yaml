# TorchRL's wandb logger beside the run's metrics.csv.
defaults:
  - /schema/logger@_here_

backend: wandb
project: lf-torchrl
video_games: 1  # greedy games of each in-training evaluation logged as a video (0: none)
