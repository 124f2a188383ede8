# The replication study: the paper column (MADDPG) and the MAPPO column trained again from new seeds, to see which
# of the paper's claims, and which of this project's own results, survive another training of the same config.
name: replication
question: do the paper column's and the MAPPO column's verdicts hold on an independent training?
script: studies/replication/run.sh
commit: 9e9b42a  # every cell trained by this commit, from a git worktree of it
reading: paper
seeds: [20, 21, 22, 23, 24, 25, 26, 27, 28, 29]  # fixed in advance; new draws (seeds 10-19 of case 2 were used before)
columns:
  paper:
    algo: maddpg
    protocol: [experiment=paper, algo.precision=fp32]  # fp32: bf16 is emulated on the CPU that trains it
  mappo:
    algo: mappo
    protocol: [experiment=ppo, logger=none]
cells:  # one 10-seed population a cell, one process, threads=1; the footing each ran on is in its summaries
  - {column: paper, reward: case2}
  - {column: paper, reward: noncom}
  - {column: paper, reward: case1}
  - {column: paper, reward: case3}
  - {column: mappo, reward: case2}
  - {column: mappo, reward: noncom}
  - {column: mappo, reward: case1}
  - {column: mappo, reward: case3}
footing: {machine: 2-core AMD EPYC (AVX2, bf16 emulated), maddpg: n3 fp32, mappo: n3 fp32, matmuls: MKL path 5}
interim_looks: []  # every look at a cell's results before all its seeds were in: none (a cell is one 10-seed run)
study_looks:  # every report of the study before all its cells were in
  - {date: 2026-12-21, cells_in: [paper/case2, mappo/case2, mappo/noncom, mappo/case1, mappo/case3]}
  - {date: 2026-12-22, cells_in: [paper/case2, paper/noncom, mappo/case2, mappo/noncom, mappo/case1, mappo/case3]}
  - {date: 2026-12-22, cells_in: [paper/case2, paper/noncom, paper/case3, mappo/case2, mappo/noncom, mappo/case1, mappo/case3]}
trainings:  # each column's trainings, each a stratum of the replication table (lf-report replication=studies/replication)
  paper:
    - {name: grid, sweep: studies/paper_grid, algo: maddpg}
    - {name: retrained, sweep: studies/readings/paper, algo: maddpg}
    - {name: replicate, sweep: studies/replication/runs, algo: maddpg}
    - {name: round checks, sweep: [studies/round_checks/round_check, studies/round_checks/round_check_mkl, studies/round_checks/round_check_n2, studies/round_checks/round_check_n3], algo: maddpg, settings: [case2]}
  mappo:
    - {name: study, sweep: studies/readings/paper, algo: mappo}
    - {name: replicate, sweep: studies/replication/runs, algo: mappo}
    - {name: round check, sweep: studies/round_checks/round_check_n3_mappo, algo: mappo, settings: [case2]}
basis:  # the two families trained by one commit on one machine: their curves side by side in results.md
  runs: studies/replication/runs
  off_policy: maddpg
  on_policy: mappo
