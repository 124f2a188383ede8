# MASAC: soft actor-critic for the mixed action (tanh-Gaussian force, categorical command with its soft value
# computed exactly over the 7 commands), twin critics that see every predator, a learned temperature per head.
# Keys: lf_torchrl/algorithms/masac.py MASACConfig (the replay settings: lf_torchrl/algorithms/base.py OffPolicyConfig).
defaults:
  - /schema/masac@_here_

name: masac
centralised: true
hidden: [64, 64]
share_follower_params: false
gamma: 0.95
lr_actor: 0.01                 # MADDPG's optimiser: the pilot (studies/masac_pilot) chose it
lr_critic: 0.01
lr_alpha: 0.001
tau: 0.01
alpha_init: 0.1
force_target_entropy: -2.0     # H_f: minus the force's 2 dimensions
command_target_entropy: 0.5    # H_c as a fraction of log 7
grad_clip: 0.5                 # one norm per agent (MADDPG's)
batch_size: 1024
buffer_size: 1000000
frames_per_update: 100
learning_starts: null          # batch_size * 50
precision: fp32                # fp32 | bf16
