#!/usr/bin/env bash
# The max-entropy pilot: MASAC and ISAC against MADDPG, seeds 0-1 trained together (one process a cell), on each
# setting given (default case 2, then case 1), N episodes of the paper's protocol (default 10,000: 500,000 env-steps
# a seed), greedy evaluation every 1,000 episodes on 200 games. One thread; resumable (rerun the same line).
#   studies/masac_pilot/run.sh [out dir] ["case2 case1"] [episodes] ["masac isac maddpg"]
set -euo pipefail
out=${1:-studies/masac_pilot/runs}
rewards=${2:-case2 case1}
episodes=${3:-10000}
algos=${4:-masac isac maddpg}
common=(experiment.episodes=$episodes experiment.eval_every_episodes=1000 experiment.eval_games=200
        experiment.checkpoint_every_episodes=1000 logger=none threads=1 resume=auto)
for reward in $rewards; do
  for algo in $algos; do
    lf-train algo=$algo reward=$reward seed=0 experiment.seeds=2 "${common[@]}" hydra.run.dir=$out/${reward}_${algo}_seed0
  done
done
