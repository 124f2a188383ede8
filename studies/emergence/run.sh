#!/usr/bin/env bash
# The emergence study: the channel card of every seed at every in-training evaluation (experiment.channel_curves),
# for a column under the paper reading, seeds 0-9 as one 10-seed population a cell, then each seed's final card
# (lf-analyze card=only) and its policy file. Trained by one pinned commit from a git worktree of it; resumable
# (rerun the same line: resume=auto). The footing is recorded in each run's summary.json.
#   studies/emergence/run.sh <commit> <out dir> <algo> [threads] [rewards]
#   e.g. studies/emergence/run.sh ea1ad79 /work/emergence mappo 1 "case2 case1 case3"
#   then studies/emergence/run.sh collect <out dir>   (finished seeds -> runs/, no checkpoints)
set -euo pipefail
. "$(dirname "$0")/../lib.sh"
first=0
seeds=10
if [ "${1:-}" = collect ]; then collect "${2:?usage: run.sh collect <out dir>}" "$(dirname "$0")/runs" $first $seeds \
  config.yaml summary.json metrics.csv policy.pt policy.channel_card.json; exit; fi
default_rewards="case2 case1 case3"
study_args "$@"
case $algo in
  maddpg) protocol=(experiment=paper algo.precision=fp32) ;;   # fp32: bf16 is emulated on an AVX2 CPU
  mappo|ippo) protocol=(experiment=ppo) ;;
  masac|isac) protocol=(experiment=paper) ;;
  *) echo "run.sh: algo must be maddpg, mappo, ippo, masac or isac, not '$algo'" >&2; exit 2 ;;
esac
study_worktree emergence
mkdir -p "$out"
for reward in $rewards; do
  cell=${reward}_${algo}
  tool train reading=paper algo="$algo" reward="$reward" seed=$first experiment.seeds=$seeds threads="$threads" \
    resume=auto logger=none experiment.channel_curves=true "${protocol[@]}" hydra.run.dir="$out/${cell}_seed$first"
  finish_seeds "$out/${cell}_seed" $first $seeds policy card
  echo "emergence: $cell seeds $first-$((first + seeds - 1)) done" >&2
done
