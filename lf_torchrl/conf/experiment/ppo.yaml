# The on-policy protocol (docs/algorithms.md, chosen from the pilot in studies/ppo_pilot/): 20,000
# episodes of 50 steps (1 M env-steps a seed, 100 batches of 200 games), greedy evaluation every 1,000.
# algo=mappo|ippo experiment=paper is the second, equal-samples budget: the paper's 2.25 M env-steps.
defaults:
  - /schema/experiment@_here_

name: ppo
episodes: 20000
num_envs: 200
steps_per_batch: 50
eval_every_episodes: 1000
eval_games: 200
channel_curves: false  # COM: the channel card's cheap entries at each evaluation (card_* columns)
checkpoint_every_episodes: 5000
save_buffer: false
seeds: 1  # seeds trained together in one process (seed .. seed + seeds - 1), one run dir each
stop_after_batches: 0
