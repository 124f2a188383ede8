# MAPPO (Yu et al. 2022) from TorchRL's ClipPPOLoss and GAE: each agent's value sees every predator's observation.
# Keys: lf_torchrl/algorithms/ppo.py PPOConfig. The protocol (games per batch, epochs, ...): docs/algorithms.md.
defaults:
  - /schema/mappo@_here_

name: mappo
centralised: true
hidden: [64, 64]
share_follower_params: true  # the followers are interchangeable: one policy and one value for the three
lr: 0.0003
gamma: 0.95
lmbda: 0.95
clip_epsilon: 0.2
epochs: 10
minibatches: 4  # gradient steps per epoch
entropy_coef: 0.01
max_grad_norm: 0.5
value_scale: 10.0  # values learnt in units of 10 reward units (returns run to tens)
precision: fp32  # fp32 | bf16
compile: false  # torch.compile the loss: faster in fp32 on a CPU (needs a C++ compiler, threads=1), slower in bf16
