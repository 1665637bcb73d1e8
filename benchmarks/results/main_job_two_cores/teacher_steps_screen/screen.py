"""The main job's seeds with another teacher recipe, the expert and ISV dataset loaded from an
earlier run of the same seed (the same seed gives the same expert and dataset), so that a recipe
is screened on ten seeds without training ten experts again. Everything after the dataset is
``benchmarks.coachgan_transfer.run_seed`` as it is. Usage (one-CPU tasks, two side by side)::

    COACHGAN_SWEEP_ONE_CPU_TASK=1 PYTHONPATH=. python screen.py --saved RUN_S0-4 RUN_S5-9 \
        --seeds 0 1 2 3 4 --out OUT --preset '{"teacher_steps": 750}'
"""

import argparse
import json
import time
from dataclasses import asdict, replace
from pathlib import Path

import torch
from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import VecNormalize

import benchmarks.coachgan_transfer as study
from coachgan_envs.datasets import ISVDataset
from coachgan_sb3.coachgan.tennis.expert import make_tennis_vec_env

SAVED: list[Path] = []
CURRENT: dict[str, Path] = {}


def saved_seed(seed: int) -> Path:
    for folder in SAVED:
        if (folder / f"seed{seed}" / "expert_ppo.zip").exists():
            return folder / f"seed{seed}"
    raise FileNotFoundError(f"no saved run of seed {seed} in {SAVED}")


def load_expert(total_timesteps, seed, n_joints, progress_bar=False):
    CURRENT["run"] = saved_seed(seed)
    venv = VecNormalize.load(
        str(CURRENT["run"] / "expert_vecnormalize.pkl"), make_tennis_vec_env(8, seed, n_joints)
    )
    venv.training = False
    return PPO.load(CURRENT["run"] / "expert_ppo.zip", env=venv)


def load_isv(expert, n_episodes, seed):
    return ISVDataset.load(CURRENT["run"] / "isv_dataset.npz")


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--saved", type=Path, nargs="+", required=True)
    parser.add_argument("--seeds", type=int, nargs="+", required=True)
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--preset", default="{}", help="JSON: fields of the small preset")
    args = parser.parse_args()
    torch.set_num_threads(1)
    SAVED.extend(args.saved)
    study.train_expert, study.record_isv = load_expert, load_isv
    preset = replace(study.PRESETS["small"], **json.loads(args.preset))
    args.out.mkdir(parents=True, exist_ok=True)
    rows = {}
    for seed in args.seeds:
        start = time.perf_counter()
        row = study.run_seed(seed, asdict(preset), str(args.out), figures=False)
        row["wall"] = time.perf_counter() - start
        rows[seed] = row
        results = row["results"]
        expert = results["expert"]["interception"]
        models = (
            "actual_kinematics",
            "approximated_kinematics",
            "rebound_speed",
            "fake_expert_generator",
            "untrained_student",
        )
        print(
            f"SEED {seed} wall {row['wall']:.1f} expert {expert:.3f} "
            + " ".join(
                f"{k} {results[k]['interception']:.3f} ({results[k]['interception'] / expert:.3f}x)"
                for k in models
            ),
            {k: round(v, 1) for k, v in row["extra"]["stage_seconds"].items()},
            flush=True,
        )
        (args.out / "screen.json").write_text(json.dumps(rows, indent=1, default=float))


if __name__ == "__main__":
    main()
