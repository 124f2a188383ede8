# TorchRL's none logger beside the run's metrics.csv (none: metrics.csv only).
defaults:
  - logger_schema

backend: none
project: lf-torchrl
