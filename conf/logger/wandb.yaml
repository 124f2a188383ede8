# TorchRL's wandb logger beside the run's metrics.csv.
defaults:
  - logger_schema

backend: wandb
project: lf-torchrl
