# lf-torchrl: the run's config. Groups pick the game (env), the reward setting and the curriculum.
# Every key is documented in its dataclass (lf_torchrl/env/config.py, lf_torchrl/config.py).
defaults:
  - config_schema
  - env: paper
  - reward: case1
  - curriculum: paper
  - _self_

seed: 0
device: cpu        # cpu | cuda | cuda:N
num_envs: 64       # games stepped together in one tensor batch
compile_env: false # torch.compile the env's step kernel (about 1.7x faster at 8192 games; ~10 s to compile)
