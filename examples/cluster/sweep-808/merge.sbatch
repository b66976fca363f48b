#!/bin/bash
# Written by `gearc cluster slurm`: joins the 16 shards into merged/results.csv once every
# array task has ended (submit with --dependency=afterany:<array job>, so it runs also
# when a task failed or was cancelled). It first checks that every shard is complete
# (gearc sweep --status) and fails, naming the shards to re-submit, when one is not.
#SBATCH --job-name=gearc-uofa_stage2-merge
#SBATCH --cpus-per-task=1
#SBATCH --time=00:15:00
#SBATCH --chdir=/srv/gearc
#SBATCH --output=/srv/gearc/out/sweep-808/logs/%x-%j.out
#SBATCH --open-mode=append
set -uo pipefail
gearc=/srv/gearc/target/release/gearc
out=/srv/gearc/out/sweep-808
if [ ! -x "$gearc" ]; then
  echo "error: $gearc is not an executable on $(hostname): the job scripts need gearc at that path on every node (a shared file system); regenerate them with --gearc PATH" >&2
  exit 1
fi
shards=()
tables=()
for k in $(seq 1 16); do
  shards+=("$out/shard-$k")
  tables+=("$out/shard-$k/results.csv")
done
if ! "$gearc" sweep --status "${shards[@]}"; then
  echo "error: the sweep is not complete (above: what is missing). Re-submit the shards it names," >&2
  echo "  sbatch --array=K[,K...] $out/slurm/sweep.sbatch" >&2
  echo "then this merge: sbatch --dependency=afterany:<that job id> $out/slurm/merge.sbatch" >&2
  exit 1
fi
exec "$gearc" merge "${tables[@]}" -o "$out/merged/results.csv"
