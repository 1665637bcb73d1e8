"""Steps to the threshold per seed: ModelBasedDDPG with twin critics and the normalised actor,
and with the anchored correction (``screen_options.patch``), against the defaults, the
normalised actor alone and DDPG, from the runs' ``results.json`` here and in the folders beside
this one.

    python benchmarks/results/mbddpg_defaults/critic_runaway/summary.py
"""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parents[1]))
from steps_table import DDPG, DEFAULTS, ENVS, listed, median, steps  # noqa: E402

here = Path(__file__).parent
defaults = here.parent
ARMS = {
    "twin critics, normalised actor": [
        here / "twin_normalized_actor",
        here / "twin_normalized_actor_idp",
    ],
    "anchored correction": [here / "anchored"],
    "normalised actor": [defaults / "actor_normalization" / d for d in ("s01", "s234")],
    "defaults": DEFAULTS,
}


print("| env | " + " | ".join(f"{arm}, seeds 0-4 | median" for arm in ARMS) + " | DDPG median |")
print("| --- |" + " --- | ---: |" * len(ARMS) + " ---: |")
for env in ENVS:
    cells = []
    for folders in ARMS.values():
        values = steps(folders, env)
        cells += [listed(values), f"{median(values):.0f}"]
    print(f"| {env} | " + " | ".join(cells) + f" | {median(steps(DDPG, env, 'DDPG')):.0f} |")
