# @package _global_
# docs/spec.md#readings, the paper reading: the project's defaults (MPE touch counting, view radius 0.5). What outputs/paper ran.
reading:
  name: paper
