#!/usr/bin/env bash
#SBATCH --job-name=bgc-sweep-merge
#SBATCH --cpus-per-task=1
# Joins the N shards of a sweep: merge.sbatch N OUT. Submitted by sweep.sh with a
# dependency on the whole shard array.
set -euo pipefail
n="$1"; out="$2"
shards=()
for i in $(seq 1 "$n"); do shards+=("$out/shard-$i"); done
exec "${BGC:-bgc}" sweep merge "${shards[@]}" -o "$out"
