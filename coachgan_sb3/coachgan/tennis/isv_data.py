"""Tennis2D ISV data: the expert's recorded contacts, and held-bat replays of them for the
rebound predictor."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from stable_baselines3 import PPO

from coachgan_envs import max_episode_steps
from coachgan_envs.datasets import ISVDataset
from coachgan_sb3.coachgan.experts import observation_normalizer
from coachgan_sb3.coachgan.tennis.expert import make_tennis_vec_env


def record_isv(
    model: PPO,
    n_episodes: int,
    seed: int = 1,
    deterministic: bool = False,
    n_envs: int = 8,
    n_joints: int = 4,
) -> ISVDataset:
    """Play ``n_episodes`` with the expert on fresh recorded envs; their ISV dataset.

    Actions are sampled from the policy unless ``deterministic``: the expert's own variability
    shows the teacher a wider set of good bat positions than its single best guess.
    """
    venv = make_tennis_vec_env(n_envs, seed, n_joints)
    normalize = observation_normalizer(model)
    obs = venv.reset()
    finished = 0
    while finished < n_episodes:
        actions, _ = model.predict(normalize(obs), deterministic=deterministic)
        obs, _, dones, _ = venv.step(actions)
        finished += int(np.sum(dones))
    parts = venv.env_method("dataset")
    venv.close()
    dataset = ISVDataset.concatenate(parts)
    return dataset[:n_episodes]


def held_bat_rebounds(dataset: ISVDataset, n_joints: int = 4) -> ISVDataset:
    """Replay every contact of ``dataset`` with the expert's arm held in its contact pose from
    the start, and record the rebound off that still bat.

    A swinging expert adds its bat's speed to the ball, which no function of (launch, bat
    position) can predict; the held replays give the rebound a pose alone decides, which is
    also what a student's held pose will meet. Rows whose replay does not intercept are
    dropped; the result keeps the original bat positions and conditions of the kept rows.
    """
    env = gym.make("Tennis2D-v0", n_joints=n_joints, control="pose").unwrapped
    keep, velocities, positions = [], [], []
    for i, (c, q) in enumerate(zip(dataset.condition, dataset.contact_joint_angles, strict=True)):
        if not dataset.intercepted[i]:
            continue
        action = env.arm.normalize(q).astype(np.float32)
        env.reset(
            options={"condition": c, "joint_angles": env.arm.clip(env.arm.denormalize(action))}
        )
        for _ in range(max_episode_steps(env)):
            _, _, terminated, _, info = env.step(action)
            if terminated or info["bat_contact"]:
                break
        if info["intercepted"]:
            keep.append(i)
            velocities.append(info["rebound_velocity"])
            positions.append(info["bat_position"])
    rows = dataset[np.array(keep, dtype=int)]
    return ISVDataset(
        **{
            f: getattr(rows, f)
            for f in ISVDataset.fields
            if f not in ("rebound_velocity", "bat_position")
        },
        bat_position=np.array(positions).reshape(-1, 2),
        rebound_velocity=np.array(velocities).reshape(-1, 2),
        metadata={**rows.metadata, "rebound": "held-bat replay of each contact"},
    )
