"""What the studies' ``summary.py`` scripts in the folders below share: the benchmark envs, the
defaults' and DDPG's runs, and steps to the threshold read from a sweep's ``results.json``."""

import csv
import json
from pathlib import Path

import numpy as np

HERE = Path(__file__).parent
ENVS = (
    "Pendulum-v1",
    "Reacher-v5",
    "PlanarReacher-v0-3links",
    "InvertedPendulum-v5",
    "InvertedDoublePendulum-v5",
)
#: The constructor's defaults (ModelBasedDDPG) and DDPG, seeds 0-1 and 2-4.
DEFAULTS = [HERE / "default_s01_at_3ff6bc0", HERE / "default_s234"]
DDPG = [HERE / "adversarial_s01_at_3ff6bc0", HERE / "default_s234"]


def steps(folders: list[Path], env: str, algo: str = "ModelBasedDDPG") -> list:
    """Steps to the threshold per seed (None: never), the folders' seeds in order, from the
    folders that ran ``env``."""
    out = []
    for folder in folders:
        results = json.loads((folder / "results.json").read_text())
        if env in results:
            out += results[env][algo]["steps_to_threshold"]
    return out


def run_steps(folder: Path, env: str, seeds: tuple[int, ...]) -> list:
    """ModelBasedDDPG's steps to the threshold per seed from a sweep's ``runs/`` (a stopped sweep
    writes no ``results.json``): None where the run never reached it, and where it did not end,
    its last env step and best evaluation (``stopped at ... (best ...)``)."""
    out = []
    for seed in seeds:
        path = folder / "runs" / env / "ModelBasedDDPG" / f"seed{seed}.json"
        out.append(
            json.loads(path.read_text())["result"]["steps_to_threshold"]
            if path.exists()
            else stopped(folder, env, seed)
        )
    return out


def median(values: list) -> float:
    """The median, a seed that never reached the threshold counting as the slowest."""
    return float(np.median([np.inf if v is None else v for v in values]))


def listed(values: list) -> str:
    return ", ".join(str(v or "never") for v in values)


def progress_rows(folder: Path, env: str, seed: int) -> list[dict[str, str]]:
    """The rows of a ModelBasedDDPG run's ``progress.csv`` in a sweep's ``logs/``."""
    path = folder / "logs" / env / "ModelBasedDDPG" / f"seed{seed}" / "progress.csv"
    with open(path) as f:
        return list(csv.DictReader(f))


def stopped(folder: Path, env: str, seed: int) -> str:
    """A stopped run's last env step and best evaluation, from its ``progress.csv``."""
    rows = progress_rows(folder, env, seed)
    last = max(int(float(r["time/total_timesteps"])) for r in rows if r["time/total_timesteps"])
    best = max(float(r["eval/mean_reward"]) for r in rows if r.get("eval/mean_reward"))
    return f"stopped at {last} (best {best:.4g})"
