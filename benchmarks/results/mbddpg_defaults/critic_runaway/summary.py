"""Steps to the threshold per seed: ModelBasedDDPG with twin critics and the normalised actor,
and with the anchored correction (``screen_options.patch``), against the defaults, the
normalised actor alone and DDPG, from the runs' ``results.json`` here and in the folders beside
this one.

    python benchmarks/results/mbddpg_defaults/critic_runaway/summary.py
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
ARMS = {
    "twin critics, normalised actor": [
        here / "twin_normalized_actor",
        here / "twin_normalized_actor_idp",
    ],
    "anchored correction": [here / "anchored"],
    "normalised actor": [defaults / "actor_normalization" / d for d in ("s01", "s234")],
    "defaults": [defaults / "default_s01_at_3ff6bc0", defaults / "default_s234"],
}
DDPG = [defaults / "adversarial_s01_at_3ff6bc0", defaults / "default_s234"]


def steps(folders: list[Path], env: str, algo: str = "ModelBasedDDPG") -> list:
    """Steps to the threshold per seed 0-4 (None: never), from the folders that ran ``env``."""
    out = []
    for folder in folders:
        results = json.loads((folder / "results.json").read_text())
        if env in results:
            out += results[env][algo]["steps_to_threshold"]
    return out


def median(values: list) -> float:
    return float(np.median([np.inf if v is None else v for v in values]))


print("| env | " + " | ".join(f"{arm}, seeds 0-4 | median" for arm in ARMS) + " | DDPG median |")
print("| --- |" + " --- | ---: |" * len(ARMS) + " ---: |")
for env in ENVS:
    cells = []
    for folders in ARMS.values():
        values = steps(folders, env)
        cells += [", ".join(str(v or "never") for v in values), f"{median(values):.0f}"]
    print(f"| {env} | " + " | ".join(cells) + f" | {median(steps(DDPG, env, 'DDPG')):.0f} |")
