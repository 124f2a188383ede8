# @package _global_
# docs/spec.md#readings: Table III's case 3 "other follower" cell read as the prose says ("the same as Case 2"): 2, not 4.
# It reads case 3 only: with any other reward it is refused.
reading:
  name: prose_case3
reward:
  follower_other: 2
