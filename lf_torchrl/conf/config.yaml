# lf-torchrl: the run's config. Groups pick the game (env), the reward setting, the curriculum,
# the algorithm, the experiment's budget, the logger and the reading of what the paper leaves open
# (docs/spec.md#readings). Every key is documented in its dataclass (lf_torchrl/env/config.py for env, reward,
# curriculum; lf_torchrl/config.py for the rest).
defaults:
  - config_schema
  - env: paper
  - reward: case1
  - curriculum: paper
  - algo: maddpg
  - experiment: paper
  - logger: csv
  - reading: paper   # docs/spec.md#readings: paper | respawn | narrow_view | respawn_narrow | prose_case3 (sets env/reward keys)
  - optional algo_experiment: ${algo}_${experiment}  # an algorithm's settings for one budget (maddpg_smoke)
  - _self_

seed: 0
device: cpu         # cpu | cuda | cuda:N
compile_env: false  # torch.compile the env's step kernel (1.5-2.5x faster env; seconds to compile)
threads: auto       # torch intra-op threads: auto (this process's cores, fixed for the run), N, or follow (varies)
runtime:            # what the lf-* commands tune in their process (never on import; lf_torchrl/runtime/)
  mkl_kernels: true        # AMD CPUs: MKL's own fp32 kernels, not its generic code (the footing names the path)
  keep_freed_memory: true  # glibc keeps the heap an update frees for the next (moves no digit)
  huge_pages: true         # replay rows on 2 MiB pages where the kernel offers them (moves no digit)
resume: null        # a run dir to continue, or auto (skip finished runs, resume interrupted ones)

hydra:
  run:
    dir: outputs/runs/${now:%Y-%m-%d_%H-%M-%S}_${reward.name}_${algo.name}_seed${seed}
  sweep:
    dir: outputs/sweeps/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${reading_dir:${reading.name}}${reward.name}_${algo.name}_seed${seed}
  job:
    chdir: false
  help:
    app_name: lf-train
    template: |-
      lf-train: one run of the Leader-Follower game (docs: training.md, config.md). Every key is documented in its dataclass.

      == Configuration groups ==
      Compose your configuration from those groups (group=option)

      ${user_groups:}

      == Config ==
      Override anything in the config (foo.bar=value)

      $CONFIG

      Powered by Hydra (https://hydra.cc)
      Use --hydra-help to view Hydra specific help
