# TorchRL's none logger beside the run's metrics.csv (none: metrics.csv only).
defaults:
  - /schema/logger@_here_

backend: none
project: lf-torchrl
