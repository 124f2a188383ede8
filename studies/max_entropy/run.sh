#!/usr/bin/env bash
# The max-entropy columns: MASAC and ISAC under the paper reading, case1/case2/case3/noncom, seeds 0-9 fixed in
# advance, MADDPG's budget (experiment=paper: 45,000 episodes) and the pilot's settings (the algo's defaults), each
# cell one 10-seed population in one process, with the channel card at every evaluation; then each seed evaluated,
# analysed, exported to a policy file, and its channel card. Trained by one pinned commit from a git worktree of it;
# resumable (rerun the same line: resume=auto). The footing is recorded in each run's summary.json.
#   studies/max_entropy/run.sh <commit> <out dir> <algo> [threads] [rewards]
#   e.g. studies/max_entropy/run.sh <commit> /work/max_entropy masac 1 "case2 case1 case3 noncom"
set -euo pipefail
commit=${1:?usage: run.sh <commit> <out dir> <algo> [threads] [rewards]}
out=${2:?usage: run.sh <commit> <out dir> <algo> [threads] [rewards]}
algo=${3:?usage: run.sh <commit> <out dir> <algo> [threads] [rewards]}
threads=${4:-1}
rewards=${5:-case2 case1 case3 noncom}
first=0
seeds=10
case $algo in
  masac|isac) ;;
  *) echo "run.sh: algo must be masac or isac, not '$algo'" >&2; exit 2 ;;
esac
repo=$(git rev-parse --show-toplevel)
wt=${STUDY_WORKTREE:-$repo/../max_entropy-$commit}
[ -d "$wt" ] || git -C "$repo" worktree add --detach "$wt" "$commit"
py=${STUDY_PYTHON:-python}  # a python whose lf_torchrl is the worktree's (PYTHONPATH below makes it so)
tool() { (cd "$wt" && PYTHONPATH="$wt" "$py" -c "from lf_torchrl.cli.commands import $1; $1()" "${@:2}"); }
mkdir -p "$out"
for reward in $rewards; do
  cell=${reward}_${algo}
  tool train reading=paper experiment=paper algo="$algo" reward="$reward" seed=$first experiment.seeds=$seeds \
    threads="$threads" resume=auto logger=none experiment.channel_curves=true hydra.run.dir="$out/${cell}_seed$first"
  for s in $(seq $first $((first + seeds - 1))); do
    d=$out/${cell}_seed$s
    [ -f "$d/eval.json" ] || tool evaluate run="$d" threads="$threads"
    [ -f "$d/analysis.json" ] || tool analyze run="$d" threads="$threads"
    [ -f "$d/policy.pt" ] || tool evaluate run="$d" export="$d/policy.pt" threads="$threads"
    [ "$reward" = noncom ] || [ -f "$d/policy.channel_card.json" ] || tool analyze run="$d/policy.pt" card=only threads="$threads"
  done
  echo "max_entropy: $cell seeds $first-$((first + seeds - 1)) done" >&2
done
