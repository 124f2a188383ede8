# Paper V-A: 45,000 episodes of 50 steps (2.25 M env steps) per run.
defaults:
  - /schema/experiment@_here_

name: paper
episodes: 45000
num_envs: 100
steps_per_batch: 50
eval_every_episodes: 2500
eval_games: 200
channel_curves: false  # COM: the channel card's cheap entries at each evaluation (card_* columns)
checkpoint_every_episodes: 5000
save_buffer: false
seeds: 1  # seeds trained together in one process (seed .. seed + seeds - 1), one run dir each
stop_after_batches: 0
