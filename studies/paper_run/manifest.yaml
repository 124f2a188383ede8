# What this study is, how it ran and what it read when; its cells are read from the runs
# (python scripts/study_manifest.py <study dir>), not typed.
name: paper_run
question: One run of the paper's protocol (case 1, seed 0), evaluated.
commands: [lf-train hydra.run.dir=studies/paper_run/case1_maddpg_seed0, lf-evaluate run=studies/paper_run/case1_maddpg_seed0]
interim_looks: []
cells:
- reading: paper
  reward: case1
  algo: maddpg
  seeds: [0]
  commits: [92bd883]
  footings: [n0 fp32 unrecorded]
  processes:
  - [0]
