# What this study is, how it ran and what it read when; its cells are read from the runs
# (python scripts/study_manifest.py <study dir>), not typed.
name: ppo_pilot_avx512_bf16
question: The on-policy pilot again, in all four settings, on an AMD EPYC with AVX512_BF16.
commands: [scripts/ppo_pilot.sh studies/ppo_pilot_avx512_bf16 'case2 case1 case3 noncom', python scripts/ppo_pilot_figure.py
    studies/ppo_pilot_avx512_bf16]
interim_looks: []
cells:
- reading: paper
  reward: case1
  algo: ippo
  seeds: [0, 1]
  commits: [6c8417d]
  footings: [n2 fp32 AVX512+AVX512_BF16 MKL path 7]
  processes:
  - [0, 1]
- reading: paper
  reward: case1
  algo: maddpg
  seeds: [0]
  commits: [6c8417d]
  footings: [n3 fp32 AVX512+AVX512_BF16 MKL path 7]
  processes:
  - [0]
- reading: paper
  reward: case1
  algo: mappo
  seeds: [0, 1]
  commits: [6c8417d]
  footings: [n3 fp32 AVX512+AVX512_BF16 MKL path 7]
  processes:
  - [0, 1]
- reading: paper
  reward: case2
  algo: ippo
  seeds: [0, 1]
  commits: [6c8417d]
  footings: [n2 fp32 AVX512+AVX512_BF16 MKL path 7]
  processes:
  - [0, 1]
- reading: paper
  reward: case2
  algo: maddpg
  seeds: [0]
  commits: [6c8417d]
  footings: [n3 fp32 AVX512+AVX512_BF16 MKL path 7]
  processes:
  - [0]
- reading: paper
  reward: case2
  algo: mappo
  seeds: [0, 1]
  commits: [6c8417d]
  footings: [n3 fp32 AVX512+AVX512_BF16 MKL path 7]
  processes:
  - [0, 1]
- reading: paper
  reward: case3
  algo: ippo
  seeds: [0, 1]
  commits: [6c8417d]
  footings: [n2 fp32 AVX512+AVX512_BF16 MKL path 7]
  processes:
  - [0, 1]
- reading: paper
  reward: case3
  algo: maddpg
  seeds: [0]
  commits: [6c8417d]
  footings: [n3 fp32 AVX512+AVX512_BF16 MKL path 7]
  processes:
  - [0]
- reading: paper
  reward: case3
  algo: mappo
  seeds: [0, 1]
  commits: [6c8417d]
  footings: [n3 fp32 AVX512+AVX512_BF16 MKL path 7]
  processes:
  - [0, 1]
- reading: paper
  reward: noncom
  algo: ippo
  seeds: [0, 1]
  commits: [6c8417d]
  footings: [n2 fp32 AVX512+AVX512_BF16 MKL path 7]
  processes:
  - [0, 1]
- reading: paper
  reward: noncom
  algo: maddpg
  seeds: [0]
  commits: [6c8417d]
  footings: [n3 fp32 AVX512+AVX512_BF16 MKL path 7]
  processes:
  - [0]
- reading: paper
  reward: noncom
  algo: mappo
  seeds: [0, 1]
  commits: [6c8417d]
  footings: [n3 fp32 AVX512+AVX512_BF16 MKL path 7]
  processes:
  - [0, 1]
