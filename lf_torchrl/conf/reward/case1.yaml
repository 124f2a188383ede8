# Paper Table III, case1.
defaults:
  - /schema/reward@_here_

name: case1
leader_self: 5       # leader, when it captures
leader_follower: 5   # leader, for each follower that captures
follower_self: 5     # follower, when it captures
follower_leader: 5   # follower, when the leader captures
follower_other: 5    # follower, for each other follower that captures
commands: true
penalty_weight: 10.0  # w of P(x, y) = w * (max(0, |x| - 0.9) + max(0, |y| - 0.9))
penalty_bound: 0.9
