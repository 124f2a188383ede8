#!/usr/bin/env bash
# Issue 24's 80 runs: MAPPO and IPPO under the paper reading, case1/case2/case3/noncom x seeds 0-9, each cell
# one 10-seed population on the on-policy protocol (experiment=ppo, fp32), into studies/readings/paper/
# beside the IDDPG cells, then lf-evaluate and lf-analyze per seed. Trained by one commit, from a git worktree
# of it (development goes on beside it); a commit or CPU that trains another footing than the cells' is refused
# (scripts/footing_guard.py). Resumable: rerun the same line. ~4 min of one core per seed on the
# CPU of this session's note (lf-bench train algo=mappo experiment=ppo): ~5 h of one core for all 80.
#   scripts/ppo_study.sh <commit> [threads] [algos] [rewards]   # e.g. scripts/ppo_study.sh 556891d 1 "mappo ippo" "case3 noncom"
set -euo pipefail
commit=${1:?usage: scripts/ppo_study.sh <commit> [threads] [algos] [rewards]}
threads=${2:-1}
algos=${3:-mappo ippo}
rewards=${4:-case2 case1 case3 noncom}
repo=$(git rev-parse --show-toplevel)
wt=${STUDY_WORKTREE:-$repo/../ppo-study-$commit}
made=
[ -d "$wt" ] || { git -C "$repo" worktree add --detach "$wt" "$commit"; made=1; }
out=$repo/studies/readings/paper
# The commit must train the cells' footing (they are MAPPO/IPPO numerics 1, fp32, on an AVX-512 CPU).
# shellcheck disable=SC2086  # $algos is a list
if ! (cd "$wt" && PYTHONPATH="$wt" python "$repo/scripts/footing_guard.py" "$out" fp32 $algos); then
  [ -z "$made" ] || git -C "$repo" worktree remove --force "$wt"  # a refused commit leaves no worktree behind
  echo "ppo_study: $commit trains another footing than the study's cells here" >&2
  exit 2
fi
for algo in $algos; do
  for reward in $rewards; do
    # python -m in the worktree: its code and its conf/ train, not the checkout's
    (cd "$wt" && PYTHONPATH="$wt" python -m lf_torchrl.train reading=paper algo="$algo" reward="$reward" \
      experiment=ppo seed=0 experiment.seeds=10 threads="$threads" resume=auto logger=none \
      hydra.run.dir="$out/${reward}_${algo}_seed0")
    for s in $(seq 0 9); do
      d=$out/${reward}_${algo}_seed$s
      [ -f "$d/eval.json" ] || (cd "$wt" && PYTHONPATH="$wt" python -m lf_torchrl.evaluate run="$d")
      [ -f "$d/analysis.json" ] || (cd "$wt" && PYTHONPATH="$wt" python -m lf_torchrl.analyze run="$d")
    done
    echo "ppo_study: $algo x $reward seeds 0-9 done: commit its files (no weights)"
  done
done
echo "ppo_study: all cells done; lf-report sweep=studies/readings paper=studies/paper_grid"
