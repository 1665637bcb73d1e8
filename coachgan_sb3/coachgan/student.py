"""CoachGANStudent: teach a differently shaped arm through a teacher, without the task."""

from __future__ import annotations

import io
import pathlib
import time
from typing import Any, ClassVar, TypeVar

import numpy as np
import torch
from gymnasium import spaces
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import GymEnv, MaybeCallback, Schedule
from stable_baselines3.common.vec_env import VecEnv, VecNormalize, is_vecenv_wrapped
from torch import nn

from coachgan_envs.arm import ArmSpec
from coachgan_envs.arm3d import Arm3DSpec
from coachgan_envs.checks import check_int, check_number
from coachgan_sb3.checks import check_base_arguments, check_env_to_learn
from coachgan_sb3.coachgan.isv_maps import AnalyticFK, AnalyticFK3D
from coachgan_sb3.coachgan.policies import CoachGANPolicy
from coachgan_sb3.coachgan.protocol import arm_env_description
from coachgan_sb3.coachgan.teacher import ConditionalWGANGP, TeacherEnsemble
from coachgan_sb3.nn import as_float_tensor, frozen, saturation_penalty
from coachgan_sb3.serialization import CheckedLoad, build_module, module_spec

SelfCoachGANStudent = TypeVar("SelfCoachGANStudent", bound="CoachGANStudent")

LOSSES = ("normalized", "wgan", "distance")


def _differences(ours: dict[str, Any], theirs: dict[str, Any]) -> str:
    """``"key ours against theirs"`` for every entry that differs (two arms' ``to_dict()``; a
    key only one of them has, as a planar and a 3D arm, is ``None`` in the other)."""
    keys = [*ours, *(k for k in theirs if k not in ours)]
    return ", ".join(
        f"{k} {ours.get(k)} against {theirs.get(k)}" for k in keys if ours.get(k) != theirs.get(k)
    )


def _arm_from_dict(config: dict[str, Any]) -> ArmSpec | Arm3DSpec:
    """The arm of an ``arm_config``: an :class:`Arm3DSpec`'s ``to_dict()`` has ``offsets``, an
    :class:`ArmSpec`'s has not."""
    return Arm3DSpec.from_dict(config) if "offsets" in config else ArmSpec.from_dict(config)


class CoachGANStudent(CheckedLoad, BaseAlgorithm):
    """CoachGAN student (Mounsif et al., ICINCO 2020, eq. 3).

    A conditional generator ``G_S(c, z)`` proposes a pose for the student's arm for each task
    condition ``c`` (a ball launch, a reacher's target); a differentiable ISV map ``R_ISV``
    turns the pose into what the teacher judges (bat position, rebound velocity, fingertip
    position) and the generator descends the teacher's verdict. The student never steps its
    env: the env only supplies the spaces, the arm geometry and conditions, drawn by
    ``reset()`` into a pool before training.

    The env follows the arm-env protocol (:mod:`coachgan_sb3.coachgan.protocol`): ``arm``
    (its :class:`~coachgan_envs.arm.ArmSpec`, or :class:`~coachgan_envs.arm3d.Arm3DSpec` for a
    3D arm), ``control="pose"``, ``condition_space`` (a
    ``Box`` bounding the condition) and ``condition_slice`` (where the condition sits in its
    flat ``Box`` observation). A student learns for one arm: ``set_env`` and
    ``load(path, env=...)`` refuse an env whose arm or condition space differs from its own.

    The teacher, the ISV map and the env are held against each other at construction (and
    load): the ISV map's kinematics must be of the env's arm, the teacher's ``condition_dim``
    the env's condition size and its ISV size the ISV map's output size. A teacher that was
    never fitted is accepted at construction (it may be fitted before the student learns) and
    refused by ``learn``.

    One timestep of ``learn(total_timesteps)`` is one gradient step of the generator on a batch
    of ``batch_size`` (condition, noise) samples; callbacks are called once per gradient step
    (so ``EvalCallback(eval_freq=k)`` evaluates every ``k`` gradient steps).

    Args:
        policy: ``"MlpPolicy"`` or a :class:`CoachGANPolicy` subclass.
        env: the student's env, a pose-control env as described above (e.g.
            ``gym.make("Tennis2D-v0", n_joints=5, control="pose")`` or
            ``gym.make("PlanarReacher-v0", n_links=3, control="pose")``); one env, not several,
            and not under ``VecNormalize`` (the teacher judges raw conditions, and the student
            never steps its env, so there is nothing to normalise). ``None`` only when loading.
        teacher: the trained :class:`ConditionalWGANGP` teacher (kept frozen), with
            ``condition_dim`` the size of the env's condition and ISV of the ISV map's size.
            Needed to learn, fitted by then; a loaded model carries its teacher.
        isv_map: module ``(condition, joint_angles) -> isv`` matching the teacher's ISV, whose
            kinematics (:class:`~coachgan_sb3.coachgan.isv_maps.AnalyticFK`,
            :class:`~coachgan_sb3.coachgan.isv_maps.LearnedFK`) are of the env's arm, or
            ``"analytic"`` for the analytic forward kinematics of the env's arm
            (:class:`~coachgan_sb3.coachgan.isv_maps.AnalyticFK`'s tool centre for a planar arm,
            :class:`~coachgan_sb3.coachgan.isv_maps.AnalyticFK3D`'s tool point for a 3D one).
        loss: ``"wgan"`` (default): the WGAN generator loss ``-S``, ``S`` the teacher's score
            normalised so that expert ISV score 1 on average and uninformed guesses 0;
            ``"normalized"``: paper eq. 3, ``mean((S - 1)^2)``; ``"distance"``: the alternative
            the paper set aside, the squared distance between the student's ISV and the fake
            expert's ``G_T(c, z)`` for the same noise (no critic involved). ``"wgan"`` is the
            default because it transfers better (``benchmarks/RESULTS.md``: 0.91 against 0.68
            interception): a critic's score is unbounded, and eq. 3 stops pushing a student
            as soon as its score reaches the expert's *average*, parking it on the rim of the
            region the critic prefers rather than at its centre.
        distance_warmup: gradient steps (>= 0) that descend the ``"distance"`` loss before
            ``loss`` takes over, starting the generator near the fake expert's solution for
            every condition. 0 (default): ``loss`` from the start. On the reachers it did not
            add to the saturation penalty and the screened restarts of
            :func:`~coachgan_sb3.coachgan.transfer.teach_student` (``benchmarks/RESULTS.md``).
        saturation_penalty: weight (>= 0, finite) of a penalty added to every loss, the squared
            excess of the generator's pre-``tanh`` outputs over 2.5 (1.3% of a joint's half
            range from its limit; :func:`~coachgan_sb3.nn.saturation_penalty`). Without it a
            generator can push a joint into ``tanh``'s flat tail, where its gradient vanishes,
            and keep the arm folded at a limit for every condition that needs it unfolded (the
            4-link reacher student of issue 19 held its distal joints at 172 degrees for the
            far goals). 0 turns it off.
        learning_rate: Adam learning rate, finite and > 0 (or a schedule, whose value at the
            start, progress 1, is checked).
        batch_size: (condition, noise) samples per gradient step, >= 1.
        n_conditions: launch conditions drawn from the env by ``reset()`` before learning, >= 1.
        policy_kwargs: extra arguments of the policy (``net_arch``, ``latent_dim``, ...).
        stats_window_size: window of the logged averages, >= 1.
        tensorboard_log: tensorboard log folder (None: no tensorboard).
        verbose: 0 silent, 1 training info.
        seed: random seed, an int in ``[0, 2**32 - 1]`` or None.
        device: torch device (``"auto"``, ``"cpu"``, ``"cuda"``).
        _init_setup_model: build the networks at construction.
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {"MlpPolicy": CoachGANPolicy}
    policy: CoachGANPolicy

    def __init__(
        self,
        policy: str | type[CoachGANPolicy],
        env: GymEnv | str | None,
        teacher: ConditionalWGANGP | TeacherEnsemble | None = None,
        isv_map: nn.Module | str = "analytic",
        loss: str = "wgan",
        distance_warmup: int = 0,
        saturation_penalty: float = 1.0,
        learning_rate: float | Schedule = 1e-3,
        batch_size: int = 256,
        n_conditions: int = 4096,
        policy_kwargs: dict[str, Any] | None = None,
        stats_window_size: int = 100,
        tensorboard_log: str | None = None,
        verbose: int = 0,
        seed: int | None = None,
        device: torch.device | str = "auto",
        _init_setup_model: bool = True,
    ) -> None:
        if loss not in LOSSES:
            raise ValueError(f"loss must be one of {LOSSES}, got {loss!r}")
        check_base_arguments(learning_rate, stats_window_size, verbose, seed)
        for name, value in (("batch_size", batch_size), ("n_conditions", n_conditions)):
            check_int(name, value)
        check_int("distance_warmup", distance_warmup, minimum=0)
        saturation_penalty = check_number("saturation_penalty", saturation_penalty, low=0.0)
        if teacher is not None and not isinstance(teacher, ConditionalWGANGP | TeacherEnsemble):
            raise TypeError(
                "teacher must be a ConditionalWGANGP or a TeacherEnsemble, got "
                f"{type(teacher).__name__}"
            )
        if not (isinstance(isv_map, nn.Module) or isv_map == "analytic"):
            raise ValueError(f"isv_map must be a torch module or 'analytic', got {isv_map!r}")
        if env is None and _init_setup_model:
            raise ValueError(
                "CoachGANStudent needs an env: it supplies the arm, the spaces and the "
                "conditions (a saved student loads with CoachGANStudent.load)"
            )
        super().__init__(
            policy,
            env,
            learning_rate,
            policy_kwargs=policy_kwargs,
            stats_window_size=stats_window_size,
            tensorboard_log=tensorboard_log,
            verbose=verbose,
            device=device,
            support_multi_env=False,
            seed=seed,
            supported_action_spaces=(spaces.Box,),
        )
        self.teacher, self.isv_map = teacher, isv_map
        self.loss, self.batch_size, self.n_conditions = loss, batch_size, n_conditions
        self.distance_warmup = distance_warmup
        self.saturation_penalty = saturation_penalty
        self._conditions: torch.Tensor | None = None
        self.condition_slice: list[int] | None = None
        if self.env is not None:
            vars(self).update(self._describe_env(self.env))
        if _init_setup_model:
            self._setup_model()

    @staticmethod
    def _wrap_env(env: GymEnv, verbose: int = 0, monitor_wrapper: bool = True) -> VecEnv:
        # Every env comes in here (construction and set_env, so load too), before SB3's own
        # checks, whose AssertionError on, say, a Discrete action space would not say what
        # the student needs
        if isinstance(env, VecEnv) and is_vecenv_wrapped(env, VecNormalize):
            raise ValueError(
                "the student's env must not be wrapped in VecNormalize: the student draws raw "
                "conditions from env.reset() for a teacher that learned on raw conditions, and "
                "it never steps its env, so there is nothing to normalise; pass the env "
                "without VecNormalize"
            )
        env = BaseAlgorithm._wrap_env(env, verbose, monitor_wrapper)
        if env.num_envs != 1:
            raise ValueError(f"the student takes one env, got a VecEnv of {env.num_envs}")
        arm = arm_env_description(env).arm
        if env.action_space.shape != (arm.n_joints,):
            raise ValueError(
                f"the env's action space {env.action_space} does not match its "
                f"{arm.n_joints}-joint arm"
            )
        return env

    @staticmethod
    def _describe_env(env: VecEnv) -> dict[str, Any]:
        """What the student takes from its (checked) env: the arm's geometry, the condition's
        bounds and its place in the observation (the arm-env protocol)."""
        description = arm_env_description(env)
        return {
            "arm_config": description.arm.to_dict(),
            "condition_low": description.condition_space.low.tolist(),
            "condition_high": description.condition_space.high.tolist(),
            "condition_slice": list(description.condition_slice),
        }

    def set_env(self, env: GymEnv, force_reset: bool = True) -> None:
        """Set the env the conditions are drawn from; the next ``learn`` draws its pool again.

        Args:
            env: an env of the student's arm and condition space (a student learns for one
                arm), with the spaces it was built with.
            force_reset: see SB3's ``BaseAlgorithm.set_env``.
        """
        env = self._wrap_env(env, self.verbose)
        for name, value in self._describe_env(env).items():
            # The policy resolves the slice (files saved before every arm env had one say None)
            own = (
                list(self.policy.condition_slice)
                if name == "condition_slice"
                else getattr(self, name)
            )
            if value == own:
                continue
            if name == "arm_config":
                raise ValueError(
                    f"the env's arm differs from the student's: {_differences(value, own)}; a "
                    "student learns for one arm, give it an env of that arm"
                )
            raise ValueError(f"the env's {name} {value} differs from the student's {own}")
        super().set_env(env, force_reset)
        self._conditions = None

    @classmethod
    def load(  # type: ignore[override]
        cls: type[SelfCoachGANStudent],
        path: str | pathlib.Path | io.BufferedIOBase,
        env: GymEnv | None = None,
        device: torch.device | str = "auto",
        custom_objects: dict[str, Any] | None = None,
        print_system_info: bool = False,
        force_reset: bool = True,
        **kwargs: Any,
    ) -> SelfCoachGANStudent:
        """SB3's ``load`` (same parameters); ``env`` must be of the saved student's arm and
        condition space (see :meth:`set_env`)."""
        # Loaded without the env, then given it, so that set_env holds it against the saved arm
        model = super().load(
            path, None, device, custom_objects, print_system_info, force_reset, **kwargs
        )
        if env is not None:
            model.set_env(env, force_reset)
        return model

    def _setup_model(self) -> None:
        self._setup_lr_schedule()
        self.set_random_seed(self.seed)
        self.arm = _arm_from_dict(self.arm_config)
        self.arm_config = self.arm.to_dict()  # in today's keys, for files saved with older ones
        limits = torch.as_tensor(self.arm.limits_array, dtype=torch.float32, device=self.device)
        self._q_low, self._q_half = limits[:, 0], (limits[:, 1] - limits[:, 0]) / 2
        self.policy = self.policy_class(
            self.observation_space,
            self.action_space,
            self.lr_schedule,
            condition_low=self.condition_low,
            condition_high=self.condition_high,
            condition_slice=self.condition_slice,
            **self.policy_kwargs,
        ).to(self.device)
        # A loaded model rebuilds its teacher and ISV map from their specs; set_parameters then
        # fills in their weights.
        if self.teacher is None and getattr(self, "teacher_spec", None) is not None:
            self.teacher = build_module(self.teacher_spec)
        if isinstance(self.isv_map, str):
            spec = getattr(self, "isv_map_spec", None)
            if spec:
                self.isv_map = build_module(spec)
            elif isinstance(self.arm, Arm3DSpec):
                self.isv_map = AnalyticFK3D(self.arm)
            else:
                self.isv_map = AnalyticFK(self.arm)
        self.isv_map = self.isv_map.to(self.device).eval()
        self.isv_map_spec = module_spec(self.isv_map)
        if self.teacher is not None:
            self.teacher = self.teacher.to(self.device).eval()
            self.teacher_spec = module_spec(self.teacher)
        self._check_isv_map_and_teacher()

    def _check_isv_map_and_teacher(self) -> None:
        """Refuse kinematics of another arm than the env's, and a teacher that judges another
        condition or ISV size than the student would show it."""
        for module in self.isv_map.modules():
            arm = getattr(module, "arm", None)
            if isinstance(arm, ArmSpec | Arm3DSpec) and arm.to_dict() != self.arm_config:
                raise ValueError(
                    f"isv_map's {type(module).__name__} is built for another arm than the env's: "
                    f"{_differences(arm.to_dict(), self.arm_config)}; build it from the env's "
                    "arm (env.unwrapped.arm)"
                )
        if self.teacher is None:
            return
        condition_dim = self.policy.condition_dim
        if self.teacher.condition_dim != condition_dim:
            raise ValueError(
                f"the teacher's condition_dim ({self.teacher.condition_dim}) must equal the env's "
                f"condition size ({condition_dim}, from its condition_space)"
            )
        # One condition and pose through the map: the size of the ISV the teacher would judge
        q = self.pose_to_joint_angles(torch.zeros(1, self.arm.n_joints, device=self.device))
        try:
            with torch.no_grad():
                isv = self.isv_map(self.policy.condition_mid[None], q)
        except RuntimeError as exc:
            raise ValueError(
                f"the isv_map cannot map a condition of size {condition_dim} and "
                f"{self.arm.n_joints} joint angles: {exc}"
            ) from exc
        if isv.shape != (1, self.teacher.isv_dim):
            raise ValueError(
                f"the isv_map gives ISV of size {isv.shape[-1]}, the teacher judges ISV of size "
                f"{self.teacher.isv_dim} (its sample_dim, or its isv_transform's output size)"
            )
        uses_distance = self.loss == "distance" or self.distance_warmup > 0
        if uses_distance and self.teacher.latent_dim != self.policy.latent_dim:
            raise ValueError(
                "the distance loss (loss='distance' or distance_warmup > 0) feeds the same "
                "noise to student and fake expert: the policy's "
                f"latent_dim ({self.policy.latent_dim}) must equal the teacher's "
                f"({self.teacher.latent_dim})"
            )

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "teacher", "isv_map", "_conditions", "arm"]

    def _get_torch_save_params(self) -> tuple[list[str], list[str]]:
        names = ["policy", "policy.optimizer", "isv_map"]
        return names + (["teacher"] if self.teacher is not None else []), []

    # --- training ------------------------------------------------------------------------------

    def pose_to_joint_angles(self, actions: torch.Tensor) -> torch.Tensor:
        """Joint angles (rad) for normalised pose actions in ``[-1, 1]``."""
        return self._q_low + (actions + 1.0) * self._q_half

    def sample_poses(
        self, conditions: np.ndarray, deterministic: bool = False, seed: int = 0
    ) -> np.ndarray:
        """One pose (joint angles, rad, float64) per condition ``(n, condition_dim)`` from the
        generator: with noise ``z`` drawn from a torch generator seeded ``seed``, or ``z = 0``
        if ``deterministic`` (what ``predict(obs, deterministic=True)`` commands)."""
        policy = self.policy
        c = as_float_tensor(conditions, device=policy.device)
        if c.ndim != 2 or c.shape[1] != policy.condition_dim:
            raise ValueError(
                f"conditions must have shape (n, {policy.condition_dim}), got {tuple(c.shape)}"
            )
        z = torch.zeros(c.shape[0], policy.latent_dim)
        if not deterministic:
            gen = torch.Generator().manual_seed(seed)
            z = torch.randn(c.shape[0], policy.latent_dim, generator=gen)
        with torch.no_grad():
            q = self.pose_to_joint_angles(policy.generate(c, z.to(policy.device)))
        return q.cpu().numpy().astype(np.float64)

    def verdict(self, conditions: np.ndarray, seed: int = 0) -> float:
        """The teacher's mean normalised score (1: as the expert's own ISV, 0: as uninformed
        guesses) of the ISV of one sampled pose per condition (``sample_poses``): how well
        the student pleases its teacher, without a step in any env."""
        q = torch.as_tensor(self.sample_poses(conditions, seed=seed), device=self.device)
        c = as_float_tensor(conditions, device=self.device)
        with torch.no_grad():
            return self.teacher.score(c, self.isv_map(c, q.float())).mean().item()

    def _draw_conditions(self) -> None:
        """Conditions from ``n_conditions`` env resets (the env is never stepped)."""
        obs = np.concatenate([self.env.reset() for _ in range(self.n_conditions)])
        condition = self.policy.extract_condition(obs)
        self._conditions = torch.as_tensor(condition, dtype=torch.float32, device=self.device)

    def student_loss(
        self, condition: torch.Tensor, z: torch.Tensor, loss: str | None = None
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """The ``loss`` (the student's own if ``None``) of a batch, with the saturation
        penalty, and the teacher's normalised scores of its ISV."""
        loss = self.loss if loss is None else loss
        u = self.policy.preactivation(condition, z)
        q = self.pose_to_joint_angles(torch.tanh(u))
        isv = self.isv_map(condition, q)
        score = self.teacher.score(condition, isv)
        if loss == "normalized":
            value = ((score - 1.0) ** 2).mean()
        elif loss == "wgan":
            value = -score.mean()
        else:
            target = self.teacher.isv(condition, self.teacher.generate(condition, z))
            value = ((isv - target) ** 2).sum(dim=-1).mean()
        if self.saturation_penalty:
            value = value + self.saturation_penalty * saturation_penalty(u)
        return value, score

    def train(self, gradient_steps: int) -> None:
        self.policy.set_training_mode(True)
        self._update_learning_rate(self.policy.optimizer)
        losses, scores = [], []
        for step in range(self._n_updates, self._n_updates + gradient_steps):
            idx = torch.randint(self._conditions.shape[0], (self.batch_size,), device=self.device)
            z = torch.randn(self.batch_size, self.policy.latent_dim, device=self.device)
            mode = "distance" if step < self.distance_warmup else self.loss
            # The teacher and the ISV map pass gradients on but are not trained here.
            with frozen(self.teacher, self.isv_map):
                loss, score = self.student_loss(self._conditions[idx], z, mode)
                self.policy.optimizer.zero_grad(set_to_none=True)
                loss.backward()
            self.policy.optimizer.step()
            losses.append(loss.item())
            scores.append(score.mean().item())
        self._n_updates += gradient_steps
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        self.logger.record("train/student_loss", float(np.mean(losses)))
        self.logger.record("train/teacher_score", float(np.mean(scores)))

    def learn(
        self: SelfCoachGANStudent,
        total_timesteps: int,
        callback: MaybeCallback = None,
        log_interval: int = 100,
        tb_log_name: str = "CoachGANStudent",
        reset_num_timesteps: bool = True,
        progress_bar: bool = False,
    ) -> SelfCoachGANStudent:
        check_env_to_learn(self)
        if self.teacher is None:
            raise ValueError("CoachGANStudent needs a teacher to learn: pass teacher=...")
        if not self.teacher.fitted:
            raise ValueError(
                "the teacher has never been fitted, so its scores mean nothing yet: train it "
                "with teacher.fit(conditions, samples, n_steps) (or a TeacherTrainingCallback) "
                "before the student learns"
            )
        total_timesteps, callback = self._setup_learn(
            total_timesteps, callback, reset_num_timesteps, tb_log_name, progress_bar
        )
        if self._conditions is None:
            self._draw_conditions()
        callback.on_training_start(locals(), globals())
        while self.num_timesteps < total_timesteps:
            self.train(gradient_steps=1)
            self.num_timesteps += 1
            self._update_current_progress_remaining(self.num_timesteps, total_timesteps)
            callback.update_locals(locals())
            if not callback.on_step():
                break
            if log_interval and self.num_timesteps % log_interval == 0:
                self._dump_logs()
        callback.on_training_end()
        return self

    def _dump_logs(self) -> None:
        elapsed = max((time.time_ns() - self.start_time) / 1e9, 1e-9)
        steps = self.num_timesteps - self._num_timesteps_at_start
        self.logger.record("time/gradient_steps_per_second", int(steps / elapsed))
        self.logger.record("time/time_elapsed", int(elapsed), exclude="tensorboard")
        self.logger.record("time/total_timesteps", self.num_timesteps, exclude="tensorboard")
        self.logger.dump(step=self.num_timesteps)
