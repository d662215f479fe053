#!/bin/bash
#SBATCH --job-name=cmsprl-small-task
#SBATCH --array=1-12
#SBATCH --cpus-per-task=1
#SBATCH --mem=4G
#SBATCH --time=0:10:22
#SBATCH --output=<DIR>/logs/task-%a.out
set -euo pipefail
cd '/work/project'
STAGE=$(sed -n "${SLURM_ARRAY_TASK_ID}p" '<DIR>/stages-task.txt')
exec '/opt/cmsprl/cmsprl' grid '<GRID>' --only "$STAGE"
