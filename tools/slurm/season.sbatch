#!/bin/bash
# One Slurm array task per shard of a season's pairs: `pomona batch --shard i/N`, where N is the
# array's size (the array starts at 0). The shard files are numbered with four digits, so that
# `cat results.*.jsonl` puts them in the order of one `pomona batch` run. --resume: a task
# killed (preempted, out of time) and run again continues its file instead of starting over.
#SBATCH --job-name=pomona-season
#SBATCH --array=0-31
#SBATCH --cpus-per-task=2
#SBATCH --time=01:00:00
set -euo pipefail
DATASET=${DATASET:-/data/season2026}
shards=$((SLURM_ARRAY_TASK_MAX + 1))
shard=$(printf %04d "$SLURM_ARRAY_TASK_ID")
pomona batch "$DATASET" --shard "$SLURM_ARRAY_TASK_ID/$shards" --resume --out "$DATASET/results.$shard.jsonl"
