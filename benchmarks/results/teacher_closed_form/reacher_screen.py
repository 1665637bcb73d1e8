"""The planar-reacher study's seeds refitted from their saved ISV datasets: the teacher and the
six students of ``benchmarks.coachgan_reacher.run_seed`` as they are (the same calls, the same
seeds), the expert's success read from the earlier run's ``results.json`` (its expert is not
saved; the same seed gives the same expert and dataset). So a change of the teacher or the
students is screened on ten seeds without training ten experts again. Usage::

    PYTHONPATH=. python reacher_screen.py --saved RUN_S0-4 RUN_S5-9 --seeds 0 1 2 3 4 --out OUT.json
"""

import argparse
import json
import time
from dataclasses import asdict
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch

import coachgan_envs  # noqa: F401  (registers PlanarReacher-v0)
from benchmarks.coachgan_reacher import HELD_OUT_SEED, PRESETS, STUDENT_ARMS
from coachgan_envs.datasets import GoalISVDataset
from coachgan_sb3 import AnalyticFK
from coachgan_sb3.coachgan.reacher.evaluation import disc_goals, goal_isv, score_student
from coachgan_sb3.coachgan.reacher.expert import EXPERT_ENV_ID
from coachgan_sb3.coachgan.teacher import fit_teachers
from coachgan_sb3.coachgan.transfer import teach_student


def saved_seed(folders: list[Path], seed: int) -> tuple[Path, dict]:
    for folder in folders:
        if (folder / f"seed{seed}" / "isv_dataset.npz").exists():
            per_seed = json.loads((folder / "results.json").read_text())["per_seed"]
            first = min(int(p.name.removeprefix("seed")) for p in folder.glob("seed*"))
            return folder / f"seed{seed}", per_seed[seed - first]
    raise FileNotFoundError(f"no saved run of seed {seed} in {folders}")


def screen_seed(folders: list[Path], seed: int) -> dict:
    preset = PRESETS["default"]
    run, saved = saved_seed(folders, seed)
    torch.manual_seed(seed)
    radius = gym.make(EXPERT_ENV_ID, n_links=2).unwrapped.target_radius
    held = disc_goals(np.random.default_rng(HELD_OUT_SEED), preset.held_out, radius)
    conditions, fingertips = goal_isv(GoalISVDataset.load(run / "isv_dataset.npz"), "final")
    start = time.perf_counter()
    teacher = fit_teachers(
        conditions, fingertips, preset.teacher_steps, preset.teacher_members, seed
    )
    seconds = {"teacher": time.perf_counter() - start}
    expert = saved["results"]["expert"]["success"]
    results = {"expert": expert}
    for arm_name, lengths in STUDENT_ARMS.items():
        env = gym.make(
            "PlanarReacher-v0", n_links=len(lengths), link_lengths=lengths, control="pose"
        )
        fk = AnalyticFK(env.unwrapped.arm, point="tool_tip")
        start = time.perf_counter()
        student = teach_student(
            env,
            teacher,
            fk,
            n_steps=preset.student_steps,
            seed=seed,
            restarts=preset.restarts,
            screen_steps=preset.screen_steps,
        )
        seconds[arm_name] = time.perf_counter() - start
        success = score_student(student, env, held, seed, env_seed=HELD_OUT_SEED)[0]["success"]
        before = saved["results"][f"student_{arm_name}"]["success"]
        results[arm_name] = {"success": success, "ratio": success / expert, "before": before}
        print(
            f"[seed {seed}] {arm_name}: {success:.3f} ({success / expert:.3f}x the expert; "
            f"before {before:.3f})",
            flush=True,
        )
    return {"seed": seed, "results": results, "seconds": seconds, "preset": asdict(preset)}


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--saved", type=Path, nargs="+", required=True)
    parser.add_argument("--seeds", type=int, nargs="+", required=True)
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args()
    torch.set_num_threads(1)
    rows = []
    for seed in args.seeds:
        rows.append(screen_seed(args.saved, seed))
        args.out.write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
