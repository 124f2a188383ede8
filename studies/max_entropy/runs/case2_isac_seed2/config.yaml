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
  name: case2
  leader_self: 3.0
  leader_follower: 4.0
  follower_self: 4.0
  follower_leader: 0.0
  follower_other: 2.0
  commands: true
  penalty_weight: 10.0
  penalty_bound: 0.9
curriculum:
  episodes: 5000
algo:
  name: isac
  centralised: false
  hidden:
  - 64
  - 64
  gamma: 0.95
  share_follower_params: false
  precision: fp32
  buffer_size: 1000000
  batch_size: 1024
  frames_per_update: 100
  learning_starts: 51200
  lr_actor: 0.01
  lr_critic: 0.01
  lr_alpha: 0.001
  tau: 0.01
  alpha_init: 0.1
  force_target_entropy: -2.0
  command_target_entropy: 0.5
  grad_clip: 0.5
experiment:
  name: paper
  episodes: 45000
  num_envs: 100
  steps_per_batch: 50
  eval_every_episodes: 2500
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
seed: 2
device: cpu
compile_env: false
threads: 1
runtime:
  mkl_kernels: true
  keep_freed_memory: true
  huge_pages: true
resume: auto
