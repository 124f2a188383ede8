# @package _global_
# docs/spec.md#readings: the paper says only "limited"; followers see the prey within 0.25, a quarter of the default
# area, so the leader's view (and its commands) should matter more.
reading:
  name: narrow_view
env:
  view_radius: 0.25
