# TorchRL's tensorboard logger beside the run's metrics.csv.
defaults:
  - logger_schema

backend: tensorboard
project: lf-torchrl
