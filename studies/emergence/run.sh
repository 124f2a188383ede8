#!/usr/bin/env bash
# The emergence study: the channel card of every seed at every in-training evaluation (experiment.channel_curves),
# for a column under the paper reading, seeds 0-9 as one 10-seed population a cell, then each seed's final card
# (lf-analyze card=only) and its policy file. Trained by one pinned commit from a git worktree of it; resumable
# (rerun the same line: resume=auto). The footing is recorded in each run's summary.json.
#   studies/emergence/run.sh <commit> <out dir> <algo> [threads] [rewards]
#   e.g. studies/emergence/run.sh ea1ad79 /work/emergence mappo 1 "case2 case1 case3"
set -euo pipefail
commit=${1:?usage: run.sh <commit> <out dir> <algo> [threads] [rewards]}
out=${2:?usage: run.sh <commit> <out dir> <algo> [threads] [rewards]}
algo=${3:?usage: run.sh <commit> <out dir> <algo> [threads] [rewards]}
threads=${4:-1}
rewards=${5:-case2 case1 case3}
first=0
seeds=10
case $algo in
  maddpg) protocol=(experiment=paper algo.precision=fp32) ;;   # fp32: bf16 is emulated on an AVX2 CPU
  mappo|ippo) protocol=(experiment=ppo) ;;
  masac|isac) protocol=(experiment=paper) ;;
  *) echo "run.sh: algo must be maddpg, mappo, ippo, masac or isac, not '$algo'" >&2; exit 2 ;;
esac
repo=$(git rev-parse --show-toplevel)
wt=${STUDY_WORKTREE:-$repo/../emergence-$commit}
[ -d "$wt" ] || git -C "$repo" worktree add --detach "$wt" "$commit"
py=${STUDY_PYTHON:-python}  # a python whose lf_torchrl is the worktree's (PYTHONPATH below makes it so)
mkdir -p "$out"
for reward in $rewards; do
  cell=${reward}_${algo}
  (cd "$wt" && PYTHONPATH="$wt" "$py" -c "from lf_torchrl.cli.commands import train; train()" reading=paper \
    algo="$algo" reward="$reward" seed=$first experiment.seeds=$seeds threads="$threads" resume=auto logger=none \
    experiment.channel_curves=true "${protocol[@]}" hydra.run.dir="$out/${cell}_seed$first")
  for s in $(seq $first $((first + seeds - 1))); do
    d=$out/${cell}_seed$s
    [ -f "$d/policy.pt" ] || (cd "$wt" && PYTHONPATH="$wt" "$py" -c "from lf_torchrl.cli.commands import evaluate; evaluate()" \
      run="$d" export="$d/policy.pt" threads="$threads")
    [ -f "$d/policy.channel_card.json" ] || (cd "$wt" && PYTHONPATH="$wt" "$py" -c \
      "from lf_torchrl.cli.commands import analyze; analyze()" run="$d/policy.pt" card=only threads="$threads")
  done
  echo "emergence: $cell seeds $first-$((first + seeds - 1)) done" >&2
done
