# @package _global_
# docs/spec.md#readings, the paper reading: the project's defaults (MPE touch counting, view radius 0.5). What studies/paper_grid ran.
reading:
  name: paper
