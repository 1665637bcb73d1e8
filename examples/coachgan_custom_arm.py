"""CoachGAN onto an arm env of your own: a 2-joint TD3 expert teaches a 3-joint student.

The env below is written from scratch (not one of the registered ones): a planar arm must put
its tool tip on a target, one pose per episode. It follows the arm-env protocol of
:mod:`coachgan_sb3.coachgan.protocol`, so the transfer API works on it unchanged: record the
expert's ISV (where its tool tip ended), fit a teacher, teach the student through its own
forward kinematics (it never steps its env), score it. About 2-3 minutes on 2 CPU cores::

    python examples/coachgan_custom_arm.py
"""

import gymnasium as gym
import numpy as np
import torch
from gymnasium import spaces
from stable_baselines3 import TD3

from coachgan_envs import ArmSpec
from coachgan_sb3.coachgan import AnalyticFK
from coachgan_sb3.coachgan.transfer import fit_teacher, record_isv, score, teach_student

torch.set_num_threads(1)  # small networks: one thread is fastest on a busy CPU


class PointAtTarget(gym.Env):
    """Put the tool tip within 5 cm of a target (the condition, also the observation)."""

    control = "pose"  # an action is a target pose, the joint limits mapped to [-1, 1]
    condition_slice = (0, 2)
    condition_space = spaces.Box(np.array([-0.6, 0.5]), np.array([0.6, 0.9]), dtype=np.float64)
    observation_space = spaces.Box(-1.0, 1.0, (2,), np.float32)

    def __init__(self, link_lengths: tuple[float, ...]) -> None:
        self.arm = ArmSpec(link_lengths, tool_length=0.1, base=(0.0, 0.0))
        self.action_space = spaces.Box(-1.0, 1.0, (self.arm.n_joints,), np.float32)
        self.condition = self.condition_space.low  # the current episode's target

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        target = (options or {}).get("condition")
        if target is None:
            target = self.np_random.uniform(self.condition_space.low, self.condition_space.high)
        self.condition = np.array(target, dtype=np.float64)
        return self.condition.astype(np.float32), {}

    def step(self, action):
        q = self.arm.denormalize(np.clip(action, -1.0, 1.0))
        tip = self.arm.forward_kinematics(q).tool_tip
        distance = float(np.linalg.norm(tip - self.condition))
        info = {"tool_tip": tip, "is_success": distance < 0.05}
        return self.condition.astype(np.float32), -distance, True, False, info


# 1. The expert: TD3 on the 2-joint arm (any SB3 model, or anything with predict, will do).
expert_env = PointAtTarget(link_lengths=(0.6, 0.5))
expert = TD3("MlpPolicy", expert_env, learning_starts=500, seed=0).learn(4000)

# 2. Its ISV: where its tool tip ended, on the episodes it succeeded.
samples = record_isv(expert, expert_env, 2000, columns=["tool_tip"], seed=1)

print(f"{len(samples)} of 2000 expert episodes succeeded and were recorded")

# 3. The teacher learns the expert's tool tips given the target.
teacher = fit_teacher(samples, n_steps=1000)

# 4. A 3-joint student learns through its own forward kinematics, never stepping its env.
student_env = PointAtTarget(link_lengths=(0.4, 0.4, 0.3))
student_fk = AnalyticFK(student_env.arm, point="tool_tip")
student = teach_student(student_env, teacher, student_fk, n_steps=1500)
untrained = teach_student(student_env, teacher, student_fk, n_steps=0)

# 5. Scores on 500 held-out targets: one pose per target, commanded in the env.
targets = np.random.default_rng(12_345).uniform([-0.6, 0.5], [0.6, 0.9], size=(500, 2))
print(f"expert (2 joints)            {score(expert, expert_env, targets):.3f}")
print(f"untrained student (3 joints) {score(untrained, student_env, targets):.3f}")
print(f"student (3 joints)           {score(student, student_env, targets):.3f}")
