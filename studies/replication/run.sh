#!/usr/bin/env bash
# The replication study's 80 runs: the paper column (MADDPG, fp32 here) and the MAPPO column (its on-policy
# protocol, experiment=ppo) trained again under the paper reading, case1/case2/case3/noncom, seeds 20-29, each
# cell one 10-seed population in one process, then evaluated, analysed and exported to a policy file per seed.
# Trained by one pinned commit from a git worktree of it (development goes on beside it); resumable: rerun the
# same line (resume=auto). The footing (CPU, precision, threads) is recorded in each run's summary.json.
#   studies/replication/run.sh <commit> <out dir> <algo> [threads] [rewards]
#   e.g. studies/replication/run.sh 9e9b42a /work/replicates maddpg 1 "case2 noncom case1 case3"
#   then studies/replication/run.sh collect <out dir>   (finished seeds -> runs/, no checkpoints; or collect.sh)
# The pinned commit predates the packaged layout: studies/lib.sh's `tool` runs `python -m lf_torchrl.<tool>` there.
set -euo pipefail
. "$(dirname "$0")/../lib.sh"
first=20
seeds=10
if [ "${1:-}" = collect ]; then collect "${2:?usage: run.sh collect <out dir>}" "$(dirname "$0")/runs" $first $seeds \
  config.yaml summary.json metrics.csv eval.json analysis.json policy.pt; exit; fi
default_rewards="case2 noncom case1 case3"
study_args "$@"
case $algo in
  maddpg) protocol=(experiment=paper algo.precision=fp32) ;;   # fp32: bf16 is emulated on an AVX2 CPU
  mappo) protocol=(experiment=ppo logger=none) ;;
  *) echo "run.sh: algo must be maddpg or mappo, not '$algo'" >&2; exit 2 ;;
esac
study_worktree replication
mkdir -p "$out"
for reward in $rewards; do
  cell=${reward}_${algo}
  tool train reading=paper algo="$algo" reward="$reward" seed=$first experiment.seeds=$seeds threads="$threads" \
    resume=auto "${protocol[@]}" hydra.run.dir="$out/${cell}_seed$first"
  finish_seeds "$out/${cell}_seed" $first $seeds eval analysis policy
  echo "replication: $cell seeds $first-$((first + seeds - 1)) done" >&2
done
