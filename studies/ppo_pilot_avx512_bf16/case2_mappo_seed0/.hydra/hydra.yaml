hydra:
  run:
    dir: outputs/ppo_pilot_zen4/case2_mappo_seed0
  sweep:
    dir: outputs/sweeps/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${reading_dir:${reading.name}}${reward.name}_${algo.name}_seed${seed}
  launcher:
    _target_: hydra._internal.core_plugins.basic_launcher.BasicLauncher
  sweeper:
    _target_: hydra._internal.core_plugins.basic_sweeper.BasicSweeper
    max_batch_size: null
    params: null
  help:
    app_name: lf-train
    header: '${hydra.help.app_name} is powered by Hydra.

      '
    footer: 'Powered by Hydra (https://hydra.cc)

      Use --hydra-help to view Hydra specific help

      '
    template: 'lf-train: one run of the Leader-Follower game (README: Training, Config).
      Every key is documented in its dataclass.


      == Configuration groups ==

      Compose your configuration from those groups (group=option)


      ${user_groups:}


      == Config ==

      Override anything in the config (foo.bar=value)


      $CONFIG


      Powered by Hydra (https://hydra.cc)

      Use --hydra-help to view Hydra specific help'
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
  mode: RUN
  searchpath: []
  callbacks: {}
  output_subdir: .hydra
  overrides:
    hydra:
    - hydra.run.dir=outputs/ppo_pilot_zen4/case2_mappo_seed0
    - hydra.mode=RUN
    task:
    - algo=mappo
    - reward=case2
    - seed=0
    - experiment.seeds=2
    - experiment.episodes=20000
    - experiment.num_envs=200
    - experiment.eval_every_episodes=1000
    - experiment.eval_games=200
    - experiment.checkpoint_every_episodes=5000
    - logger=none
    - threads=1
    - resume=auto
  job:
    name: train
    chdir: false
    override_dirname: algo=mappo,experiment.checkpoint_every_episodes=5000,experiment.episodes=20000,experiment.eval_every_episodes=1000,experiment.eval_games=200,experiment.num_envs=200,experiment.seeds=2,logger=none,resume=auto,reward=case2,seed=0,threads=1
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
    cwd: /work/wt_pilot
    config_sources:
    - path: hydra.conf
      schema: pkg
      provider: hydra
    - path: /work/wt_pilot/conf
      schema: file
      provider: main
    - path: ''
      schema: structured
      provider: schema
    output_dir: /work/wt_pilot/outputs/ppo_pilot_zen4/case2_mappo_seed0
    choices:
      reading: paper
      logger: none
      experiment: paper
      algo: mappo
      curriculum: paper
      reward: case2
      env: paper
      algo_experiment: mappo_paper
      hydra/env: default
      hydra/callbacks: null
      hydra/job_logging: default
      hydra/hydra_logging: default
      hydra/hydra_help: default
      hydra/help: default
      hydra/sweeper: basic
      hydra/launcher: basic
      hydra/output: default
  verbose: false
