"""Steps to the threshold per seed, ModelBasedDDPG with ``normalize_actor_input=True`` against
its defaults and DDPG, from the runs' ``results.json`` here and in the defaults' folders beside
this one; and the Hopper-v5 check's last evaluations against the defaults' and DDPG's.

    python benchmarks/results/mbddpg_defaults/actor_normalization/summary.py
"""

import json
from pathlib import Path

import numpy as np

here = Path(__file__).parent
defaults = here.parent
ENVS = (
    "Pendulum-v1",
    "Reacher-v5",
    "PlanarReacher-v0-3links",
    "InvertedPendulum-v5",
    "InvertedDoublePendulum-v5",
)


def steps(folders: list[Path], env: str, algo: str) -> list:
    """Steps to the threshold per seed, the folders' seeds in order (None: never)."""
    out = []
    for folder in folders:
        results = json.loads((folder / "results.json").read_text())
        out += results[env][algo]["steps_to_threshold"]
    return out


def median(values: list) -> float:
    return float(np.median([np.inf if v is None else v for v in values]))


def listed(values: list) -> str:
    return ", ".join(str(v or "never") for v in values)


mine = [here / "s01", here / "s234"]
plain = [defaults / "default_s01_at_3ff6bc0", defaults / "default_s234"]
ddpg = [defaults / "adversarial_s01_at_3ff6bc0", defaults / "default_s234"]
print("| env | normalised, seeds 0-4 | median | defaults, seeds 0-4 | median | DDPG median |")
print("| --- | --- | ---: | --- | ---: | ---: |")
for env in ENVS:
    a, b = steps(mine, env, "ModelBasedDDPG"), steps(plain, env, "ModelBasedDDPG")
    print(
        f"| {env} | {listed(a)} | {median(a):.0f} | {listed(b)} | {median(b):.0f} | "
        f"{median(steps(ddpg, env, 'DDPG')):.0f} |"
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
