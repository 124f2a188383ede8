# IPPO (de Witt et al. 2020): MAPPO with each agent's value seeing only its own observation.
# Keys: lf_torchrl/algorithms/ppo.py PPOConfig.
defaults:
  - /schema/ippo@_here_

name: ippo
centralised: false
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
