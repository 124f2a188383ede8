# What this study is, how it ran and what it read when; its cells are read from the runs
# (python scripts/study_manifest.py <study dir>), not typed.
name: masac_pilot
question: 'The max-entropy pilot: MASAC (and ISAC) learning curves against MADDPG''s, to choose their protocol and budget.'
commands: [studies/masac_pilot/run.sh studies/masac_pilot/runs, python scripts/ppo_pilot_figure.py studies/masac_pilot/runs]
plan: [case2 masac, case2 isac, case2 maddpg, case1 masac, case1 isac, case1 maddpg]  # seeds 0-1 each, 10,000 episodes
interim_looks:
  - {date: 2026-12-22, cells_in: [case2/masac]}
cells:
- reading: paper
  reward: case2
  algo: masac
  seeds: [0, 1]
  commits: [9bb0422]
  footings: [n1 fp32 AVX2 (bf16 emulated) MKL path 5]
  processes:
  - [0, 1]
