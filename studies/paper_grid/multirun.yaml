hydra:
  run:
    dir: outputs/runs/${now:%Y-%m-%d_%H-%M-%S}_${reward.name}_${algo.name}_seed${seed}
  sweep:
    dir: outputs/paper
    subdir: ${reward.name}_${algo.name}_seed${seed}
  launcher:
    _target_: hydra_plugins.hydra_joblib_launcher.joblib_launcher.JoblibLauncher
    n_jobs: 2
    backend: null
    prefer: processes
    require: null
    verbose: 0
    timeout: null
    pre_dispatch: 2*n_jobs
    batch_size: auto
    temp_folder: null
    max_nbytes: null
    mmap_mode: r
  sweeper:
    _target_: hydra._internal.core_plugins.basic_sweeper.BasicSweeper
    max_batch_size: null
    params: null
  help:
    app_name: ${hydra.job.name}
    header: '${hydra.help.app_name} is powered by Hydra.

      '
    footer: 'Powered by Hydra (https://hydra.cc)

      Use --hydra-help to view Hydra specific help

      '
    template: '${hydra.help.header}

      == Configuration groups ==

      Compose your configuration from those groups (group=option)


      $APP_CONFIG_GROUPS


      == Config ==

      Override anything in the config (foo.bar=value)


      $CONFIG


      ${hydra.help.footer}

      '
  hydra_help:
    template: 'Hydra (${hydra.runtime.version})

      See https://hydra.cc for more info.


      == Flags ==

      $FLAGS_HELP


      == Configuration groups ==

      Compose your configuration from those groups (For example, append hydra/job_logging=disabled
      to command line)


      $HYDRA_CONFIG_GROUPS


      Use ''--cfg hydra'' to Show the Hydra config.

      '
    hydra_help: ???
  hydra_logging:
    version: 1
    formatters:
      simple:
        format: '[%(asctime)s][HYDRA] %(message)s'
    handlers:
      console:
        class: logging.StreamHandler
        formatter: simple
        stream: ext://sys.stdout
    root:
      level: INFO
      handlers:
      - console
    loggers:
      logging_example:
        level: DEBUG
    disable_existing_loggers: false
  job_logging:
    version: 1
    formatters:
      simple:
        format: '[%(asctime)s][%(name)s][%(levelname)s] - %(message)s'
    handlers:
      console:
        class: logging.StreamHandler
        formatter: simple
        stream: ext://sys.stdout
      file:
        class: logging.FileHandler
        formatter: simple
        filename: ${hydra.runtime.output_dir}/${hydra.job.name}.log
    root:
      level: INFO
      handlers:
      - console
      - file
    disable_existing_loggers: false
  env: {}
  mode: MULTIRUN
  searchpath: []
  callbacks: {}
  output_subdir: .hydra
  overrides:
    hydra:
    - hydra/launcher=joblib
    - hydra.launcher.n_jobs=2
    - hydra.sweep.dir=outputs/paper
    - hydra.mode=MULTIRUN
    task:
    - threads=1
    - seed=range(3,10)
    - reward=case1,case2,case3,noncom
    - resume=auto
  job:
    name: train
    chdir: false
    override_dirname: resume=auto,reward=case1,case2,case3,noncom,seed=range(3,10),threads=1
    id: ???
    num: ???
    config_name: config
    env_set: {}
    env_copy: []
    config:
      override_dirname:
        kv_sep: '='
        item_sep: ','
        exclude_keys: []
  runtime:
    version: 1.3.8
    version_base: '1.3'
    cwd: /work/main
    config_sources:
    - path: hydra.conf
      schema: pkg
      provider: hydra
    - path: /work/main/conf
      schema: file
      provider: main
    - path: ''
      schema: structured
      provider: schema
    output_dir: ???
    choices:
      logger: csv
      experiment: paper
      algo: maddpg
      curriculum: paper
      reward: case1
      env: paper
      hydra/env: default
      hydra/callbacks: null
      hydra/job_logging: default
      hydra/hydra_logging: default
      hydra/hydra_help: default
      hydra/help: default
      hydra/sweeper: basic
      hydra/launcher: joblib
      hydra/output: default
  verbose: false
env:
  n_followers: 3
  max_steps: 50
  init_range: 1.0
  view_radius: 0.5
  follower_sees_leader: false
  comm_force: 0.3
  num_obstacles: 0
  obstacle_size: 0.2
  predator:
    size: 0.075
    accel: 3.0
    max_speed: 1.0
    mass: 1.0
  prey:
    size: 0.05
    accel: 4.0
    max_speed: 1.3
    mass: 1.0
    waypoint_offset: 0.5
    arrive_radius: 0.05
  physics:
    dt: 0.1
    damping: 0.25
    contact_force: 100.0
    contact_margin: 0.001
    integrator: mpe
  capture:
    respawn: false
reward:
  name: case1
  leader_self: 5.0
  leader_follower: 5.0
  follower_self: 5.0
  follower_leader: 5.0
  follower_other: 5.0
  commands: true
  penalty_weight: 10.0
  penalty_bound: 0.9
curriculum:
  episodes: 5000
algo:
  name: maddpg
  centralised: true
  hidden:
  - 64
  - 64
  lr_actor: 0.01
  lr_critic: 0.01
  gamma: 0.95
  batch_size: 1024
  tau: 0.01
  buffer_size: 1000000
  grad_clip: 0.5
  grad_clip_per_tensor: false
  actor_reg: 0.001
  frames_per_update: 100
  learning_starts: null
  noise_std: 0.1
  gumbel_tau: 1.0
  share_follower_params: false
experiment:
  name: paper
  episodes: 45000
  num_envs: 100
  steps_per_batch: 50
  eval_every_episodes: 2500
  eval_games: 200
  checkpoint_every_episodes: 5000
  save_buffer: false
  stop_after_batches: 0
logger:
  backend: csv
  project: lf-torchrl
seed: 0
device: cpu
compile_env: false
threads: 1
resume: auto
