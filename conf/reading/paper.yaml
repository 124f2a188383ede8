# @package _global_
# SPEC §8, the paper reading: the project's defaults (MPE touch counting, view radius 0.5). What outputs/paper ran.
reading:
  name: paper
