"""Steps to the threshold per seed, ModelBasedDDPG with ``normalize_actor_input=True`` against
its defaults and DDPG, from the runs' ``results.json`` here and in the defaults' folders beside
this one; and the Hopper-v5 check's last evaluations against the defaults' and DDPG's.

    python benchmarks/results/mbddpg_defaults/actor_normalization/summary.py
"""

import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parents[1]))
from steps_table import DDPG, DEFAULTS, ENVS, listed, median, steps  # noqa: E402

here = Path(__file__).parent
defaults = here.parent
mine = [here / "s01", here / "s234"]
print("| env | normalised, seeds 0-4 | median | defaults, seeds 0-4 | median | DDPG median |")
print("| --- | --- | ---: | --- | ---: | ---: |")
for env in ENVS:
    a, b = steps(mine, env), steps(DEFAULTS, env)
    print(
        f"| {env} | {listed(a)} | {median(a):.0f} | {listed(b)} | {median(b):.0f} | "
        f"{median(steps(DDPG, env, 'DDPG')):.0f} |"
    )

print("\n| Hopper-v5 seed | mean of the last three evaluations: normalised | defaults | DDPG |")
print("| --- | ---: | ---: | ---: |")
for path in sorted((here / "hopper").glob("Hopper-v5_ModelBasedDDPG_*.json")):
    runs = [json.loads(path.read_text())] + [
        json.loads(
            (defaults / "aside_tasks" / f"Hopper-v5_{algo}_{path.stem[-1]}.json").read_text()
        )
        for algo in ("ModelBasedDDPG", "DDPG")
    ]
    last = [np.mean([r for _, r in run["curve"][-3:]]) for run in runs]
    print(f"| {runs[0]['seed']} | " + " | ".join(f"{v:.0f}" for v in last) + " |")
