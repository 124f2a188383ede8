# @package _global_
# docs/spec.md#readings: "the number of captures" read as events: a caught prey reappears at a random point,
# so a team cannot score by staying on it.
reading:
  name: respawn
env:
  capture:
    respawn: true
