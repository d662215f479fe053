#!/usr/bin/env bash
# The pre-training budget study (docs/budget.md): one CMS-PRL run per robot at the `default` preset,
# seed 0, one thread, f32 (the settings of a grid's pre-training stage), taken to each budget in turn
# by resuming it with a larger --episodes (a resume continues the same run bit for bit, so the
# 2,000-episode module is the 600-episode run continued). After each budget the skills report (200
# latent skills, 5 episodes per discrete skill) runs and the small part of the run is copied to
# results/budget/<robot>/e<episodes>/: run.json, metrics.csv, skills.csv, skills.json and the motor
# primitive module, so the study outlives the machine. Checkpoints stay in runs/.
#
#   scripts/budget-pretrain.sh BINARY ROBOT EPISODES...
#   scripts/budget-pretrain.sh target/release/cmsprl walker 600 2000 6000
#
# A variant of the paper's settings (a diagnostic, never the row's default) is a config file laid over
# the preset, named by VARIANT; its records go to results/budget/<robot>@<variant>/e<episodes>/:
#
#   VARIANT=beta0.9 CONFIG=grids/variants/beta0.9.toml scripts/budget-pretrain.sh BINARY walker 600
#
# Copy the binary first when you keep building beside it (a rebuilt binary would change the study's
# code mid-way): cp target/release/cmsprl /tmp/cmsprl-budget.
set -euo pipefail
bin=$1
robot=$2
shift 2
study=$robot
config=()
if [[ -n "${VARIANT:-}" ]]; then
    study="$robot@$VARIANT"
    config=(--config "$CONFIG")
fi
name="budget-$robot-cms-prl-seed0${VARIANT:+-$VARIANT}"
run="runs/$name"
for episodes in "$@"; do
    out="results/budget/$study/e$episodes"
    if [[ -f "$out/skills.json" ]]; then
        echo "$out: done"
        continue
    fi
    resume=()
    [[ -d "$run/checkpoint" ]] && resume=(--resume)
    "$bin" pretrain --robot "$robot" --episodes "$episodes" --name "$name" --threads 1 --precision f32 "${config[@]}" "${resume[@]}"
    "$bin" skills --run "$run"
    mkdir -p "$out"
    cp "$run/run.json" "$run/metrics.csv" "$run/skills.csv" "$run/skills.json" "$out/"
    rm -rf "$out/motor_primitives"
    cp -r "$run/motor_primitives" "$out/"
    echo "$out: written"
done
