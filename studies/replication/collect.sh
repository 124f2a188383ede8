#!/usr/bin/env bash
# Copy the finished cells of a replication run root into this study's runs/: each seed's config, summary, metrics,
# evaluation, analysis and policy file (no checkpoint). A cell is copied only when all its seeds have a policy file.
#   studies/replication/collect.sh /work/replicates
set -euo pipefail
root=${1:?usage: collect.sh <run root>}
here=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$here/runs"
for first in "$root"/*_seed20; do
  cell=$(basename "$first" _seed20)
  ready=1
  for s in $(seq 20 29); do [ -f "$root/${cell}_seed$s/policy.pt" ] || ready=0; done
  [ "$ready" = 1 ] || { echo "collect: $cell not finished" >&2; continue; }
  for s in $(seq 20 29); do
    d=$root/${cell}_seed$s
    mkdir -p "$here/runs/${cell}_seed$s"
    cp "$d"/{config.yaml,summary.json,metrics.csv,eval.json,analysis.json,policy.pt} "$here/runs/${cell}_seed$s/"
  done
  echo "collect: $cell" >&2
done
