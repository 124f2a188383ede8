# What this study is, how it ran and what it read when; its cells are read from the runs
# (python scripts/study_manifest.py <study dir>), not typed.
name: compile_check
question: MAPPO with its loss compiled (algo.compile=true) against eager, case 2.
interim_looks: []
cells:
- reading: paper
  reward: case2
  algo: mappo
  seeds: [10, 11, 12]
  commits: [4f7bf93]
  footings: [n3 fp32 compiled AVX512+AMX]
  processes:
  - [10, 11]
  - [12]
