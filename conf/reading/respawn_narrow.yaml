# @package _global_
# SPEC §8: respawn and narrow_view at once.
reading:
  name: respawn_narrow
env:
  view_radius: 0.25
  capture:
    respawn: true
