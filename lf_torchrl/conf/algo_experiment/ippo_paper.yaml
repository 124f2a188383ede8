# @package _global_
# experiment=paper for an on-policy algorithm: the paper's 2.25 M env-steps a seed (45,000 episodes) in
# batches of 200 games, as experiment=ppo collects them (225 batches, each learnt from and dropped).
experiment:
  num_envs: 200
