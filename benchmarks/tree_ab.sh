#!/usr/bin/env bash
# Speed of two source trees, alternated on one machine: `lf-bench train` and a 6,000-episode lf-train, base, head,
# head, base, each from its own tree and python. The base tree may predate the packaged layout (then its tools are
# `python -m lf_torchrl.bench` and `python -m lf_torchrl.train`).
#   benchmarks/tree_ab.sh <base tree> <base python> <out dir> [threads]
set -euo pipefail
base=${1:?usage: tree_ab.sh <base tree> <base python> <out dir> [threads]}
base_py=${2:?}
out=${3:?}
threads=${4:-1}
head=$(cd "$(dirname "$0")/.." && pwd)
head_py=${HEAD_PYTHON:-python}
mkdir -p "$out"
tool() {  # tree python tool args...
  local tree=$1 py=$2 name=$3; shift 3
  if [ -d "$tree/lf_torchrl/cli" ]; then (cd "$tree" && "$py" -m lf_torchrl.cli "$name" "$@"); else (cd "$tree" && "$py" -m "lf_torchrl.$name" "$@"); fi
}
for i in 1 2 3 4; do
  case $i in 1|4) side=base tree=$base py=$base_py ;; *) side=head tree=$head py=$head_py ;; esac
  tool "$tree" "$py" bench train --seeds 4 --windows 3 --threads "$threads" > "$out/bench_${i}_$side.json" 2> "$out/bench_${i}_$side.log"
  rm -rf "$out/run_${i}_$side"
  /usr/bin/time -f "%e" -o "$out/train_${i}_$side.wall" bash -c "$(declare -f tool); tool '$tree' '$py' train experiment.episodes=6000 \
    experiment.eval_every_episodes=0 experiment.checkpoint_every_episodes=0 logger=none threads=$threads hydra.run.dir=$out/run_${i}_$side" \
    > /dev/null 2> "$out/train_${i}_$side.log"
  echo "tree_ab: $i $side done" >&2
done
