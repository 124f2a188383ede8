# What this study is, how it ran and what it read when; its cells are read from the runs
# (python scripts/study_manifest.py <study dir>), not typed.
name: paper_grid
question: 'The paper''s Figs. 4-6 and its claims, MADDPG under the paper''s protocol: 4 settings x 10 seeds, fp32, one seed
  a process.'
commands: ['lf-train -m seed=0,1 reward=case1,case2,case3,noncom resume=auto hydra.sweep.dir=studies/paper_grid', 'lf-train
    -m seed=2 reward=case1,case2,case3,noncom resume=auto hydra.sweep.dir=studies/paper_grid', 'lf-train -m hydra/launcher=joblib
    hydra.launcher.n_jobs=2 threads=1 seed=''range(3,10)'' reward=case1,case2,case3,noncom resume=auto hydra.sweep.dir=studies/paper_grid',
  lf-evaluate sweep=studies/paper_grid, lf-analyze sweep=studies/paper_grid, lf-report sweep=studies/paper_grid]
report: results.md
interim_looks:
- {when: after seeds 0-2, what: 'trained in parts (seeds 0-1, then 2, then 3-9); whether results were read between the parts
    is not recorded'}
ships: 'policies/: a MADDPG and a MAPPO team per setting (seed 0), see policies/README.md'
cells:
- reading: paper
  reward: case1
  algo: maddpg
  seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
  commits: [07b62fd, 59841ee, 5eaee70, 73955a5, 9a6a407, f0fcf3a]
  footings: [n0 fp32 unrecorded]
  processes:
  - [0]
  - [1]
  - [2]
  - [3]
  - [4]
  - [5]
  - [6]
  - [7]
  - [8]
  - [9]
- reading: paper
  reward: case2
  algo: maddpg
  seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
  commits: [07b62fd, 59841ee, 73955a5, 872f801, 9a6a407, f0fcf3a]
  footings: [n0 fp32 unrecorded]
  processes:
  - [0]
  - [1]
  - [2]
  - [3]
  - [4]
  - [5]
  - [6]
  - [7]
  - [8]
  - [9]
- reading: paper
  reward: case3
  algo: maddpg
  seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
  commits: [07b62fd, 59841ee, 73955a5, 9a6a407, a3ee549, f0fcf3a]
  footings: [n0 fp32 unrecorded]
  processes:
  - [0]
  - [1]
  - [2]
  - [3]
  - [4]
  - [5]
  - [6]
  - [7]
  - [8]
  - [9]
- reading: paper
  reward: noncom
  algo: maddpg
  seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
  commits: [07b62fd, 59841ee, 73955a5, 9a6a407, a3ee549, f0fcf3a]
  footings: [n0 fp32 unrecorded]
  processes:
  - [0]
  - [1]
  - [2]
  - [3]
  - [4]
  - [5]
  - [6]
  - [7]
  - [8]
  - [9]
