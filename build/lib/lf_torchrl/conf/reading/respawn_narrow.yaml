# @package _global_
# docs/spec.md#readings: respawn and narrow_view at once.
reading:
  name: respawn_narrow
env:
  view_radius: 0.25
  capture:
    respawn: true
