# TorchRL's csv logger beside the run's metrics.csv.
defaults:
  - /schema/logger@_here_

backend: csv
project: lf-torchrl
