"""Steps to the threshold per seed, ModelBasedDDPG with ``saturation_penalty=1`` against its
defaults (penalty off) and DDPG, from the runs' ``results.json`` here and in the defaults'
folders beside this one; and the Hopper-v5 check's last evaluations against the defaults'.

    python benchmarks/results/mbddpg_defaults/saturation_penalty/summary.py
"""

import json
from pathlib import Path

import numpy as np

here = Path(__file__).parent
defaults = here.parent


def steps(folders: list[Path], env: str, algo: str) -> list:
    """Steps to the threshold per seed, the folders' seeds in order (None: never)."""
    out = []
    for folder in folders:
        results = json.loads((folder / "results.json").read_text())
        if env in results and algo in results[env]:
            out += results[env][algo]["steps_to_threshold"]
    return out


def median(values: list) -> float:
    return float(np.median([np.inf if v is None else v for v in values]))


penalty = {
    "Pendulum-v1": [here / "pendulum_inverted_pendulum"],
    "InvertedPendulum-v5": [here / "pendulum_inverted_pendulum"],
    "InvertedDoublePendulum-v5": [here / "idp_s01", here / "idp_s234"],
}
plain = [defaults / "default_s01_at_3ff6bc0", defaults / "default_s234"]
ddpg = [defaults / "adversarial_s01_at_3ff6bc0", defaults / "default_s234"]
print("| env | penalty 1, seeds 0-4 | median | defaults, seeds 0-4 | median | DDPG median |")
print("| --- | --- | ---: | --- | ---: | ---: |")
for env, folders in penalty.items():
    mine, base = steps(folders, env, "ModelBasedDDPG"), steps(plain, env, "ModelBasedDDPG")
    print(
        f"| {env} | {', '.join(str(s or 'never') for s in mine)} | {median(mine):.0f} | "
        f"{', '.join(str(s or 'never') for s in base)} | {median(base):.0f} | "
        f"{median(steps(ddpg, env, 'DDPG')):.0f} |"
    )

print(
    "\n| Hopper-v5 seed | mean of the last three evaluations, penalty 1 | defaults "
    "| best, penalty 1 | defaults |"
)
print("| --- | ---: | ---: | ---: | ---: |")
for path in sorted((here / "hopper").glob("Hopper-v5_ModelBasedDDPG_*.json")):
    mine = json.loads(path.read_text())
    base = json.loads((defaults / "aside_tasks" / path.name).read_text())
    last = [np.mean([r for _, r in run["curve"][-3:]]) for run in (mine, base)]
    best = [max(r for _, r in run["curve"]) for run in (mine, base)]
    print(f"| {mine['seed']} | {last[0]:.0f} | {last[1]:.0f} | {best[0]:.0f} | {best[1]:.0f} |")
