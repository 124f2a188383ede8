#!/usr/bin/env bash
# The on-policy pilot of issue 24 (README "MAPPO and IPPO"): MAPPO and IPPO on case 2 and case 1, seeds 0-1
# trained together, 20,000 episodes (1 M env-steps a seed) of 200 games a batch, greedy evaluation every
# 1,000 episodes; then MADDPG case 2 seed 0 on this machine for 10,000 episodes (its wall-time rate here).
# One thread (the other core stays free); resumable (resume=auto). Figure: python scripts/ppo_pilot_figure.py
set -euo pipefail
out=${1:-outputs/ppo_pilot}
common=(experiment.num_envs=200 experiment.eval_every_episodes=1000 experiment.eval_games=200
        experiment.checkpoint_every_episodes=5000 logger=none threads=1 resume=auto)
for reward in case2 case1; do
  for algo in mappo ippo; do
    lf-train algo=$algo reward=$reward seed=0 experiment.seeds=2 experiment.episodes=20000 "${common[@]}" \
      hydra.run.dir=$out/${reward}_${algo}_seed0
  done
done
lf-train algo=maddpg reward=case2 seed=0 experiment.episodes=10000 experiment.num_envs=100 \
  experiment.eval_every_episodes=1000 experiment.eval_games=200 experiment.checkpoint_every_episodes=5000 \
  logger=none threads=1 resume=auto hydra.run.dir=$out/case2_maddpg_seed0
