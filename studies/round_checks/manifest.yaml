# What this study is, how it ran and what it read when; its cells are read from the runs
# (python scripts/study_manifest.py <study dir>), not typed.
name: round_checks
question: Case 2 under the full protocol at each numerics change of MADDPG's update (extra case-2 trainings, seeds 10-19),
  against the grid.
commands: [python scripts/welch_cells.py studies/round_checks/<check> studies/paper_grid --reward case2]
interim_looks: []
cells:
- reading: paper
  reward: case2
  algo: maddpg
  seeds: [10, 10, 10, 10, 10, 11, 11, 11, 11, 12, 12, 12, 12]
  commits: [69f5bea, a7aa542, a85ab84, e5311fd, f1eaeb1]
  footings: [n1 fp32 AVX512 (bf16 emulated), n2 fp32 AVX2 (bf16 emulated), n3 fp32 AVX2 (bf16 emulated), n3 fp32 AVX512+AVX512_BF16
      MKL path 7]
  processes:
  - [10]
  - [11, 12]
- reading: paper
  reward: case2
  algo: mappo
  seeds: [10, 11, 12, 13, 14, 15, 16, 17, 18, 19]
  commits: [bb070ba]
  footings: [n3 fp32 AVX2 (bf16 emulated)]
  processes:
  - [10, 11, 12, 13, 14]
  - [15, 16, 17, 18, 19]
