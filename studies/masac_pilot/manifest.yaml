# What this study is, how it ran and what it read when; its cells are read from the runs
# (python scripts/study_manifest.py <study dir>), not typed.
name: masac_pilot
question: 'The max-entropy pilot: MASAC (and ISAC) learning curves against MADDPG''s, to choose their protocol and budget.'
commands: [studies/masac_pilot/run.sh studies/masac_pilot/runs, python scripts/ppo_pilot_figure.py studies/masac_pilot/runs]
plan: [case2 masac, case2 isac, case2 maddpg, case1 masac, case1 isac, case1 maddpg]  # seeds 0-1 each, 10,000 episodes
# What ran: MASAC at its first settings on case 2 and case 1 (cells masac), then with MADDPG's optimiser, lr 0.01 and
# grad_clip 0.5 (the masac_mlr runs, the same cells with those overrides), on both. MADDPG's curves are the committed
# grid's seeds 0-1 (another machine). Chosen: MADDPG's optimiser, and MADDPG's budget: at 10,000 episodes the
# MADDPG grid is far from its final captures in case 1 (the committed grid's learning curves,
# studies/paper_grid/*/metrics.csv). After the choice, and after the columns had started: ISAC (MASAC with blind
# critics, the chosen settings) and MADDPG on both settings on this machine, so that every curve of the plan has
# a wall time on one footing; MASAC's wall times are of its first code, before its seven-command pass ran only
# where the command is read (a shorter update since: benchmarks/journal.md).
interim_looks:
  - {date: 2026-12-22, cells_in: [case2/masac]}
  - {date: 2026-12-22, cells_in: [case2/masac, case1/masac]}
  - {date: 2026-12-22, cells_in: [case2/masac, case1/masac, case1/masac_mlr]}
  - {date: 2026-12-22, cells_in: [case2/masac, case1/masac, case1/masac_mlr, case2/masac_mlr]}
  - {date: 2026-12-22, cells_in: [case2/masac, case1/masac, case1/masac_mlr, case2/masac_mlr, case2/isac, case2/maddpg, case1/isac, case1/maddpg]}
cells:
- reading: paper
  reward: case1
  algo: isac
  seeds: [0, 1]
  commits: [ced71c7]
  footings: [n1 fp32 AVX2 (bf16 emulated) MKL path 5]
  processes:
  - [0, 1]
- reading: paper
  reward: case1
  algo: maddpg
  seeds: [0, 1]
  commits: [ced71c7]
  footings: [n3 fp32 AVX2 (bf16 emulated) MKL path 5]
  processes:
  - [0, 1]
- reading: paper
  reward: case1
  algo: masac
  seeds: [0, 1]
  commits: [9bb0422]
  footings: [n1 fp32 AVX2 (bf16 emulated) MKL path 5]
  processes:
  - [0, 1]
- reading: paper
  reward: case1
  algo: masac
  variant: mlr
  seeds: [0, 1]
  commits: [9bb0422]
  footings: [n1 fp32 AVX2 (bf16 emulated) MKL path 5]
  processes:
  - [0, 1]
- reading: paper
  reward: case2
  algo: isac
  seeds: [0, 1]
  commits: [ced71c7]
  footings: [n1 fp32 AVX2 (bf16 emulated) MKL path 5]
  processes:
  - [0, 1]
- reading: paper
  reward: case2
  algo: maddpg
  seeds: [0, 1]
  commits: [ced71c7]
  footings: [n3 fp32 AVX2 (bf16 emulated) MKL path 5]
  processes:
  - [0, 1]
- reading: paper
  reward: case2
  algo: masac
  seeds: [0, 1]
  commits: [9bb0422]
  footings: [n1 fp32 AVX2 (bf16 emulated) MKL path 5]
  processes:
  - [0, 1]
- reading: paper
  reward: case2
  algo: masac
  variant: mlr
  seeds: [0, 1]
  commits: [9bb0422]
  footings: [n1 fp32 AVX2 (bf16 emulated) MKL path 5]
  processes:
  - [0, 1]

