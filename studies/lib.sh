# What the studies' run scripts share; a script sources it: . "$(dirname "$0")/../lib.sh"
#   study_args "$@"             <commit> <out dir> <algo> [threads] [rewards]: sets commit, out, algo, threads,
#                               rewards (default: $default_rewards)
#   study_worktree <name>       the git worktree of $commit the runs train from ($STUDY_WORKTREE, or
#                               ../<name>-<commit> beside the repo, made if missing) -> $wt
#   tool <command> <args...>    lf-<command> of the worktree's code, run in it ($STUDY_PYTHON: a python with the
#                               dependencies; a commit from before the packaged layout runs `-m lf_torchrl.<command>`)
#   finish_seeds <prefix> <first> <count> <steps...>
#                               for each seed's run dir <prefix><seed>, the steps not done yet, in order: eval,
#                               analysis, policy, card (the policy file's channel card)
#   collect <root> <runs> <first> <count> <files...>
#                               each seed of each cell of <root> that has every file named (a non-COM cell no
#                               policy.channel_card.json) -> those files in <runs>/ (never a checkpoint), so the
#                               finished populations of a cell trained in parts are kept as they finish; then
#                               each cell's seeds in <runs>/, and each seed of <root> not finished, named with
#                               the first file it lacks

study_args() {
  local usage="usage: run.sh <commit> <out dir> <algo> [threads] [rewards]"
  commit=${1:?$usage}
  out=${2:?$usage}
  algo=${3:?$usage}
  threads=${4:-1}
  rewards=${5:-$default_rewards}
}

study_worktree() {
  local repo
  repo=$(git rev-parse --show-toplevel)
  wt=${STUDY_WORKTREE:-$repo/../$1-$commit}
  [ -d "$wt" ] || git -C "$repo" worktree add --detach "$wt" "$commit"
  py=${STUDY_PYTHON:-python}  # PYTHONPATH below makes its lf_torchrl the worktree's
}

tool() {
  if [ -f "$wt/lf_torchrl/cli/commands.py" ]; then
    (cd "$wt" && PYTHONPATH="$wt" "$py" -c "from lf_torchrl.cli.commands import $1; $1()" "${@:2}")
  else
    (cd "$wt" && PYTHONPATH="$wt" "$py" -m "lf_torchrl.$1" "${@:2}")
  fi
}

finish_seeds() {
  local prefix=$1 first=$2 count=$3 s d step
  for s in $(seq "$first" $((first + count - 1))); do
    d=$prefix$s
    for step in "${@:4}"; do
      case $step in
        eval) [ -f "$d/eval.json" ] || tool evaluate run="$d" threads="$threads" ;;
        analysis) [ -f "$d/analysis.json" ] || tool analyze run="$d" threads="$threads" ;;
        policy) [ -f "$d/policy.pt" ] || tool evaluate run="$d" export="$d/policy.pt" threads="$threads" ;;
        card) [ -f "$d/policy.channel_card.json" ] || tool analyze run="$d/policy.pt" card=only threads="$threads" ;;
        *) echo "finish_seeds: no step '$step' (eval, analysis, policy, card)" >&2; return 2 ;;
      esac
    done
  done
}

collect() {
  local root=$1 runs=$2 first=$3 count=$4 cells cell s f d missing have
  mkdir -p "$runs"
  cells=$(for d in "$root"/*_seed*; do if [ -d "$d" ]; then basename "${d%_seed*}"; fi; done | sort -u)
  for cell in $cells; do
    for s in $(seq "$first" $((first + count - 1))); do
      d=$root/${cell}_seed$s
      [ -d "$d" ] || continue
      missing=
      for f in "${@:5}"; do
        [ "$f" = policy.channel_card.json ] && [[ $cell == noncom_* ]] && continue  # no command: no card
        [ -f "$d/$f" ] || { missing=$f; break; }
      done
      if [ -n "$missing" ]; then echo "collect: ${cell}_seed$s not finished (no $missing)" >&2; continue; fi
      mkdir -p "$runs/${cell}_seed$s"
      for f in "${@:5}"; do
        [ ! -f "$d/$f" ] || cp "$d/$f" "$runs/${cell}_seed$s/"
      done
    done
    have=$(for s in $(seq "$first" $((first + count - 1))); do if [ -d "$runs/${cell}_seed$s" ]; then echo "$s"; fi; done | wc -l)
    echo "collect: $cell: $have of $count seeds in $runs" >&2
  done
}
