# The emergence study: the channel card of every seed at every in-training evaluation (experiment.channel_curves),
# to see when a language forms, whether signalling comes before listening, and in how many seeds.
name: emergence
question: 'When does the leader start to signal and the followers to listen, and in what share of seeds does a protocol form?'
script: studies/emergence/run.sh
commands: [studies/emergence/run.sh ea1ad79 <out dir> mappo 1 "case2 case1 case3", lf-report emergence=studies/emergence/runs]
commit: ea1ad79  # every cell trained by this commit, from a git worktree of it
reading: paper
seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]  # fixed in advance: the paper reading's seeds (its MAPPO column trained them on another footing)
plan: [case2 mappo, case1 mappo, case3 mappo]  # one 10-seed population a cell, one process, threads=1
interim_looks:  # every report before all the plan's cells were in
  - {date: 2026-12-22, cells_in: [case2/mappo]}
  - {date: 2026-12-22, cells_in: [case2/mappo, case1/mappo]}
cells:
- reading: paper
  reward: case1
  algo: mappo
  seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
  commits: [ea1ad79]
  footings: [n3 fp32 AVX2 (bf16 emulated) MKL path 5]
  processes:
  - [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
- reading: paper
  reward: case2
  algo: mappo
  seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
  commits: [ea1ad79]
  footings: [n3 fp32 AVX2 (bf16 emulated) MKL path 5]
  processes:
  - [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
- reading: paper
  reward: case3
  algo: mappo
  seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
  commits: [ea1ad79]
  footings: [n3 fp32 AVX2 (bf16 emulated) MKL path 5]
  processes:
  - [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]

