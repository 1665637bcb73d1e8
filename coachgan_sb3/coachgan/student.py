"""CoachGANStudent: teach a differently shaped arm through a teacher, without the task."""

from __future__ import annotations

import time
from typing import Any, ClassVar, TypeVar

import numpy as np
import torch
from gymnasium import spaces
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import GymEnv, MaybeCallback, Schedule
from torch import nn

from coachgan_envs.arm import ArmSpec
from coachgan_envs.checks import check_int
from coachgan_sb3.coachgan.policies import CoachGANPolicy
from coachgan_sb3.gan import ConditionalWGANGP
from coachgan_sb3.isv import AnalyticFK
from coachgan_sb3.serialization import build_module, module_spec
from coachgan_sb3.utils import frozen

SelfCoachGANStudent = TypeVar("SelfCoachGANStudent", bound="CoachGANStudent")

LOSSES = ("normalized", "wgan", "distance")


class CoachGANStudent(BaseAlgorithm):
    """CoachGAN student (Mounsif et al., ICINCO 2020, eq. 3).

    A conditional generator ``G_S(c, z)`` proposes a pose for the student's arm for each task
    condition ``c`` (a ball launch, a reacher's target); a differentiable ISV map ``R_ISV``
    turns the pose into what the teacher judges (bat position, rebound velocity, fingertip
    position) and the generator descends the teacher's verdict. The student never steps its
    env: the env only supplies the spaces, the arm geometry and conditions, drawn by
    ``reset()`` into a pool before training.

    The env must have the attributes ``control`` (``"pose"``), ``arm`` (its
    :class:`~coachgan_envs.arm.ArmSpec`) and ``condition_space`` (a ``Box`` bounding the
    condition), and a flat ``Box`` observation holding the condition: at the entries
    ``condition_slice = (start, stop)`` when the env has that attribute (PlanarReacher: its
    target), else in its last entries (Tennis2D).

    One timestep of ``learn(total_timesteps)`` is one gradient step of the generator on a batch
    of ``batch_size`` (condition, noise) samples; callbacks are called once per gradient step
    (so ``EvalCallback(eval_freq=k)`` evaluates every ``k`` gradient steps).

    Args:
        policy: ``"MlpPolicy"`` or a :class:`CoachGANPolicy` subclass.
        env: the student's env, a pose-control env as described above (e.g.
            ``gym.make("Tennis2D-v0", n_joints=5, control="pose")`` or
            ``gym.make("PlanarReacher-v0", n_links=3, control="pose")``); one env, not several.
        teacher: the trained :class:`ConditionalWGANGP` teacher (kept frozen). Needed to learn;
            a loaded model carries its teacher.
        isv_map: module ``(condition, joint_angles) -> isv`` matching the teacher's ISV, or
            ``"analytic"`` for the analytic forward kinematics of the env's arm.
        loss: ``"wgan"`` (default): the WGAN generator loss ``-S``, ``S`` the teacher's score
            normalised so that expert ISV score 1 on average and uninformed guesses 0;
            ``"normalized"``: paper eq. 3, ``mean((S - 1)^2)``; ``"distance"``: the alternative
            the paper set aside, the squared distance between the student's ISV and the fake
            expert's ``G_T(c, z)`` for the same noise (no critic involved). ``"wgan"`` is the
            default because it transfers better (``benchmarks/RESULTS.md``: 0.91 against 0.68
            interception): a critic's score is unbounded, and eq. 3 stops pushing a student
            as soon as its score reaches the expert's *average*, parking it on the rim of the
            region the critic prefers rather than at its centre.
        learning_rate: Adam learning rate (float or schedule).
        batch_size: (condition, noise) samples per gradient step.
        n_conditions: launch conditions drawn from the env by ``reset()`` before learning.
        policy_kwargs: extra arguments of the policy (``net_arch``, ``latent_dim``, ...).
        stats_window_size: window of the logged averages.
        tensorboard_log: tensorboard log folder (None: no tensorboard).
        verbose: 0 silent, 1 training info.
        seed: random seed.
        device: torch device (``"auto"``, ``"cpu"``, ``"cuda"``).
        _init_setup_model: build the networks at construction.
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {"MlpPolicy": CoachGANPolicy}
    policy: CoachGANPolicy

    def __init__(
        self,
        policy: str | type[CoachGANPolicy],
        env: GymEnv | str | None,
        teacher: ConditionalWGANGP | None = None,
        isv_map: nn.Module | str = "analytic",
        loss: str = "wgan",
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
        if isinstance(learning_rate, float | int) and not learning_rate > 0:
            raise ValueError(f"learning_rate must be > 0, got {learning_rate!r}")
        for name, value in (("batch_size", batch_size), ("n_conditions", n_conditions)):
            check_int(name, value)
        if teacher is not None and not isinstance(teacher, ConditionalWGANGP):
            raise TypeError(f"teacher must be a ConditionalWGANGP, got {type(teacher).__name__}")
        if not (isinstance(isv_map, nn.Module) or isv_map == "analytic"):
            raise ValueError(f"isv_map must be a torch module or 'analytic', got {isv_map!r}")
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
        self._conditions: torch.Tensor | None = None
        self.condition_slice: list[int] | None = None
        if self.env is not None:
            self._read_env()
        if _init_setup_model:
            self._setup_model()

    def _read_env(self) -> None:
        """Arm geometry, condition bounds and location of the env (all that is taken from it)."""
        (control,) = self.env.get_attr("control")
        if control != "pose":
            raise ValueError(f"the student's env must use control='pose', got {control!r}")
        (arm,) = self.env.get_attr("arm")
        (condition_space,) = self.env.get_attr("condition_space")
        if self.action_space.shape != (arm.n_joints,):
            raise ValueError(
                f"the env's action space {self.action_space} does not match its "
                f"{arm.n_joints}-joint arm"
            )
        self.arm_config = arm.to_dict()
        self.condition_low = condition_space.low.tolist()
        self.condition_high = condition_space.high.tolist()
        # Envs without the attribute (Tennis2D) keep their condition last.
        if self.env.has_attr("condition_slice"):
            (location,) = self.env.get_attr("condition_slice")
            self.condition_slice = None if location is None else [int(v) for v in location]

    def _setup_model(self) -> None:
        self._setup_lr_schedule()
        self.set_random_seed(self.seed)
        self.arm = ArmSpec.from_dict(self.arm_config)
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
            self.isv_map = build_module(spec) if spec else AnalyticFK(self.arm)
        self.isv_map = self.isv_map.to(self.device).eval()
        self.isv_map_spec = module_spec(self.isv_map)
        if self.teacher is not None:
            self.teacher = self.teacher.to(self.device).eval()
            self.teacher_spec = module_spec(self.teacher)

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "teacher", "isv_map", "_conditions", "arm"]

    def _get_torch_save_params(self) -> tuple[list[str], list[str]]:
        names = ["policy", "policy.optimizer", "isv_map"]
        return names + (["teacher"] if self.teacher is not None else []), []

    # --- training ------------------------------------------------------------------------------

    def pose_to_joint_angles(self, actions: torch.Tensor) -> torch.Tensor:
        """Joint angles (rad) for normalised pose actions in ``[-1, 1]``."""
        return self._q_low + (actions + 1.0) * self._q_half

    def _draw_conditions(self) -> None:
        """Conditions from ``n_conditions`` env resets (the env is never stepped)."""
        obs = np.concatenate([self.env.reset() for _ in range(self.n_conditions)])
        condition = self.policy.extract_condition(obs)
        self._conditions = torch.as_tensor(condition, dtype=torch.float32, device=self.device)

    def student_loss(
        self, condition: torch.Tensor, z: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """The loss of a batch and the teacher's normalised scores of its ISV."""
        q = self.pose_to_joint_angles(self.policy.generate(condition, z))
        isv = self.isv_map(condition, q)
        score = self.teacher.score(condition, isv)
        if self.loss == "normalized":
            return ((score - 1.0) ** 2).mean(), score
        if self.loss == "wgan":
            return -score.mean(), score
        target = self.teacher.isv(condition, self.teacher.generate(condition, z))
        return ((isv - target) ** 2).sum(dim=-1).mean(), score

    def train(self, gradient_steps: int) -> None:
        self.policy.set_training_mode(True)
        self._update_learning_rate(self.policy.optimizer)
        losses, scores = [], []
        for _ in range(gradient_steps):
            idx = torch.randint(self._conditions.shape[0], (self.batch_size,), device=self.device)
            z = torch.randn(self.batch_size, self.policy.latent_dim, device=self.device)
            # The teacher and the ISV map pass gradients on but are not trained here.
            with frozen(self.teacher, self.isv_map):
                loss, score = self.student_loss(self._conditions[idx], z)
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
        if self.teacher is None:
            raise ValueError("CoachGANStudent needs a teacher to learn: pass teacher=...")
        if self.loss == "distance" and self.teacher.latent_dim != self.policy.latent_dim:
            raise ValueError(
                f"loss='distance' feeds the same noise to student and fake expert: the policy's "
                f"latent_dim ({self.policy.latent_dim}) must equal the teacher's "
                f"({self.teacher.latent_dim})"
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
