"""The table of the check on tasks outside the benchmark set, from the runs' JSON beside it:
per (env, algorithm), each seed's first evaluation step at the level named in the run (the
benchmark's "threshold", "never" if none), best evaluation, the mean of its last three (of 15,
every 2000 steps), its milliseconds per env step and, for ModelBasedDDPG, G's one-step error.

    python benchmarks/results/mbddpg_defaults/aside_tasks/summary.py [FOLDER]

FOLDER: where the runs' JSON are (default: this script's folder).
"""

import json
import sys
from pathlib import Path

import numpy as np

here = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).parent
runs = [json.loads(p.read_text()) for p in sorted(here.glob("*_*_*.json"))]
print(
    "| env | algorithm | steps to the level, per seed | best evaluation, per seed | "
    "mean of the last three, per seed | median of those | ms per step | G error |"
)
print("| --- | --- | --- | --- | --- | ---: | --- | --- |")
for env in sorted({r["env"] for r in runs}):
    for algo in ("ModelBasedDDPG", "DDPG"):
        mine = sorted(
            (r for r in runs if r["env"] == env and r["algo"] == algo), key=lambda r: r["seed"]
        )
        if not mine:
            continue
        best = [max(ret for _, ret in r["curve"]) for r in mine]
        last = [np.mean([ret for _, ret in r["curve"][-3:]]) for r in mine]
        reached = [str(r["steps_to_threshold"] or "never") for r in mine]
        ms = [1000 * r["seconds_per_step"] for r in mine]
        error = ", ".join(f"{r['model_error']:.3f}" for r in mine if r["model_error"] is not None)
        print(
            f"| {env} | {algo} | {', '.join(reached)} | {', '.join(f'{b:.0f}' for b in best)} | "
            f"{', '.join(f'{x:.0f}' for x in last)} | {np.median(last):.0f} | "
            f"{', '.join(f'{x:.1f}' for x in ms)} | {error} |"
        )
