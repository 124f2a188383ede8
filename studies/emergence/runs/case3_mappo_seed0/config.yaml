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
  name: case3
  leader_self: 6.0
  leader_follower: 4.0
  follower_self: 4.0
  follower_leader: 0.0
  follower_other: 4.0
  commands: true
  penalty_weight: 10.0
  penalty_bound: 0.9
curriculum:
  episodes: 5000
algo:
  name: mappo
  centralised: true
  hidden:
  - 64
  - 64
  gamma: 0.95
  share_follower_params: true
  precision: fp32
  epochs: 10
  minibatches: 4
  lr: 0.0003
  lmbda: 0.95
  clip_epsilon: 0.2
  entropy_coef: 0.01
  max_grad_norm: 0.5
  value_scale: 10.0
  compile: false
experiment:
  name: ppo
  episodes: 20000
  num_envs: 200
  steps_per_batch: 50
  eval_every_episodes: 1000
  eval_games: 200
  channel_curves: true
  checkpoint_every_episodes: 5000
  save_buffer: false
  seeds: 1
  stop_after_batches: 0
logger:
  backend: none
  project: lf-torchrl
  video_games: 1
reading:
  name: paper
seed: 0
device: cpu
compile_env: false
threads: 1
runtime:
  mkl_kernels: true
  keep_freed_memory: true
  huge_pages: true
resume: auto
