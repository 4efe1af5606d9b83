#!/usr/bin/env bash
# A sweep on a Slurm cluster: a job array of N shards and a merge job that starts
# when every shard has succeeded.
#
#   studies/slurm/sweep.sh N OUT MODEL [bgc sweep options without -o and --shard]
#
# e.g.  studies/slurm/sweep.sh 8 results/fig6_6 models/beam.bg \
#           --grid m_L=0.1:300:30 --grid omega=1:12:22
#
# Shard I writes OUT/shard-I (it runs with --resume, so a requeued or restarted task
# continues where it stopped); the merge job writes OUT/points.csv and the rest, as
# an unsharded run would. The simulator is built once here, before the array starts.
# Options for sbatch go in SBATCH_OPTS (e.g. SBATCH_OPTS="--partition=short --time=1:00:00").
# The shard and merge jobs find bgc through BGC (default: this checkout's release build).
set -euo pipefail
if [ $# -lt 3 ]; then
    sed -n '2,16p' "$0" >&2
    exit 2
fi
n="$1"; out="$2"; model="$3"; shift 3
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
export BGC="${BGC:-$root/target/release/bgc}"
mkdir -p "$out"
out="$(cd "$out" && pwd)"
"$BGC" build "$model" >/dev/null
# shellcheck disable=SC2086
array=$(sbatch --parsable ${SBATCH_OPTS:-} --array="1-$n" \
    --output="$out/slurm-%A_%a.log" --chdir="$PWD" --export=ALL \
    "$here/shard.sbatch" "$n" "$out" "$model" "$@")
array="${array%%;*}"
# shellcheck disable=SC2086
merge=$(sbatch --parsable ${SBATCH_OPTS:-} --dependency="afterok:$array" \
    --output="$out/slurm-merge-%j.log" --chdir="$PWD" --export=ALL \
    "$here/merge.sbatch" "$n" "$out")
echo "shards: job array $array; merge: job ${merge%%;*} (after all shards succeed)"
