#!/usr/bin/env bash
# The on-policy pilot of issue 24 (README "MAPPO and IPPO"): MAPPO and IPPO on each setting given (default case 2
# and case 1), seeds 0-1 trained together, 20,000 episodes (1 M env-steps a seed) of 200 games a batch, greedy
# evaluation every 1,000 episodes; then MADDPG seed 0 of each setting on this machine for 10,000 episodes (its
# wall-time rate here). One thread (the other core stays free); resumable (resume=auto).
#   scripts/ppo_pilot.sh [out_dir] ["case2 case1 case3 noncom"]
# Figure and table: python scripts/ppo_pilot_figure.py [out_dir]
set -euo pipefail
out=${1:-studies/ppo_pilot}
rewards=${2:-case2 case1}
common=(experiment.num_envs=200 experiment.eval_every_episodes=1000 experiment.eval_games=200
        experiment.checkpoint_every_episodes=5000 logger=none threads=1 resume=auto)
for reward in $rewards; do
  for algo in mappo ippo; do
    lf-train algo=$algo reward=$reward seed=0 experiment.seeds=2 experiment.episodes=20000 "${common[@]}" \
      hydra.run.dir=$out/${reward}_${algo}_seed0
  done
done
for reward in $rewards; do
  lf-train algo=maddpg reward=$reward seed=0 experiment.episodes=10000 experiment.num_envs=100 \
    experiment.eval_every_episodes=1000 experiment.eval_games=200 experiment.checkpoint_every_episodes=5000 \
    logger=none threads=1 resume=auto hydra.run.dir=$out/${reward}_maddpg_seed0
done
