# Paper V-B: for the first 5000 episodes (counted over the whole batch) the prey seeks the nearest predator.
defaults:
  - curriculum_schema

episodes: 5000
