"""Conditional WGAN-GP: the CoachGAN teacher critic D_T(c, x) and fake-expert generator G_T(c, z).

Paper equations 4 and 5 (Mounsif et al. 2020, after Gulrajani et al. 2017): the critic minimises
``E[D(c, G(c, z))] - E[D(c, x)] + lambda * E[(||grad_x D(c, x_hat)|| - 1)^2]`` on interpolates
``x_hat`` between real and generated samples, taking several steps per generator step; the
generator minimises ``-E[D(c, G(c, z))]``.
"""

from __future__ import annotations

import copy
import os
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch
from stable_baselines3.common.callbacks import BaseCallback
from torch import nn

from coachgan_envs.checks import check_fraction, check_int, check_ints, check_number
from coachgan_envs.datasets import ISVDataset
from coachgan_envs.wrappers import ISVRecorder
from coachgan_sb3.nn import Standardizer, as_float_tensor, mlp, wgan_critic_step
from coachgan_sb3.serialization import build_module, load_module, module_spec, save_module


class ConditionalWGANGP(nn.Module):
    """The CoachGAN teacher: a conditional WGAN-GP on (condition, ISV) pairs.

    The generator proposes samples in its *sample space* (for the kinematic configurations the
    bat position at contact). An optional frozen ``isv_transform`` maps ``(c, sample)`` to the
    ISV the critic judges (for the rebound configuration: a rebound predictor turning bat
    positions into ball rebound velocities); without it the ISV is the sample itself. Inputs are
    standardised with statistics of the training data, fitted on the first call to :meth:`fit`.

    After training, :meth:`calibrate` records the critic's mean score on expert data and on
    uninformed guesses, so that :meth:`score` reports a normalised evaluation: 1 on expert ISV
    and 0 on guesses (the scale of the paper's Figure 7 and the "1" of its eq. 3).

    What judges a student (:meth:`critic_value`, :meth:`score`, :meth:`calibrate`) is, by
    default, an exponential moving average of the critic's weights over training
    (``critic_average``), not the last critic: the adversarial game keeps moving the critic's
    peaks, and a student that climbs the last critic inherits where they happened to be.

    Args:
        condition_dim: size of the condition ``c`` (5 for Tennis2D), >= 1.
        sample_dim: size of the generator's samples (2 for a bat position), >= 1.
        isv_transform: optional torch module ``(c, sample) -> isv``, kept frozen; it must have
            ``get_config``/``from_config`` to be saved.
        latent_dim: size of the generator's Gaussian noise ``z`` (paper: 16), >= 1.
        hidden: hidden layer widths of both networks, each >= 1 (paper: two layers of 128 ReLU
            units).
        gp_weight: gradient-penalty weight lambda, finite and >= 0 (paper: 10).
        n_critic: critic steps per generator step (>= 1).
        learning_rate: Adam learning rate of both networks, finite and > 0. 3e-4 rather than
            WGAN-GP's usual 1e-4: in the 1500 steps of the transfer benchmark's budget, 1e-4 left
            the critic's peaks blurred across nearby launches and 5-joint students missed high
            balls (interception 0.81 against 0.96 with 3e-4 on the same expert data, seed 1).
        betas: Adam betas of both networks, a pair in ``[0, 1)``.
        batch_size: samples per critic and generator step (>= 1).
        guess_fraction: share, in ``[0, 1)``, of each critic batch's generated samples replaced
            by uninformed guesses (see :meth:`guesses`). A plain WGAN critic only learns to rank
            data above the generator's current samples; once those are good, its values away
            from the data drift, and a student starting far away gets no useful gradient. The
            guesses keep the whole task space ranked (0 is plain WGAN-GP).
        critic_average: decay of the moving average of the critic's weights that judges
            students (in ``[0, 1)``; 0 judges with the last critic). On the transfer
            benchmark's expert data (3 seeds, 2000 teacher steps, 3000 student steps) 0.999
            gave the 5-joint students 0.943 mean interception against 0.921 (actual
            kinematics) and 0.988 against 0.981 (rebound speed); ``benchmarks/RESULTS.md``.
    """

    def __init__(
        self,
        condition_dim: int,
        sample_dim: int,
        isv_transform: nn.Module | None = None,
        latent_dim: int = 16,
        hidden: Sequence[int] = (128, 128),
        gp_weight: float = 10.0,
        n_critic: int = 5,
        learning_rate: float = 3e-4,
        betas: tuple[float, float] = (0.5, 0.9),
        batch_size: int = 256,
        guess_fraction: float = 0.25,
        critic_average: float = 0.999,
    ) -> None:
        super().__init__()
        for name, value in (
            ("condition_dim", condition_dim),
            ("sample_dim", sample_dim),
            ("latent_dim", latent_dim),
            ("n_critic", n_critic),
            ("batch_size", batch_size),
        ):
            check_int(name, value)
        # A width of 0 would make a network that outputs constants
        self.hidden = check_ints("hidden", hidden)
        self.gp_weight = check_number("gp_weight", gp_weight, low=0.0)
        self.learning_rate = check_number("learning_rate", learning_rate, low=0.0, strict=True)
        try:
            beta1, beta2 = betas
        except (TypeError, ValueError):
            raise ValueError(f"betas must be a pair of numbers in [0, 1), got {betas!r}") from None
        self.betas = (check_fraction("betas[0]", beta1), check_fraction("betas[1]", beta2))
        self.guess_fraction = check_fraction("guess_fraction", guess_fraction)
        self.critic_average = check_fraction("critic_average", critic_average)
        if isv_transform is not None and not isinstance(isv_transform, nn.Module):
            raise ValueError(f"isv_transform must be a torch module or None, got {isv_transform!r}")
        self.condition_dim, self.sample_dim, self.latent_dim = condition_dim, sample_dim, latent_dim
        self.n_critic, self.batch_size = int(n_critic), int(batch_size)

        self.isv_transform = isv_transform
        if isv_transform is not None:
            isv_transform.requires_grad_(False)
            with torch.no_grad():
                probe = isv_transform(torch.zeros(1, condition_dim), torch.zeros(1, sample_dim))
            self.isv_dim = int(probe.shape[-1])
        else:
            self.isv_dim = sample_dim
        self.condition_norm = Standardizer(condition_dim)
        self.sample_norm = Standardizer(sample_dim)
        self.isv_norm = Standardizer(self.isv_dim)
        self.critic = mlp(condition_dim + self.isv_dim, 1, self.hidden)
        self.averaged_critic = (
            copy.deepcopy(self.critic).requires_grad_(False) if self.critic_average else None
        )
        self.generator = mlp(condition_dim + latent_dim, sample_dim, self.hidden)
        # Fused Adam: one pass per tensor where the default makes about ten
        self.critic_optimizer = torch.optim.Adam(
            self.critic.parameters(), lr=learning_rate, betas=self.betas, fused=True
        )
        self.generator_optimizer = torch.optim.Adam(
            self.generator.parameters(), lr=learning_rate, betas=self.betas, fused=True
        )
        # Mean critic scores on expert data and on guesses (set by calibrate) and whether the
        # standardisers were fitted; buffers, so they travel with the state dict.
        self.register_buffer("reference_scores", torch.tensor([1.0, 0.0]))
        self.register_buffer("fitted", torch.tensor(False))
        self.register_buffer("guess_box", torch.zeros(2, sample_dim))
        if self.averaged_critic is not None:  # teachers without it load files from before it
            self.register_buffer("critic_updates", torch.tensor(0))
        self.history: dict[str, list[float]] = {
            "step": [],
            "critic_loss": [],
            "generator_loss": [],
            "wasserstein": [],
            "gradient_penalty": [],
        }

    # --- configuration -------------------------------------------------------------------------

    def get_config(self) -> dict[str, Any]:
        return {
            "condition_dim": self.condition_dim,
            "sample_dim": self.sample_dim,
            "isv_transform": None
            if self.isv_transform is None
            else module_spec(self.isv_transform),
            "latent_dim": self.latent_dim,
            "hidden": list(self.hidden),
            "gp_weight": self.gp_weight,
            "n_critic": self.n_critic,
            "learning_rate": self.learning_rate,
            "betas": list(self.betas),
            "batch_size": self.batch_size,
            "guess_fraction": self.guess_fraction,
            "critic_average": self.critic_average,
        }

    @classmethod
    def from_config(cls, config: dict[str, Any]) -> ConditionalWGANGP:
        config = dict(config)
        config.setdefault("critic_average", 0.0)  # teachers saved before it existed
        spec = config.pop("isv_transform")
        config["betas"] = tuple(config["betas"])
        return cls(isv_transform=None if spec is None else build_module(spec), **config)

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the configuration and weights atomically (optimiser state is not kept)."""
        return save_module(self, path)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> ConditionalWGANGP:
        module = load_module(path)
        if not isinstance(module, cls):
            raise ValueError(f"{path} holds a {type(module).__name__}, not a {cls.__name__}")
        return module

    # --- the two networks ------------------------------------------------------------------------

    def isv(self, c: torch.Tensor, samples: torch.Tensor) -> torch.Tensor:
        """The ISV the critic judges for generator-space samples (through the transform)."""
        return samples if self.isv_transform is None else self.isv_transform(c, samples)

    def critic_value(self, c: torch.Tensor, isv: torch.Tensor) -> torch.Tensor:
        """Raw score ``D(c, x)`` of ISV ``x`` (physical units), shape ``(B,)``, by the averaged
        critic (the last one with ``critic_average=0``)."""
        critic = self.critic if self.averaged_critic is None else self.averaged_critic
        return critic(torch.cat([self.condition_norm(c), self.isv_norm(isv)], dim=-1))[..., 0]

    def score(self, c: torch.Tensor, isv: torch.Tensor) -> torch.Tensor:
        """Normalised critic score: 1 on average for expert ISV, 0 for uninformed guesses."""
        real, uninformed = self.reference_scores
        return (self.critic_value(c, isv) - uninformed) / (real - uninformed)

    def generate(self, c: torch.Tensor, z: torch.Tensor | None = None) -> torch.Tensor:
        """Fake-expert samples ``G(c, z)`` in physical units; ``z ~ N(0, I)`` when not given."""
        if z is None:
            z = torch.randn(c.shape[0], self.latent_dim, device=c.device)
        out = self.generator(torch.cat([self.condition_norm(c), z], dim=-1))
        return self.sample_norm.inverse(out)

    # --- training --------------------------------------------------------------------------------

    def guesses(self, n: int, generator: torch.Generator | None = None) -> torch.Tensor:
        """``n`` uninformed samples: uniform in the box around the training samples, enlarged
        by half its size each way."""
        low, high = self.guess_box
        return low + (high - low) * torch.rand(n, self.sample_dim, generator=generator)

    def _critic_step(
        self, c_n: torch.Tensor, real: torch.Tensor, fake: torch.Tensor, eps: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """One critic update (eq. 4 and 5); returns ``(loss, d_real - d_fake, penalty)``."""
        result = wgan_critic_step(
            self.critic, self.critic_optimizer, real, fake, self.gp_weight, c_n, eps
        )
        if self.averaged_critic is not None:
            self._update_averaged_critic()
        return result

    @torch.no_grad()
    def _update_averaged_critic(self) -> None:
        """Move the averaged critic's weights towards the critic's after update ``n``, by
        ``1 - min(critic_average, (1 + n) / (10 + n))``: short runs average over fewer updates
        (TensorFlow's ``num_updates`` correction), so early weights do not linger."""
        self.critic_updates += 1
        n = self.critic_updates.item()
        weight = 1.0 - min(self.critic_average, (1.0 + n) / (10.0 + n))
        for avg, p in zip(self.averaged_critic.parameters(), self.critic.parameters(), strict=True):
            avg.lerp_(p, weight)

    def fit(
        self,
        conditions: np.ndarray,
        samples: np.ndarray,
        n_steps: int,
        callback: Callable[[int, dict[str, float]], None] | None = None,
        log_every: int = 50,
        generator: torch.Generator | None = None,
    ) -> dict[str, list[float]]:
        """Train on expert pairs for ``n_steps`` generator steps (each after ``n_critic`` critic
        steps) and calibrate the normalised score on the same data.

        Args:
            conditions: ``(n, condition_dim)`` expert conditions.
            samples: ``(n, sample_dim)`` expert samples (e.g. bat positions at contact).
            n_steps: generator steps (>= 1).
            callback: called as ``callback(step, losses)`` every ``log_every`` steps (losses
                averaged since the last call); e.g. to log to SB3's logger or a progress bar.
            log_every: steps between records of :attr:`history` (>= 1).
            generator: torch random generator for batches, noise and interpolation.
        """
        check_int("n_steps", n_steps)
        check_int("log_every", log_every)
        if callback is not None and not callable(callback):
            raise ValueError(f"callback must be callable or None, got {callback!r}")
        if generator is not None and not isinstance(generator, torch.Generator):
            raise ValueError(f"generator must be a torch.Generator or None, got {generator!r}")
        c_all = as_float_tensor(conditions)
        x_all = as_float_tensor(samples)
        if c_all.ndim != 2 or c_all.shape[1] != self.condition_dim:
            raise ValueError(
                f"conditions must have shape (n, {self.condition_dim}), got {tuple(c_all.shape)}"
            )
        if x_all.shape != (c_all.shape[0], self.sample_dim):
            raise ValueError(
                f"samples must have shape ({c_all.shape[0]}, {self.sample_dim}), "
                f"got {tuple(x_all.shape)}"
            )
        if c_all.shape[0] < 2 or not (torch.isfinite(c_all).all() and torch.isfinite(x_all).all()):
            raise ValueError("conditions and samples must hold at least 2 finite rows")
        with torch.no_grad():
            if not self.fitted:
                self.condition_norm.fit(c_all)
                self.sample_norm.fit(x_all)
                self.isv_norm.fit(self.isv(c_all, x_all))
                low, high = x_all.min(dim=0).values, x_all.max(dim=0).values
                self.guess_box.copy_(torch.stack([1.5 * low - 0.5 * high, 1.5 * high - 0.5 * low]))
                self.fitted.fill_(True)
            c_n_all = self.condition_norm(c_all)
            real_all = self.isv_norm(self.isv(c_all, x_all))

        n, b = c_all.shape[0], self.batch_size
        sums = dict.fromkeys(
            ("critic_loss", "generator_loss", "wasserstein", "gradient_penalty"), 0.0
        )
        count = 0

        n_guesses = round(b * self.guess_fraction)

        def fake_isv(c: torch.Tensor, c_n: torch.Tensor, guesses: int = 0) -> torch.Tensor:
            z = torch.randn(c.shape[0], self.latent_dim, generator=generator)
            fake = self.sample_norm.inverse(self.generator(torch.cat([c_n, z], dim=-1)))
            if guesses:
                fake = torch.cat([self.guesses(guesses, generator), fake[guesses:]])
            return self.isv_norm(self.isv(c, fake))

        start = len(self.history["step"]) and self.history["step"][-1]
        for step in range(1, n_steps + 1):
            for _ in range(self.n_critic):
                idx = torch.randint(n, (b,), generator=generator)
                c, c_n, real = c_all[idx], c_n_all[idx], real_all[idx]
                with torch.no_grad():
                    fake = fake_isv(c, c_n, n_guesses)
                eps = torch.rand(b, 1, generator=generator)
                critic_loss, wasserstein, gp = self._critic_step(c_n, real, fake, eps)

            idx = torch.randint(n, (b,), generator=generator)
            c, c_n = c_all[idx], c_n_all[idx]
            generator_loss = -self.critic(torch.cat([c_n, fake_isv(c, c_n)], dim=-1)).mean()
            self.generator_optimizer.zero_grad(set_to_none=True)
            generator_loss.backward()
            self.generator_optimizer.step()

            sums["critic_loss"] += critic_loss.item()
            sums["generator_loss"] += generator_loss.item()
            sums["wasserstein"] += wasserstein.item()
            sums["gradient_penalty"] += gp.item()
            count += 1
            if step % log_every == 0 or step == n_steps:
                losses = {k: v / count for k, v in sums.items()}
                self.history["step"].append(start + step)
                for k, v in losses.items():
                    self.history[k].append(v)
                if callback is not None:
                    callback(start + step, losses)
                sums = dict.fromkeys(sums, 0.0)
                count = 0
        self.calibration = self.calibrate(conditions, samples, generator=generator)
        return self.history

    @torch.no_grad()
    def calibrate(
        self, conditions: np.ndarray, samples: np.ndarray, generator: torch.Generator | None = None
    ) -> dict[str, float]:
        """Fix the scale of :meth:`score` from the critic's mean raw scores on expert pairs
        (score 1) and on uninformed guesses (score 0): samples drawn uniformly from the box
        around the expert samples, enlarged by half its size each way.

        A trained critic scores the fake expert about as high as the expert (that is what the
        generator is trained for), so the fake expert cannot serve as the zero; its normalised
        score is returned as ``fake`` for diagnosis.
        """
        c = as_float_tensor(conditions)
        x = as_float_tensor(samples)
        guess = self.guesses(x.shape[0], generator)
        z = torch.randn(c.shape[0], self.latent_dim, generator=generator)
        real = self.critic_value(c, self.isv(c, x)).mean()
        uninformed = self.critic_value(c, self.isv(c, guess)).mean()
        fake = self.critic_value(c, self.isv(c, self.generate(c, z))).mean()
        if not real > uninformed:
            # Early in training (e.g. the first round of a TeacherTrainingCallback) the critic
            # may not rank the data yet; keep the previous scale rather than invert it.
            warnings.warn(
                f"the critic scores uniform guesses ({uninformed.item():.4g}) at least as high as "
                f"expert data ({real.item():.4g}); the normalised score keeps its previous scale. "
                "Train longer or check the data.",
                stacklevel=2,
            )
        else:
            self.reference_scores.copy_(torch.stack([real, uninformed]))
        ref_real, ref_zero = self.reference_scores
        return {
            "real": ((real - ref_zero) / (ref_real - ref_zero)).item(),
            "uninformed": ((uninformed - ref_zero) / (ref_real - ref_zero)).item(),
            "fake": ((fake - ref_zero) / (ref_real - ref_zero)).item(),
        }


def bat_positions(dataset: ISVDataset) -> tuple[np.ndarray, np.ndarray]:
    """Tennis2D's teacher data: the launch conditions and the bat positions at contact."""
    return dataset.condition, dataset.bat_position


class TeacherTrainingCallback(BaseCallback):
    """Train a teacher on the ISV rows an expert produces while it learns.

    Every env of the algorithm must be wrapped in
    :class:`~coachgan_envs.wrappers.ISVRecorder`. Every ``train_freq`` calls the callback
    gathers the episodes recorded since its last visit, keeps the successful ones (or the
    intercepted ones) and, once it has ``min_rows`` of them, trains the teacher for
    ``gradient_steps`` generator steps on the ``isv(rows)`` of all rows gathered so far. It
    trains once more when learning ends, so the expert's run finishes with its teacher ready.

    Args:
        teacher: the :class:`ConditionalWGANGP` to train.
        train_freq: callback calls (env steps of one env) between trainings, >= 1.
        gradient_steps: teacher generator steps per training, >= 1.
        min_rows: rows needed before the first training, >= 1.
        keep: ``"success"`` (intercepted and returned to the wall) or ``"intercepted"``.
        isv: the teacher's data from a dataset of rows, ``(conditions, isv)``; by default
            :func:`bat_positions`. Pass another to teach, say, rebound velocities.
        recent: train on at most this many (>= 1) of the newest rows (``None``: all). The expert
            improves while it learns; its early episodes show a worse player.
        verbose: 0 silent, 1 a line per training.
    """

    def __init__(
        self,
        teacher: ConditionalWGANGP,
        train_freq: int = 10_000,
        gradient_steps: int = 200,
        min_rows: int = 256,
        keep: str = "success",
        recent: int | None = None,
        isv: Callable[[ISVDataset], tuple[np.ndarray, np.ndarray]] = bat_positions,
        verbose: int = 0,
    ) -> None:
        super().__init__(verbose)
        if keep not in ("success", "intercepted"):
            raise ValueError(f"keep must be 'success' or 'intercepted', got {keep!r}")
        for name, value in (
            ("train_freq", train_freq),
            ("gradient_steps", gradient_steps),
            ("min_rows", min_rows),
        ):
            check_int(name, value)
        if recent is not None:
            check_int("recent", recent)
        if not callable(isv):
            raise ValueError(f"isv must be a function dataset -> (conditions, isv), got {isv!r}")
        self.isv = isv
        self.teacher, self.train_freq, self.gradient_steps = teacher, train_freq, gradient_steps
        self.min_rows, self.keep, self.recent = min_rows, keep, recent
        self.dataset: ISVDataset | None = None
        self.n_trainings = 0
        self._seen: list[int] = []

    def _init_callback(self) -> None:
        # Refused here, when learning starts, rather than at the first training
        if not all(self.training_env.env_is_wrapped(ISVRecorder)):
            raise ValueError(
                "TeacherTrainingCallback reads the episodes of every env of the algorithm: wrap "
                "each of them in coachgan_envs.wrappers.ISVRecorder, e.g. "
                "ISVRecorder(gym.make('Tennis2D-v0', control='pose'))"
            )
        self._seen = [0] * self.training_env.num_envs

    def gather(self) -> ISVDataset | None:
        """Add the episodes recorded since the last call to :attr:`dataset`; return it."""
        new = []
        for i, start in enumerate(self._seen):
            (rows,) = self.training_env.env_method("dataset", start, indices=[i])
            self._seen[i] += len(rows)
            new.append(rows.successful() if self.keep == "success" else rows.intercepted_only())
        parts = ([self.dataset] if self.dataset is not None else []) + new
        self.dataset = ISVDataset.concatenate(parts)
        return self.dataset

    def train_teacher(self) -> bool:
        """Gather and, with enough rows, train the teacher; True if it trained."""
        data = self.gather()
        if len(data) < self.min_rows:
            return False
        if self.recent is not None:
            data = data[len(data) - min(len(data), self.recent) :]
        self.teacher.train()
        self.teacher.fit(*self.isv(data), n_steps=self.gradient_steps)
        self.teacher.eval()
        self.n_trainings += 1
        history = self.teacher.history
        for key in ("critic_loss", "generator_loss", "wasserstein", "gradient_penalty"):
            self.logger.record(f"teacher/{key}", history[key][-1])
        self.logger.record("teacher/rows", len(data))
        if self.verbose:
            print(f"teacher trained on {len(data)} rows (training {self.n_trainings})")
        return True

    def _on_step(self) -> bool:
        if self.n_calls % self.train_freq == 0:
            self.train_teacher()
        return True

    def _on_training_end(self) -> None:
        self.train_teacher()


class TeacherEnsemble(nn.Module):
    """Several :class:`ConditionalWGANGP` teachers of the same ISV, fitted on the same expert
    pairs from different initial weights, judging together: :meth:`score` is the mean of their
    normalised scores (each 1 on expert ISV, 0 on uninformed guesses).

    Why: where its data are thin, one critic's landscape is shaped by its initial weights as
    much as by the data, and a student climbs whatever that start left. A reacher teacher fitted
    on 1238 pairs scored a 6-link student's missed fingertips about as high as the goals (the
    student reached 0.74 of the goals); the same pairs fitted from other weights gave 0.84. The
    starts err in different places, so their mean keeps what they agree on: the data. Three
    starts judge about as well as their average start, not their best, but without the worst
    one's failures: over ten seeds of each study (``benchmarks/RESULTS.md``) every reacher
    student reached 0.9x its expert (60 of 60 pairs, against 59 with one start) and 28 of 30
    tennis students their goal (against 25).

    The fake expert (:meth:`generate`) and the ISV transform (:meth:`isv`) are the first
    member's. It saves and loads like a single teacher (:meth:`save`, :func:`load_teacher`).

    Args:
        members: at least one teacher, all with the same ``condition_dim``, ``sample_dim``,
            ``isv_dim`` and ``latent_dim``.
    """

    def __init__(self, members: Sequence[ConditionalWGANGP]) -> None:
        super().__init__()
        members = list(members)
        if not members or not all(isinstance(m, ConditionalWGANGP) for m in members):
            raise ValueError(f"members must be one or more ConditionalWGANGP, got {members!r}")
        shapes = {(m.condition_dim, m.sample_dim, m.isv_dim, m.latent_dim) for m in members}
        if len(shapes) > 1:
            raise ValueError(
                "members must share condition_dim, sample_dim, isv_dim and latent_dim, got "
                f"{sorted(shapes)}"
            )
        self.members = nn.ModuleList(members)
        first = members[0]
        self.condition_dim, self.sample_dim = first.condition_dim, first.sample_dim
        self.isv_dim, self.latent_dim = first.isv_dim, first.latent_dim

    def get_config(self) -> dict[str, Any]:
        return {"members": [module_spec(m) for m in self.members]}

    @classmethod
    def from_config(cls, config: dict[str, Any]) -> TeacherEnsemble:
        return cls([build_module(spec) for spec in config["members"]])

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write every member's configuration and weights atomically, in one file."""
        return save_module(self, path)

    @property
    def fitted(self) -> bool:
        return all(bool(m.fitted) for m in self.members)

    @property
    def isv_transform(self) -> nn.Module | None:
        return self.members[0].isv_transform

    @property
    def calibration(self) -> dict[str, float]:
        """The members' :meth:`ConditionalWGANGP.calibrate` results, averaged."""
        cals = [m.calibration for m in self.members]
        return {key: float(np.mean([cal[key] for cal in cals])) for key in cals[0]}

    def isv(self, c: torch.Tensor, samples: torch.Tensor) -> torch.Tensor:
        return self.members[0].isv(c, samples)

    def score(self, c: torch.Tensor, isv: torch.Tensor) -> torch.Tensor:
        """The members' normalised scores of ISV ``isv``, averaged, shape ``(B,)``."""
        return torch.stack([m.score(c, isv) for m in self.members]).mean(dim=0)

    def generate(self, c: torch.Tensor, z: torch.Tensor | None = None) -> torch.Tensor:
        """The first member's fake-expert samples."""
        return self.members[0].generate(c, z)


#: What judges a student: one teacher, or several judging together.
Teacher = ConditionalWGANGP | TeacherEnsemble


def fit_teachers(
    conditions: np.ndarray,
    samples: np.ndarray,
    n_steps: int,
    members: int = 3,
    seed: int = 0,
    **teacher_kwargs: Any,
) -> Teacher:
    """``members`` teachers fitted for ``n_steps`` steps each on the same expert pairs, from
    initial weights and batches of seeds ``seed, seed + 1, ...``; one member is returned as a
    plain :class:`ConditionalWGANGP`, several as a :class:`TeacherEnsemble`. The same arguments
    give the same teachers. ``teacher_kwargs`` go to each member's constructor (a shared
    ``isv_transform`` is fine: it is frozen)."""
    check_int("members", members)
    conditions, samples = np.asarray(conditions), np.asarray(samples)
    fitted = []
    with torch.random.fork_rng():  # the caller's random state is left as it was
        for k in range(members):
            torch.manual_seed(seed + k)  # initial weights
            teacher = ConditionalWGANGP(conditions.shape[1], samples.shape[1], **teacher_kwargs)
            gen = torch.Generator().manual_seed(seed + k)
            teacher.fit(conditions, samples, n_steps, generator=gen)
            fitted.append(teacher)
    return fitted[0] if members == 1 else TeacherEnsemble(fitted)


def load_teacher(path: str | os.PathLike[str]) -> Teacher:
    """A teacher saved by :meth:`ConditionalWGANGP.save` or :meth:`TeacherEnsemble.save`."""
    module = load_module(path)
    if not isinstance(module, ConditionalWGANGP | TeacherEnsemble):
        raise ValueError(f"{path} holds a {type(module).__name__}, not a teacher")
    return module
