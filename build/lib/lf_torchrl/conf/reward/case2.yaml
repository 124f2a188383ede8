# Paper Table III, case2.
defaults:
  - /schema/reward@_here_

name: case2
leader_self: 3       # leader, when it captures
leader_follower: 4   # leader, for each follower that captures
follower_self: 4     # follower, when it captures
follower_leader: 0   # follower, when the leader captures
follower_other: 2    # follower, for each other follower that captures
commands: true
penalty_weight: 10.0  # w of P(x, y) = w * (max(0, |x| - 0.9) + max(0, |y| - 0.9))
penalty_bound: 0.9
