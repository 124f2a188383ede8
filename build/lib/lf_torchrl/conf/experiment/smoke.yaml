# @package _global_
# Seconds, not minutes: the whole pipeline on a tiny budget (tests, a first look). An algorithm's own
# smoke settings (MADDPG's smaller batch and warm-up) are in conf/algo_experiment/<algo>_smoke.yaml.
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
