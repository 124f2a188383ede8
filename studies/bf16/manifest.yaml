# What this study is, how it ran and what it read when; its cells are read from the runs
# (python scripts/study_manifest.py <study dir>), not typed.
name: bf16
question: 'bf16 populations against fp32 runs: case 2, five seeds trained as one bf16 population, against the grid''s fp32
  seeds.'
report: comparison.md
interim_looks: []
cells:
- reading: paper
  reward: case2
  algo: maddpg
  seeds: [0, 1, 2, 3, 4]
  commits: [0b5777f]
  footings: ['n? bf16 AVX512+AMX']
  processes:
  - [0, 1, 2, 3, 4]
