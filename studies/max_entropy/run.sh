#!/usr/bin/env bash
# The max-entropy columns: MASAC and ISAC under the paper reading, case1/case2/case3/noncom, seeds 0-9 fixed in
# advance, MADDPG's budget (experiment=paper: 45,000 episodes) and the pilot's settings (the algo's defaults), each
# cell seeds 0-9 as one population in one process or as parts of it on their own cores (a seed trains what it
# trains alone in any population, up to float reordering: tests/test_contract.py), with the channel card at every
# evaluation; then each seed evaluated, analysed, exported to a policy file, and its channel card. Trained by one
# pinned commit from a git worktree of it; resumable (rerun the same line: resume=auto). The footing is recorded
# in each run's summary.json.
#   studies/max_entropy/run.sh <commit> <out dir> <algo> [threads] [rewards] [first seed] [seeds]
#   e.g. studies/max_entropy/run.sh a25393e /work/max_entropy masac 1 "case2 case1 case3 noncom"
#   or, one core each:  ... masac 1 case2 0 5   and   ... masac 1 case2 5 5
#   then studies/max_entropy/run.sh collect <out dir>   (finished seeds -> runs/, no checkpoints)
set -euo pipefail
. "$(dirname "$0")/../lib.sh"
if [ "${1:-}" = collect ]; then collect "${2:?usage: run.sh collect <out dir>}" "$(dirname "$0")/runs" 0 10 \
  config.yaml summary.json metrics.csv eval.json analysis.json policy.pt policy.channel_card.json; exit; fi
default_rewards="case2 case1 case3 noncom"
study_args "$@"
first=${6:-0}
seeds=${7:-10}
[ "$first" -ge 0 ] && [ "$seeds" -ge 1 ] && [ $((first + seeds)) -le 10 ] || { echo "run.sh: seeds $first..$((first + seeds - 1)) are not within 0-9" >&2; exit 2; }
case $algo in
  masac|isac) ;;
  *) echo "run.sh: algo must be masac or isac, not '$algo'" >&2; exit 2 ;;
esac
study_worktree max_entropy
mkdir -p "$out"
for reward in $rewards; do
  cell=${reward}_${algo}
  tool train reading=paper experiment=paper algo="$algo" reward="$reward" seed=$first experiment.seeds=$seeds \
    threads="$threads" resume=auto logger=none experiment.channel_curves=true hydra.run.dir="$out/${cell}_seed$first"
  steps=(eval analysis policy)
  [ "$reward" = noncom ] || steps+=(card)
  finish_seeds "$out/${cell}_seed" $first $seeds "${steps[@]}"
  echo "max_entropy: $cell seeds $first-$((first + seeds - 1)) done" >&2
done
