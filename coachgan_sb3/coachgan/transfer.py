"""CoachGAN on any arm env, in four calls: record the expert's ISV, fit a teacher on chosen ISV
columns, teach a student through an ISV map, score it::

    samples = record_isv(expert, expert_env, 2000, columns=["tool_tip"])
    teacher = fit_teacher(samples, n_steps=1500)
    student = teach_student(student_env, teacher, AnalyticFK(student_arm, point="tool_tip"))
    print(score(student, student_env, conditions))

The envs follow the arm-env protocol (:mod:`coachgan_sb3.coachgan.protocol`); the student's
env is never stepped until :func:`score` plays the student's poses in it. The ISV are read from
the ``info`` of each episode's last step, which is where this package's envs (and
``examples/coachgan_custom_arm.py``) keep them: an event's ISV stays in ``info`` from the step
it happened on. The task modules (:mod:`~coachgan_sb3.coachgan.tennis`,
:mod:`~coachgan_sb3.coachgan.reacher`) hold faster, task-specific versions of these stages for
the registered envs.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.base_class import BaseAlgorithm
from torch import nn

from coachgan_envs.checks import check_int
from coachgan_envs.datasets import minari_last_infos
from coachgan_sb3.coachgan.experts import NormalizedPolicy
from coachgan_sb3.coachgan.protocol import arm_env_description
from coachgan_sb3.coachgan.student import CoachGANStudent
from coachgan_sb3.coachgan.teacher import Teacher, fit_teachers

#: Offset of the seed of the validation conditions of :func:`teach_student` from its seed.
VALIDATION_SEED_OFFSET = 10_000

#: Which episodes count: the name of a bool in the last ``info``, or a function of that info.
Outcome = str | Callable[[dict[str, Any]], bool]


@dataclass(frozen=True)
class ISVSamples:
    """Recorded ISV: one row per kept episode, its condition and named ISV columns."""

    condition: np.ndarray  #: ``(n, condition_dim)``
    columns: dict[str, np.ndarray]  #: name -> ``(n, k)``

    def __len__(self) -> int:
        return self.condition.shape[0]

    def isv(self, names: Sequence[str] | None = None) -> np.ndarray:
        """The columns ``names`` (all, in recorded order, if ``None``) side by side."""
        names = list(self.columns) if names is None else list(names)
        unknown = [name for name in names if name not in self.columns]
        if unknown or not names:
            raise ValueError(f"ISV columns must be among {list(self.columns)}, got {names}")
        return np.concatenate([self.columns[name] for name in names], axis=1)

    @classmethod
    def from_minari(
        cls, dataset: Any, columns: Sequence[str], keep: Outcome = "is_success"
    ) -> ISVSamples:
        """The ISV of the episodes of a Minari dataset recorded with its infos
        (:func:`~coachgan_envs.datasets.record_minari_dataset`), as :func:`record_isv` records
        them from played episodes: the ``condition`` and ``columns`` entries of the ``info`` of
        each kept episode's last step.

        Args:
            dataset: a ``minari.MinariDataset``, the id of a local one or its path.
            columns: names of ``info`` entries to take as ISV (each a number or a flat array).
            keep: which episodes to take: the name of a bool in the last ``info`` (default
                ``"is_success"``) or a function of that ``info``.

        Raises:
            ValueError: if ``dataset`` is none of these or holds no infos, if ``columns`` is
                empty, or if a kept episode's last ``info`` lacks ``condition`` or a column, or
                holds a NaN "not yet" placeholder in one (its event did not happen: keep only
                episodes where it did).
        """
        columns = list(columns)
        if not columns:
            raise ValueError("columns must name at least one ISV entry of the dataset's infos")
        judge = _outcome(keep)
        conditions, rows = [], []
        infos = minari_last_infos(dataset)
        for i, info in enumerate(infos):
            if isinstance(keep, str) and keep not in info:
                raise ValueError(
                    f"keep {keep!r} is no entry of the last info of episode {i} of dataset; "
                    f"it has {sorted(info)}"
                )
            if not judge(info):
                continue
            values = _isv_values(info, ["condition", *columns], f"episode {i} of dataset")
            unset = [name for name in columns if not np.isfinite(values[name]).all()]
            if unset:
                raise ValueError(
                    f"episode {i} of dataset is kept but its {unset} are not finite (not yet "
                    "happened); keep only episodes whose ISV event happened"
                )
            conditions.append(values.pop("condition"))
            rows.append(values)
        if not conditions:  # and nothing says the width of the condition
            raise ValueError(f"keep={keep!r} keeps none of the {len(infos)} episodes of dataset")
        return cls._stack(conditions, rows, columns, conditions[0].size)

    @classmethod
    def _stack(
        cls,
        conditions: list[np.ndarray],
        rows: list[dict[str, np.ndarray]],
        columns: Sequence[str],
        condition_dim: int,
    ) -> ISVSamples:
        """Samples of one condition and one ``{column: values}`` row per kept episode."""
        n = len(conditions)
        return cls(
            condition=np.array(conditions).reshape(n, condition_dim),
            columns={
                name: np.array([row[name] for row in rows]).reshape(n, -1) for name in columns
            },
        )


def _isv_values(info: dict[str, Any], names: Sequence[str], episode: str) -> dict[str, np.ndarray]:
    """The entries ``names`` of an episode's last ``info`` as flat float64 arrays; a
    ValueError naming ``episode`` if some are missing."""
    missing = [name for name in names if name not in info]
    if missing:
        raise ValueError(f"the last info of {episode} has no {missing}; it has {sorted(info)}")
    return {name: np.atleast_1d(np.asarray(info[name], dtype=np.float64)) for name in names}


def _outcome(outcome: Outcome) -> Callable[[dict[str, Any]], bool]:
    if callable(outcome):
        return outcome
    return lambda info: bool(info[outcome])


def _acting(expert: Any) -> Any:
    """``expert`` with a ``predict`` on raw observations (an SB3 model trained behind
    ``VecNormalize`` normalises them as it was trained)."""
    if isinstance(expert, BaseAlgorithm):
        return NormalizedPolicy(expert)
    if not callable(getattr(expert, "predict", None)):
        raise ValueError(f"expert must have a predict(obs, deterministic) method, got {expert!r}")
    return expert


def _play(env: gym.Env, obs: Any, act: Callable[[Any], Any]) -> dict[str, Any]:
    """Play the episode ``env``'s last reset started (at ``obs``) to its end with ``act``;
    the ``info`` of its last step."""
    while True:
        obs, _, terminated, truncated, info = env.step(act(obs))
        if terminated or truncated:
            return info


def record_isv(
    expert: Any,
    env: gym.Env,
    n_episodes: int,
    columns: Sequence[str],
    keep: Outcome = "is_success",
    deterministic: bool = False,
    seed: int = 0,
) -> ISVSamples:
    """Play ``n_episodes`` episodes of ``env`` with ``expert`` and record the ISV of those it
    did well.

    Args:
        expert: an SB3 model (or anything with SB3's ``predict``) that plays ``env``.
        env: the expert's arm env (any control), with a time limit (``gym.make`` adds the
            registered one) or episodes that end by themselves.
        n_episodes: episodes to play, >= 1.
        columns: names of the ``info`` entries of an episode's last step to record as ISV
            (each a number or a flat array).
        keep: which episodes to record: the name of a bool in the last ``info`` (default
            ``"is_success"``) or a function of that ``info``.
        deterministic: the expert's deterministic actions; by default sampled, so the teacher
            sees the spread of the expert's good solutions rather than one per condition.
        seed: seed of the first reset (which seeds the episodes after it).

    Returns:
        The conditions (``env.unwrapped.condition`` of each kept episode) and ISV columns.
    """
    check_int("n_episodes", n_episodes)
    dim = arm_env_description(env, control=None).condition_dim
    columns = list(columns)
    if not columns:
        raise ValueError("columns must name at least one ISV entry of the env's info")
    act, kept = _acting(expert), _outcome(keep)
    conditions, rows = [], []
    for episode in range(n_episodes):
        obs, _ = env.reset(seed=seed if episode == 0 else None)
        condition = np.array(env.unwrapped.condition, dtype=np.float64)
        info = _play(env, obs, lambda o: act.predict(o, deterministic=deterministic)[0])
        if not kept(info):
            continue
        rows.append(_isv_values(info, columns, "a kept episode"))
        conditions.append(condition)
    return ISVSamples._stack(conditions, rows, columns, dim)


def fit_teacher(
    samples: ISVSamples,
    columns: Sequence[str] | None = None,
    n_steps: int = 1500,
    seed: int = 0,
    members: int = 3,
    **teacher_kwargs: Any,
) -> Teacher:
    """A teacher fitted for ``n_steps`` generator steps on the ISV ``columns`` of ``samples``
    (all of them if ``None``): ``members`` :class:`ConditionalWGANGP` starts judging together
    (a :class:`TeacherEnsemble`; one start, ``members=1``, is a plain ``ConditionalWGANGP``),
    by :func:`~coachgan_sb3.coachgan.teacher.fit_teachers`. ``teacher_kwargs`` go to each
    start's constructor. Seeded by ``seed``: the same samples give the same teacher."""
    isv = samples.isv(columns)
    if len(samples) < 2:
        raise ValueError(f"a teacher needs at least 2 recorded episodes, got {len(samples)}")
    return fit_teachers(samples.condition, isv, n_steps, members, seed, **teacher_kwargs)


def teach_student(
    env: gym.Env,
    teacher: Teacher,
    isv_map: nn.Module | str = "analytic",
    n_steps: int = 1500,
    seed: int = 0,
    restarts: int = 1,
    screen_steps: int = 500,
    **student_kwargs: Any,
) -> CoachGANStudent:
    """A :class:`CoachGANStudent` for ``env``'s arm, taught by ``teacher`` through ``isv_map``
    for ``n_steps`` gradient steps, never stepping ``env``; ``student_kwargs`` go to its
    constructor.

    With ``restarts`` > 1, that many students start from seeds ``seed, seed + 1, ...`` and
    learn ``screen_steps`` steps each; the one the teacher scores highest
    (:meth:`CoachGANStudent.verdict`) on 512 validation conditions drawn by ``env.reset()``
    learns on to ``n_steps``, the others are dropped. From some initial weights a generator
    settles on the wrong region for part of the condition space within its first few hundred
    steps, and the teacher sees it without a step in the env (issue 19: after 500 steps the
    reacher students that ended collapsed scored 0.77-0.84, the others 0.89-0.93).
    """
    check_int("restarts", restarts)
    screen = min(check_int("screen_steps", screen_steps), n_steps)
    students = [
        CoachGANStudent(
            "MlpPolicy", env, teacher=teacher, isv_map=isv_map, seed=seed + k, **student_kwargs
        ).learn(screen if restarts > 1 else n_steps)
        for k in range(restarts)
    ]
    if restarts == 1:
        return students[0]
    validation = []
    for i in range(512):
        env.reset(seed=seed + VALIDATION_SEED_OFFSET if i == 0 else None)
        validation.append(np.array(env.unwrapped.condition, dtype=np.float64))
    verdicts = [student.verdict(np.array(validation), seed=seed) for student in students]
    best = students[int(np.argmax(verdicts))]
    return best.learn(n_steps - screen, reset_num_timesteps=False) if n_steps > screen else best


def score(
    model: Any,
    env: gym.Env,
    conditions: np.ndarray,
    success: Outcome = "is_success",
    seed: int = 0,
) -> float:
    """The fraction of ``conditions`` on which ``model`` succeeds in ``env``, one episode each,
    started with ``reset(options={"condition": c})`` and judged by ``success`` (a bool of the
    last ``info``, or a function of it).

    A :class:`CoachGANStudent` commands one pose per condition (``sample_poses``, seeded) at
    every step: the pose it would be deployed with; any other model (an expert) acts with its
    deterministic ``predict`` on every observation.
    """
    conditions = np.asarray(conditions, dtype=np.float64)
    if isinstance(model, CoachGANStudent):
        arm = arm_env_description(env).arm
        poses = arm.normalize(model.sample_poses(conditions, seed=seed)).astype(np.float32)
        policies = [lambda obs, a=action: a for action in poses]
    else:
        act = _acting(model)
        policies = [lambda obs: act.predict(obs, deterministic=True)[0]] * len(conditions)
    judge, wins = _outcome(success), 0
    for i, (condition, policy) in enumerate(zip(conditions, policies, strict=True)):
        obs, _ = env.reset(seed=seed if i == 0 else None, options={"condition": condition})
        wins += judge(_play(env, obs, policy))
    return wins / len(conditions)
