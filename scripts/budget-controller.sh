#!/usr/bin/env bash
# The task-training budget study (docs/budget.md): one task run (the controller over a module, or the
# SAC baseline) at the `default` preset with a budget in control steps and n updates per 1000 steps
# (as the grids run), taken to each budget in turn by resuming it with a larger --steps (the same
# run continued, but for the one episode cut at each earlier budget: docs/budget.md). After each
# budget the run is evaluated on 50 episodes and its record copied to
# results/budget/<robot>-<task>-<method>-seed<seed>/s<steps>/: run.json, config.json, metrics.csv,
# eval.json. Checkpoints stay in runs/.
#
#   scripts/budget-controller.sh BINARY ROBOT TASK hrl|sac SEED SKILLS|- STEPS...
#   scripts/budget-controller.sh /tmp/cmsprl-budget quadruped hurdles hrl 0 results/budget/quadruped/e600 100000 300000 1000000
# A second module for the same cell (another pre-training budget, say) is a variant, named by VARIANT:
# its run is runs/budget-<robot>-<task>-<method>-seed<s>-<variant> and its records go to
# results/budget/<robot>-<task>-<method>-seed<s>@<variant>/s<steps>/:
#
#   VARIANT=e2000 scripts/budget-controller.sh BINARY quadruped hurdles hrl 0 results/budget/quadruped/e2000 100000
#
# THREADS (default 1) sets --threads. A run's result does not depend on it (the thread count is a
# setting a resumed run may change, and 1 and 2 threads give the same bits), only its speed does.
set -euo pipefail
bin=$1
robot=$2
task=$3
method=$4
seed=$5
skills=$6
shift 6
name="budget-$robot-$task-$method-seed$seed${VARIANT:+-$VARIANT}"
study="$robot-$task-$method-seed$seed${VARIANT:+@$VARIANT}"
run="runs/$name"
skill_args=()
[[ "$skills" != "-" ]] && skill_args=(--skills "$skills")
for steps in "$@"; do
    out="results/budget/$study/s$steps"
    if [[ -f "$out/eval.json" ]]; then
        echo "$out: done"
        continue
    fi
    resume=()
    [[ -d "$run/checkpoint" ]] && resume=(--resume)
    "$bin" train --robot "$robot" --task "$task" --method "$method" "${skill_args[@]}" --seed "$seed" \
        --steps "$steps" --updates-per horizon --name "$name" --threads "${THREADS:-1}" --precision f32 \
        "${resume[@]}"
    "$bin" eval --run "$run" --episodes 50
    mkdir -p "$out"
    cp "$run/run.json" "$run/config.json" "$run/metrics.csv" "$run/eval.json" "$out/"
    echo "$out: written"
done
