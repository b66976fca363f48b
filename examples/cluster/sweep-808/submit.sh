#!/bin/bash
# Written by `gearc cluster slurm`: submits the sweep's array job and its merge.
set -euo pipefail
jid=$(sbatch --parsable /srv/gearc/out/sweep-808/slurm/sweep.sbatch)
echo "sweep: job $jid"
sbatch --dependency=afterany:${jid%%;*} /srv/gearc/out/sweep-808/slurm/merge.sbatch
