"""The CoachGAN expert: SB3 PPO on Tennis2D in pose control, and its ISV dataset.

Pose control, because it is the interface the transfer targets: the expert, like the student,
names a pose for each ball, so its bat position at contact is a clean function of the launch
condition and the teacher learns exactly what a student can output. Velocity control (the
paper's MDP) leaves the bat moving at contact and PPO needs several times longer on it here.

The recipe (``coachgan_sb3/hyperparams/ppo.yml``, rl-zoo3's format, so that ``python -m
coachgan_sb3.zoo train --algo ppo --env Tennis2D-v0`` trains the same expert; measured in
``benchmarks/RESULTS.md``): 8 envs, observations normalised by ``VecNormalize``, an initial
action noise of ``exp(-1)``, a learning rate decaying linearly to 0, and a ``contact_bonus`` of
2 on top of the paper's eq. 6 reward; the bonus pays for the
interception itself, which is the skill CoachGAN transfers. PPO's interception rate wanders by a
few points between updates even late in training, so :func:`train_expert` keeps the weights
that intercepted most of a set of validation launches (:class:`KeepBestInterception`), and
stops as soon as a validation reaches the target (0.98 of 200 launches; the budget of 800k
steps is the cap): on seed 0 the validations read 0.93, 0.97 and 0.99 after 150k, 200k and
250k steps, then wandered between 0.945 and 0.99 for the next 550k.
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import VecEnv, VecNormalize

from coachgan_envs.checks import check_int
from coachgan_envs.tennis.court import LaunchRanges
from coachgan_envs.tennis.env import Tennis2DEnv
from coachgan_envs.wrappers import ISVRecorder
from coachgan_sb3.coachgan.experts import NormalizedPolicy
from coachgan_sb3.coachgan.tennis.evaluation import play_policy
from coachgan_sb3.hyperparams import model_kwargs, recipe

RECIPE = recipe("ppo", "Tennis2D-v0")
#: The expert's Tennis2D arguments but its arm's joints (``train_expert``'s ``n_joints``).
EXPERT_ENV_KWARGS = {k: v for k, v in RECIPE["env_kwargs"].items() if k != "n_joints"}
#: PPO's arguments; the learning rate decays linearly to 0 (PPO's late updates otherwise undo
#: some of what it learned).
PPO_KWARGS: dict[str, Any] = model_kwargs(RECIPE)


def make_tennis_vec_env(
    n_envs: int = 8, seed: int = 0, n_joints: int = 4, **env_kwargs: Any
) -> VecEnv:
    """The recipe's training envs: SB3's ``make_vec_env`` of ``Tennis2D-v0`` with the recipe's
    arguments and an :class:`ISVRecorder` around each env's ``Monitor``.

    A name of its own only for the recipe's arguments, so that :func:`train_expert` and
    :func:`~coachgan_sb3.coachgan.tennis.isv_data.record_isv` build their envs in one place.

    Args:
        n_envs: envs of the ``DummyVecEnv``.
        seed: env ``i``'s first reset (and action space) is seeded ``seed + i``.
        n_joints: joints of the arm.
        env_kwargs: more Tennis2D arguments, over :data:`EXPERT_ENV_KWARGS`.

    Returns:
        The vector env; ``venv.env_method("dataset")`` gives each env's recorded episodes.
    """
    kwargs = {**EXPERT_ENV_KWARGS, "n_joints": n_joints, **env_kwargs}
    return make_vec_env("Tennis2D-v0", n_envs, seed, env_kwargs=kwargs, wrapper_class=ISVRecorder)


#: Seed of the validation launches of :func:`train_expert` (the transfer benchmark's held-out
#: launches use another).
VALIDATION_SEED = 2_024
#: The recipe's validation (:class:`TennisValidation`, :func:`train_expert`): launches per
#: evaluation, env steps between evaluations, and the interception that ends training.
VALIDATION_LAUNCHES, VALIDATION_FREQ, TARGET_INTERCEPTION = 200, 50_000, 0.98


def train_expert(
    total_timesteps: int = RECIPE["n_timesteps"],
    n_envs: int = RECIPE["n_envs"],
    seed: int = 0,
    n_joints: int = RECIPE["env_kwargs"]["n_joints"],
    callback: BaseCallback | list[BaseCallback] | None = None,
    progress_bar: bool = False,
    verbose: int = 0,
    validation_launches: int = VALIDATION_LAUNCHES,
    eval_freq: int = VALIDATION_FREQ,
    target_interception: float | None = TARGET_INTERCEPTION,
    env_kwargs: dict[str, Any] | None = None,
    **ppo_kwargs: Any,
) -> PPO:
    """Train the PPO expert; its env (``model.get_env()``) is a ``VecNormalize`` of recorded
    Tennis2D envs, so ``callback`` may be a :class:`TeacherTrainingCallback`.

    With ``validation_launches > 0`` the returned model holds the weights (and observation
    statistics) that intercepted the most of that many validation launches, evaluated every
    ``eval_freq`` steps and at the end, and training stops at the first validation that
    reaches ``target_interception`` (``None``: never; ``total_timesteps`` is then the whole
    budget, otherwise its cap); ``validation_launches=0`` returns the last weights after
    ``total_timesteps``. ``env_kwargs`` are more Tennis2D arguments (e.g. ``link_lengths``)
    for the training and validation envs.
    """
    env_kwargs = env_kwargs or {}
    venv = VecNormalize(
        make_tennis_vec_env(n_envs, seed, n_joints, **env_kwargs), **RECIPE["normalize"]
    )
    model = PPO("MlpPolicy", venv, seed=seed, verbose=verbose, **{**PPO_KWARGS, **ppo_kwargs})
    if callback is None:
        callbacks = []
    elif isinstance(callback, list):
        callbacks = list(callback)  # a copy: the validation callback is not the caller's
    else:
        callbacks = [callback]
    if validation_launches:
        callbacks.append(
            TennisValidation(validation_launches, eval_freq, target_interception, verbose)
        )
    return model.learn(total_timesteps, callback=callbacks, progress_bar=progress_bar)


class KeepBestInterception(BaseCallback):
    """Every ``eval_freq`` env steps and at the end of training, play ``launches`` on ``env``
    with the deterministic policy; stop training when an evaluation reaches ``target``; when
    training ends, restore the weights and observation statistics that intercepted the most.

    Args:
        env: an unwrapped Tennis2D env with the training env's arm and control.
        launches: ``(n, 5)`` validation launch conditions.
        eval_freq: env steps (summed over the vectorised envs) between evaluations.
        target: the interception (of ``launches``) that ends training, in ``(0, 1]``; ``None``:
            train for the whole budget.
        verbose: 1 prints every evaluation.
    """

    def __init__(
        self,
        env: Tennis2DEnv,
        launches: np.ndarray,
        eval_freq: int,
        target: float | None = None,
        verbose: int = 0,
    ) -> None:
        super().__init__(verbose)
        if target is not None and not 0.0 < target <= 1.0:
            raise ValueError(f"target must be None or in (0, 1], got {target!r}")
        self.env, self.launches, self.eval_freq, self.target = env, launches, eval_freq, target
        self.best_interception = -1.0
        self.history: list[tuple[int, float]] = []  # (num_timesteps, interception)

    def _on_training_start(self) -> None:
        # Every learn() keeps the best of its own evaluations.
        self._next = self.num_timesteps + self.eval_freq
        self.best_interception = -1.0
        self._best_state: tuple[dict, Any] | None = None

    def _evaluate(self) -> None:
        score = play_policy(NormalizedPolicy(self.model), self.env, self.launches)["interception"]
        self.history.append((self.num_timesteps, score))
        if self.verbose:
            print(f"step {self.num_timesteps}: validation interception {score:.3f}")
        if score > self.best_interception:
            self.best_interception = score
            venv = self.model.get_env()
            obs_rms = venv.obs_rms if isinstance(venv, VecNormalize) else None
            self._best_state = (
                copy.deepcopy(self.model.policy.state_dict()),
                copy.deepcopy(obs_rms),
            )

    def _on_step(self) -> bool:
        if self.num_timesteps >= self._next:
            self._next += self.eval_freq
            self._evaluate()
            return self.target is None or self.history[-1][1] < self.target
        return True

    def _on_training_end(self) -> None:
        if not self.history or self.history[-1][0] != self.num_timesteps:
            self._evaluate()
        state, obs_rms = self._best_state
        self.model.policy.load_state_dict(state)
        if obs_rms is not None:
            self.model.get_env().obs_rms = obs_rms
        self.logger.record("eval/best_validation_interception", self.best_interception)


class TennisValidation(KeepBestInterception):
    """:class:`KeepBestInterception` on ``validation_launches`` launches drawn with
    :data:`VALIDATION_SEED`, its env made like the training env (its registered arguments): the
    recipe file's ``callback`` (rl-zoo3 makes it by name), and :func:`train_expert`'s.

    Args:
        validation_launches: launches of each evaluation, >= 1.
        eval_freq: env steps (summed over the vectorised envs) between evaluations.
        target: the interception that ends training, in ``(0, 1]``; ``None``: never.
        verbose: 1 prints every evaluation.
    """

    def __init__(
        self,
        validation_launches: int = VALIDATION_LAUNCHES,
        eval_freq: int = VALIDATION_FREQ,
        target: float | None = TARGET_INTERCEPTION,
        verbose: int = 0,
    ) -> None:
        check_int("validation_launches", validation_launches, minimum=1)
        launches = LaunchRanges().sample(
            np.random.default_rng(VALIDATION_SEED), validation_launches
        )
        super().__init__(None, launches, eval_freq, target, verbose)

    def _init_callback(self) -> None:
        # The training env's own arguments (arm, control), without its render mode
        spec = self.training_env.get_attr("spec", indices=[0])[0]
        kwargs = {k: v for k, v in spec.kwargs.items() if k != "render_mode"}
        self.env = Tennis2DEnv(**kwargs)
