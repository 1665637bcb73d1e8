"""The main job's first two stages alone, as the job runs them (RESULTS.md, "Faster teachers"):
the learned FK on a spawned worker beside the expert's PPO, then the ISV dataset; their seconds.
Run from the repository root of the checkout to time as ``PYTHONPATH=. python stage1.py NAME``.
"""

import sys

import torch

import benchmarks.coachgan_transfer as study
from benchmarks.harness import timed
from benchmarks.sweep import second_core
from coachgan_envs import ArmSpec
from coachgan_sb3 import LearnedFK
from coachgan_sb3.coachgan.tennis.expert import train_expert
from coachgan_sb3.coachgan.tennis.isv_data import record_isv


def main(name: str) -> None:
    torch.set_num_threads(1)
    torch.manual_seed(0)
    with second_core() as worker:
        job = worker.submit(study.fit_in_worker, LearnedFK(ArmSpec.default(5)), 0, seed=0)
        expert, expert_s = timed(train_expert, 800_000, seed=0, n_joints=4)
        _, dataset_s = timed(record_isv, expert, 2000, seed=1)
        _, _, fk_s = job.result()
    print(f"{name} expert {expert_s:.1f} dataset {dataset_s:.1f} learned fk {fk_s:.1f}")


if __name__ == "__main__":
    main(sys.argv[1])
