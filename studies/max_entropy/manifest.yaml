# The max-entropy columns: MASAC and ISAC as columns of the claims matrix, beside the paper's (MADDPG) and MAPPO's.
name: max_entropy
question: 'Which of the paper''s claims, and of the channel''s findings, hold for a third family (soft actor-critic)?'
script: studies/max_entropy/run.sh
commands: [studies/max_entropy/run.sh a25393e <out dir> masac 1 "case2 case1 case3 noncom", studies/max_entropy/run.sh a25393e <out dir> isac 1 "case2 case1 case3 noncom"]
# a cell's seeds as two 5-seed populations on their own cores: run.sh ... <algo> 1 <reward> 0 5, and ... 5 5
commit: a25393e  # every cell trained by this commit, from a git worktree of it
reading: paper
seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]  # fixed in advance
protocol: [experiment=paper, experiment.channel_curves=true]  # MADDPG's budget; the algo's defaults are the pilot's settings
plan: [case2 masac, case1 masac, case3 masac, noncom masac, case2 isac, case1 isac, case3 isac, noncom isac]
# a cell read before all its seeds were in is named "<column> x <setting>"; a look at the study with whole cells in
# names no cell of it (no cell's p is affected)
interim_looks:
- cells: ['the study: 1 of 8 cells in (masac/case2, its 10 seeds)']
  what: read in the claims matrix, the cards and the emergence report; the plan goes on whatever they show
  by_p: false
- cells: [isac x case2]
  what: 4 of its 10 seeds in (populations 0-1, 2, 3), read in the same reports beside masac/case2 whole; seeds 4-9 train next whatever they show
  by_p: false
# filled from the runs (python scripts/study_manifest.py studies/max_entropy) as seeds finish
cells:
- reading: paper
  reward: case2
  algo: isac
  seeds: [0, 1, 2, 3]
  commits: [a25393e]
  footings: [n1 fp32 AVX2 (bf16 emulated) MKL path 5]
  processes:
  - [0, 1]
  - [2]
  - [3]
- reading: paper
  reward: case2
  algo: masac
  seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
  commits: [a25393e]
  footings: [n1 fp32 AVX2 (bf16 emulated) MKL path 5]
  processes:
  - [0, 1, 2, 3, 4]
  - [5, 6, 7, 8, 9]
