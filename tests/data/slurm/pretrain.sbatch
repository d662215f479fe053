#!/bin/bash
#SBATCH --job-name=cmsprl-small-pretrain
#SBATCH --array=1-4
#SBATCH --cpus-per-task=1
#SBATCH --mem=4G
#SBATCH --time=0:10:02
#SBATCH --output=<DIR>/logs/pretrain-%a.out
set -euo pipefail
cd '/work/project'
STAGE=$(sed -n "${SLURM_ARRAY_TASK_ID}p" '<DIR>/stages-pretrain.txt')
exec '/opt/cmsprl/cmsprl' grid '<GRID>' --only "$STAGE"
