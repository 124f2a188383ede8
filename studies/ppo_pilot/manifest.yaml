# What this study is, how it ran and what it read when; its cells are read from the runs
# (python scripts/study_manifest.py <study dir>), not typed.
name: ppo_pilot
question: 'The on-policy pilot: MAPPO and IPPO learning curves against MADDPG''s, to choose their protocol and budget.'
commands: [scripts/ppo_pilot.sh studies/ppo_pilot, python scripts/ppo_pilot_figure.py studies/ppo_pilot]
interim_looks: []
cells:
- reading: paper
  reward: case1
  algo: ippo
  seeds: [0, 1]
  commits: [6e8e200]
  footings: [n1 fp32 AVX512 (bf16 emulated)]
  processes:
  - [0, 1]
- reading: paper
  reward: case1
  algo: mappo
  seeds: [0, 1]
  commits: [6e8e200]
  footings: [n1 fp32 AVX512 (bf16 emulated)]
  processes:
  - [0, 1]
- reading: paper
  reward: case2
  algo: ippo
  seeds: [0, 1]
  commits: [6e8e200]
  footings: [n1 fp32 AVX512 (bf16 emulated)]
  processes:
  - [0, 1]
- reading: paper
  reward: case2
  algo: maddpg
  seeds: [0]
  commits: [6e8e200]
  footings: [n1 fp32 AVX512 (bf16 emulated)]
  processes:
  - [0]
- reading: paper
  reward: case2
  algo: mappo
  seeds: [0, 1]
  commits: [6e8e200]
  footings: [n1 fp32 AVX512 (bf16 emulated)]
  processes:
  - [0, 1]
