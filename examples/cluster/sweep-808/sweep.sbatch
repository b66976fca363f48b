#!/bin/bash
# Written by `gearc cluster slurm`: a 808-run sweep as a 16-task array, one shard of at most
# 51 runs per task (task K runs --shard K/16 into shard-K/). Submit it with its merge:
#   jid=$(sbatch --parsable /srv/gearc/out/sweep-808/slurm/sweep.sbatch)
#   sbatch --dependency=afterany:${jid%%;*} /srv/gearc/out/sweep-808/slurm/merge.sbatch
# Re-submit shard K alone (a failed, cancelled or timed-out task; its finished runs
# are kept), then the merge again with that job's id:
#   sbatch --array=K /srv/gearc/out/sweep-808/slurm/sweep.sbatch
# `gearc sweep --status /srv/gearc/out/sweep-808/shard-*` says which shards are done.
#SBATCH --job-name=gearc-uofa_stage2
#SBATCH --cpus-per-task=4
#SBATCH --time=01:00:00
#SBATCH --chdir=/srv/gearc
#SBATCH --output=/srv/gearc/out/sweep-808/logs/%x-%A_%a.out
#SBATCH --open-mode=append
#SBATCH --array=1-16
#SBATCH --requeue
set -euo pipefail
gearc=/srv/gearc/target/release/gearc
out=/srv/gearc/out/sweep-808
if [ ! -x "$gearc" ]; then
  echo "error: $gearc is not an executable on $(hostname): the job scripts need gearc at that path on every node (a shared file system); regenerate them with --gearc PATH" >&2
  exit 1
fi
# --jobs defaults to SLURM_CPUS_PER_TASK.
exec "$gearc" sweep /srv/gearc/models/uofa_stage2.gear --param crack=0:0.005:0.5 --cases 1..8 \
  --shard slurm/16 -q -o "$out/shard-$SLURM_ARRAY_TASK_ID"
