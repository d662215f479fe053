"""The peer of `cmsprl rollout --policy random`: dm_control's env.step rate per robot.

Control steps per second through `env.step` with uniformly random actions (physics, observation and
reward, as our task step), best of 3 runs of `steps` steps, one thread, on the same machine as the
rollouts it is compared with (docs/physics.md "Speed of a control step"). Needs `pip install
dm_control`; not part of the tests.

    python3 scripts/peer_env_step.py [steps]
"""
import sys
import time

import numpy as np
from dm_control import suite

TASKS = [("cheetah", "run"), ("walker", "walk"), ("quadruped", "walk"), ("humanoid", "walk")]


def rate(domain, task, steps, seed):
    env = suite.load(domain, task, task_kwargs={"random": seed})
    spec = env.action_spec()
    rng = np.random.default_rng(seed)
    env.reset()
    start = time.perf_counter()
    for _ in range(steps):
        step = env.step(rng.uniform(spec.minimum, spec.maximum))
        if step.last():
            env.reset()
    return steps / (time.perf_counter() - start), env.control_timestep()


def main():
    steps = int(sys.argv[1]) if len(sys.argv) > 1 else 10000
    print("| robot | control interval s | env.step per s (best of 3) | simulated s per wall s |")
    print("|---|---|---|---|")
    for domain, task in TASKS:
        runs = [rate(domain, task, steps, seed) for seed in range(3)]
        best = max(r for r, _ in runs)
        interval = runs[0][1]
        print(f"| {domain} | {interval:g} | {best:,.0f} | {best * interval:,.0f} |")


if __name__ == "__main__":
    main()
