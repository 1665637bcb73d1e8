"""The Fetch study's seeds refitted from their saved ISV datasets: the teacher and the three
students of ``benchmarks.coachgan_fetch.run_seed`` as they are (the same calls, the same
seeds), scored on the same 500 held-out goals (FetchReach's resets draw them, whatever the
policy does); the expert's success read from the earlier run's ``results.json``. The untrained
students do not depend on the teacher: theirs equal the earlier run's when the goals are the
same. Usage::

    PYTHONPATH=. python fetch_screen.py --saved RUN0 RUN1 ... --seeds 0 1 2 3 4 --out OUT.json
"""

import argparse
import json
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch

from benchmarks.coachgan_fetch import (
    EXPERT_ENV_ID,
    HELD_OUT_SEED,
    PLAY_ENVS,
    PRESETS,
    STUDENT_ARMS,
    STUDENT_ENV_ID,
    fetch_outcome,
    load_isv_dataset,
    play,
    score_student,
)
from coachgan_sb3.coachgan.teacher import fit_teachers
from coachgan_sb3.coachgan.transfer import teach_student


def saved_seed(folders: list[Path], seed: int) -> tuple[Path, dict]:
    for folder in folders:
        if (folder / f"seed{seed}" / "isv_dataset.npz").exists():
            run = json.loads((folder / "runs" / f"seed{seed}.json").read_text())
            return folder / f"seed{seed}", run["result"]
    raise FileNotFoundError(f"no saved run of seed {seed} in {folders}")


def screen_seed(folders: list[Path], seed: int) -> dict:
    preset = PRESETS["default"]
    run, saved = saved_seed(folders, seed)
    torch.manual_seed(seed)
    fetch = [gym.make(EXPERT_ENV_ID) for _ in range(PLAY_ENVS)]
    shape = fetch[0].action_space.shape

    def still(indices: np.ndarray, _) -> np.ndarray:
        return np.zeros((len(indices), *shape), dtype=np.float32)

    held = play(fetch, preset.held_out, still, fetch_outcome, HELD_OUT_SEED).goal
    goals, grippers = load_isv_dataset(run / "isv_dataset.npz")
    start = time.perf_counter()
    teacher = fit_teachers(goals, grippers, preset.teacher_steps, preset.teacher_members, seed)
    seconds = {"teacher": time.perf_counter() - start}
    expert = saved["results"]["expert"]["success"]
    results = {"expert": expert}
    for arm_name in STUDENT_ARMS:
        env = gym.make(STUDENT_ENV_ID, arm=arm_name)
        arm = env.unwrapped.arm
        copies = [env] + [gym.make(STUDENT_ENV_ID, arm=arm_name) for _ in range(1, PLAY_ENVS)]
        untrained = teach_student(env, teacher, "analytic", n_steps=0, seed=seed)
        untrained_success = score_student(untrained, arm, copies, held, seed)[0]["success"]
        start = time.perf_counter()
        student = teach_student(
            env,
            teacher,
            "analytic",
            n_steps=preset.student_steps,
            seed=seed,
            restarts=preset.restarts,
            screen_steps=preset.screen_steps,
        )
        seconds[arm_name] = time.perf_counter() - start
        success = score_student(student, arm, copies, held, seed)[0]["success"]
        before = saved["results"][f"student_{arm_name}"]["success"]
        untrained_before = saved["results"][f"untrained_student_{arm_name}"]["success"]
        results[arm_name] = {
            "success": success,
            "ratio": success / expert,
            "before": before,
            "untrained": untrained_success,
            "untrained_before": untrained_before,
        }
        print(
            f"[seed {seed}] {arm_name}: {success:.3f} ({success / expert:.3f}x the expert; "
            f"before {before:.3f}); untrained {untrained_success:.3f} (before "
            f"{untrained_before:.3f})",
            flush=True,
        )
    return {"seed": seed, "results": results, "seconds": seconds}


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
