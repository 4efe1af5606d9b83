#!/usr/bin/env bash
#SBATCH --job-name=bgc-sweep
#SBATCH --cpus-per-task=1
# One shard of a sweep: shard.sbatch N OUT MODEL [bgc sweep options]. Submitted as a
# job array by sweep.sh; SLURM_ARRAY_TASK_ID is the shard (1..N).
set -euo pipefail
n="$1"; out="$2"; model="$3"; shift 3
i="${SLURM_ARRAY_TASK_ID:?run as a job array task}"
exec "${BGC:-bgc}" sweep "$model" "$@" --quiet --resume \
    --jobs "${SLURM_CPUS_PER_TASK:-1}" \
    --shard "$i/$n" -o "$out/shard-$i"
