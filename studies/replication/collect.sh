#!/usr/bin/env bash
# Copy the finished cells of a replication run root into this study's runs/: each seed's config, summary, metrics,
# evaluation, analysis and policy file (no checkpoint). A cell is copied only when all its seeds have a policy file.
#   studies/replication/collect.sh /work/replicates
set -euo pipefail
. "$(dirname "$0")/../lib.sh"
collect "${1:?usage: collect.sh <run root>}" "$(dirname "$0")/runs" 20 10 \
  config.yaml summary.json metrics.csv eval.json analysis.json policy.pt
