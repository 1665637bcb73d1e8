"""The CoachGAN expert: SB3 PPO on Tennis2D in pose control, and its ISV dataset.

Pose control, because it is the interface the transfer targets: the expert, like the student,
names a pose for each ball, so its bat position at contact is a clean function of the launch
condition and the teacher learns exactly what a student can output. Velocity control (the
paper's MDP) leaves the bat moving at contact and PPO needs several times longer on it here.

The recipe (measured in ``benchmarks/RESULTS.md``): 8 envs, observations normalised by
``VecNormalize``, an initial action noise of ``exp(-1)``, a learning rate decaying linearly to
0, and a ``contact_bonus`` of 2 on top of the paper's eq. 6 reward; the bonus pays for the
interception itself, which is the skill CoachGAN transfers.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

from coachgan_envs.datasets import ISVDataset
from coachgan_envs.wrappers import ISVRecorder

EXPERT_ENV_KWARGS = {"control": "pose", "contact_bonus": 2.0}


def _linear_learning_rate(progress_remaining: float) -> float:
    """3e-4 decaying to 0: PPO's late updates otherwise undo some of what it learned."""
    return 3e-4 * progress_remaining


PPO_KWARGS: dict[str, Any] = {
    "n_steps": 256,
    "batch_size": 256,
    "learning_rate": _linear_learning_rate,
    "gamma": 0.99,
    "policy_kwargs": {"net_arch": [128, 128], "log_std_init": -1.0},
}


def make_tennis_vec_env(
    n_envs: int = 8, seed: int = 0, n_joints: int = 4, **env_kwargs: Any
) -> DummyVecEnv:
    """``n_envs`` Tennis2D envs, each inside an :class:`ISVRecorder`, seeded ``seed + i``."""
    kwargs = {**EXPERT_ENV_KWARGS, "n_joints": n_joints, **env_kwargs}
    venv = DummyVecEnv(
        [lambda: ISVRecorder(gym.make("Tennis2D-v0", **kwargs)) for _ in range(n_envs)]
    )
    venv.seed(seed)
    return venv


def train_expert(
    total_timesteps: int = 800_000,
    n_envs: int = 8,
    seed: int = 0,
    n_joints: int = 4,
    callback: BaseCallback | list[BaseCallback] | None = None,
    progress_bar: bool = False,
    verbose: int = 0,
    **ppo_kwargs: Any,
) -> PPO:
    """Train the PPO expert; its env (``model.get_env()``) is a ``VecNormalize`` of recorded
    Tennis2D envs, so ``callback`` may be a :class:`TeacherTrainingCallback`."""
    venv = VecNormalize(make_tennis_vec_env(n_envs, seed, n_joints), norm_reward=False)
    model = PPO("MlpPolicy", venv, seed=seed, verbose=verbose, **{**PPO_KWARGS, **ppo_kwargs})
    return model.learn(total_timesteps, callback=callback, progress_bar=progress_bar)


def observation_normalizer(model: PPO):
    """The function that turns raw observations into what ``model`` was trained on."""
    env = model.get_env()
    if isinstance(env, VecNormalize):
        return env.normalize_obs
    return lambda obs: obs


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
        for _ in range(150):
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
