#!/usr/bin/env bash
# The replication study's channel: every COM team's channel card, each COM cell's cross-play and each column's
# lexicon, all on 200 games, from the policy files in runs/; then the cards' summary and the study report.
# Skips what is there already (delete a file to redo it).   studies/replication/channel.sh [threads]
set -euo pipefail
threads=${1:-1}
runs=studies/replication/runs
for algo in mappo maddpg; do
  [ -f "$runs/lexicon_${algo}.json" ] || lf-analyze lexicon="$runs" algo=$algo games=200 threads="$threads"
done
for algo in mappo maddpg; do
  for reward in case1 case2 case3; do
    [ -f "$runs/crossplay_${reward}_${algo}.json" ] ||
      lf-analyze crossplay="$runs" reward=$reward algo=$algo games=200 threads="$threads"
  done
done
for algo in mappo maddpg; do
  for team in "$runs"/case[123]_${algo}_seed*/policy.pt; do
    [ -f "${team%.pt}.channel_card.json" ] || lf-analyze run="$team" card=only games=200 threads="$threads"
  done
done
lf-report cards="$runs"
lf-report replication=studies/replication
