# Paper V-B: for the first 5000 episodes (counted over the whole batch) the prey seeks the nearest predator.
defaults:
  - /schema/curriculum@_here_

episodes: 5000
