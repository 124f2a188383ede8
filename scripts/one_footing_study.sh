#!/usr/bin/env bash
# Issue 22's 65 runs on the study's footing: the paper column retrained as 10-seed bf16 populations, and
# five 5-seed top-ups to ten seeds a cell fixed in advance. Trained by one commit, from a git worktree of it
# (development goes on beside it), on a CPU with AMX: every committed study cell was trained on one, and a
# CPU that emulates bf16 makes other digits, so elsewhere this refuses. Resumable: rerun the same line.
#   scripts/one_footing_study.sh <commit> [threads] [cell ...]  # threads=1 while tests run on the other core
# cell: <reading>/<reward>_<algo> (paper/case1_maddpg, ...) to run only those, in that order, e.g. two
# one-thread processes on disjoint cells; by default all nine.
# <commit>: one whose MADDPG is at numerics 1 (a85ab84 to 0a2c651 train the same bits); a later one is refused.
set -euo pipefail
commit=${1:?usage: scripts/one_footing_study.sh <commit> [threads] [cell ...]}
threads=${2:-2}
only=("${@:3}")
cells=(  # reading algo reward first-seed seeds
  "paper maddpg case1 0 10" "paper maddpg case2 0 10" "paper maddpg case3 0 10" "paper maddpg noncom 0 10"
  "narrow_view maddpg case2 5 5" "narrow_view maddpg noncom 5 5" "prose_case3 maddpg case3 5 5"
  "paper iddpg case2 5 5" "paper iddpg case3 5 5"
)
declare -A line  # cell name -> its row
names=()
for c in "${cells[@]}"; do read -r r a w _ <<<"$c"; line["$r/${w}_$a"]=$c; names+=("$r/${w}_$a"); done
for want in "${only[@]}"; do  # an unknown cell is refused before anything trains
  [ -n "${line[$want]:-}" ] || { echo "one_footing_study: no cell '$want'; cells: ${names[*]}" >&2; exit 2; }
done
[ ${#only[@]} -gt 0 ] || only=("${names[@]}")
repo=$(git rev-parse --show-toplevel)
if ! grep -qw amx_bf16 /proc/cpuinfo; then
  echo "one_footing_study: this CPU has no AMX (lscpu | grep amx_bf16): the study's bf16 footing is AMX's" >&2
  exit 2
fi
wt=${STUDY_WORKTREE:-$repo/../study-$commit}
made=
[ -d "$wt" ] || { git -C "$repo" worktree add --detach "$wt" "$commit"; made=1; }
out=$repo/studies/readings
# The commit must train the study's runs' footing (from 69f5bea MADDPG is at numerics 2; the cells are at 1).
if ! (cd "$wt" && PYTHONPATH="$wt" python "$repo/scripts/footing_guard.py" "$out" bf16 maddpg iddpg); then
  [ -z "$made" ] || git -C "$repo" worktree remove --force "$wt"  # a refused commit leaves no worktree behind
  echo "one_footing_study: $commit trains another footing than the study's cells: pin 0a2c651 or earlier" >&2
  exit 2
fi
for name in "${only[@]}"; do  # in the order given
  read -r reading algo reward first n <<<"${line[$name]}"
  # python -m in the worktree: its code and its conf/ train, not the checkout's
  (cd "$wt" && PYTHONPATH="$wt" python -m lf_torchrl.train reading="$reading" algo="$algo" reward="$reward" seed="$first" \
    experiment.seeds="$n" algo.precision=bf16 threads="$threads" resume=auto \
    hydra.run.dir="$out/$reading/${reward}_${algo}_seed$first")
  for s in $(seq "$first" $((first + n - 1))); do
    d=$out/$reading/${reward}_${algo}_seed$s
    [ -f "$d/eval.json" ] || (cd "$wt" && PYTHONPATH="$wt" python -m lf_torchrl.evaluate run="$d")
    [ -f "$d/analysis.json" ] || (cd "$wt" && PYTHONPATH="$wt" python -m lf_torchrl.analyze run="$d")
  done
  echo "one_footing_study: $reading x $reward ($algo) seeds $first-$((first + n - 1)) done: commit its files (no weights)"
done
echo "one_footing_study: all cells done; lf-report sweep=studies/readings paper=studies/paper_grid"
