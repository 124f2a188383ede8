# docs/spec.md#learning: MADDPG, openai/maddpg defaults. Critics see every predator's observation and action.
defaults:
  - /schema/maddpg@_here_

name: maddpg
centralised: true
hidden: [64, 64]
lr_actor: 0.01
lr_critic: 0.01
gamma: 0.95
batch_size: 1024
tau: 0.01
buffer_size: 1000000
grad_clip: 0.5
grad_clip_per_tensor: false  # false: one norm per agent (clip_grad_norm_); true: per weight tensor, as openai/maddpg
actor_reg: 0.001
frames_per_update: 100
learning_starts: null  # transitions before the first update; null: batch_size * 50 (51,200)
noise_std: 0.1
gumbel_tau: 1.0
share_follower_params: false
precision: fp32  # fp32 | bf16: bf16 autocast for the update's matmuls; fp32 weights, optimizer, targets, losses
