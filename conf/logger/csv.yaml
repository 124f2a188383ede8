# TorchRL's csv logger beside the run's metrics.csv.
defaults:
  - logger_schema

backend: csv
project: lf-torchrl
