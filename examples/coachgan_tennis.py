"""CoachGAN in one page: a 4-joint expert teaches a 5-joint student to intercept tennis balls.

The expert (SB3 PPO, pose control) learns while a TeacherTrainingCallback trains the teacher
on the bat positions of its interceptions; the student then learns from the teacher alone,
through the analytic forward kinematics of its own arm, never stepping its env. Run::

    python examples/coachgan_tennis.py --expert-steps 600000
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np
import torch

import coachgan_envs  # noqa: F401  (registers Tennis2D-v0)
from coachgan_envs import ArmSpec, LaunchRanges
from coachgan_sb3 import CoachGANStudent, ConditionalWGANGP, TeacherTrainingCallback
from coachgan_sb3.coachgan.tennis.evaluation import interception_score
from coachgan_sb3.coachgan.tennis.expert import train_expert
from coachgan_sb3.coachgan.tennis.isv_data import record_isv


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--expert-steps", type=int, default=600_000)
    parser.add_argument("--student-steps", type=int, default=1500)
    args = parser.parse_args()
    torch.set_num_threads(1)

    # 1. The expert, and a teacher trained on its interceptions as it learns.
    teacher = ConditionalWGANGP(condition_dim=5, sample_dim=2)
    coach = TeacherTrainingCallback(
        teacher, train_freq=25_000, gradient_steps=100, keep="intercepted"
    )
    expert = train_expert(args.expert_steps, callback=coach, progress_bar=True)

    # 2. Polish the teacher on what the finished expert does.
    contacts = record_isv(expert, n_episodes=2000).intercepted_only()
    teacher.fit(contacts.condition, contacts.bat_position, n_steps=1000)

    # 3. The 5-joint student learns from the teacher only.
    env = gym.make("Tennis2D-v0", n_joints=5, control="pose")
    student = CoachGANStudent("MlpPolicy", env, teacher=teacher, isv_map="analytic", seed=0)
    student.learn(args.student_steps, progress_bar=True)

    # 4. Interception on 500 new balls: one sampled pose each, arm held, ball flown.
    balls = LaunchRanges().sample(np.random.default_rng(12_345), 500)
    score = interception_score(ArmSpec.default(5), student.sample_poses(balls), balls)
    print(f"5-joint student intercepts {score:.1%} of 500 balls")
    student.save("coachgan_student_5j.zip")


if __name__ == "__main__":
    main()
