#!/bin/bash
# Submits the grid's stage arrays, each after the one before has succeeded.
set -euo pipefail
cd "$(dirname "$0")"
pretrain_job=$(sbatch --parsable pretrain.sbatch)
echo "pretrain: job $pretrain_job"
task_job=$(sbatch --parsable --dependency=afterok:$pretrain_job --kill-on-invalid-dep=yes task.sbatch)
echo "task: job $task_job"
eval_job=$(sbatch --parsable --dependency=afterok:$task_job --kill-on-invalid-dep=yes eval.sbatch)
echo "eval: job $eval_job"
