# @package _global_
# Seconds, not minutes: the whole pipeline on a tiny budget (tests, a first look). It also shrinks
# the learner's batch and warm-up so that updates happen at all.
experiment:
  name: smoke
  episodes: 64
  num_envs: 8
  steps_per_batch: 25
  eval_every_episodes: 32
  eval_games: 8
  checkpoint_every_episodes: 32
  save_buffer: true
  stop_after_batches: 0
algo:
  batch_size: 64
  learning_starts: 400
  buffer_size: 5000  # LazyTensorStorage allocates it whole: keep smoke checkpoints small
