"""Tennis2D's ISV map beyond kinematics: the ball's rebound velocity predicted from the bat
position at contact (the paper's third configuration, section 4.2), and the bat positions that
miss the ball which teach it where no rebound happens."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import torch
from torch import nn

from coachgan_envs.arm import ArmSpec
from coachgan_envs.tennis.court import Court
from coachgan_envs.tennis.interception import ball_paths, check_interception, flight_substeps
from coachgan_sb3.nn import Standardizer, as_float_tensor, fit_regression, mlp
from coachgan_sb3.serialization import build_module, module_spec


def _closest_approach(
    conditions: np.ndarray, bat_positions: np.ndarray, court: Court
) -> tuple[np.ndarray, np.ndarray]:
    """The ball's free flight against still bat centres, up to where it lands or leaves the
    court: each launch's closest distance to its bat centre, and the ball's velocity there,
    shapes ``(B,)`` and ``(B, 2)``."""
    path = ball_paths(conditions, court, flight_substeps(court))  # (K, B, 2): an episode's flight
    r = court.ball_radius
    ended = np.logical_or.accumulate((path[..., 1] < r) | (path[..., 0] > court.width - r))
    dist = np.where(ended, np.inf, np.linalg.norm(path - bat_positions, axis=-1))
    k = dist.argmin(axis=0)
    t = (k + 1) * court.substep_dt
    velocity = np.stack([conditions[:, 2], conditions[:, 3] - court.gravity * t], axis=1)
    return dist[k, np.arange(len(k))], velocity


def free_flight_misses(
    conditions: np.ndarray,
    bat_positions: np.ndarray,
    rng: np.random.Generator,
    n: int,
    court: Court | None = None,
    clearance: float = 0.2,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``n`` bat positions that miss the ball, with the ball's velocity as it passes them.

    Positions are drawn uniformly around the recorded ones (the box enlarged by half its size
    each way), each with a recorded launch; a position whose distance to the ball's free-flight
    path stays above ``clearance`` (more than bat, ball and half a bat length) cannot touch it,
    and the ball's velocity at its closest approach is what "just after contact" means there.
    Returns ``(conditions, bat_positions, velocities)``.
    """
    court = court or Court()
    low, high = bat_positions.min(axis=0), bat_positions.max(axis=0)
    low, high = 1.5 * low - 0.5 * high, 1.5 * high - 0.5 * low
    c = conditions[rng.integers(len(conditions), size=2 * n)]
    p = rng.uniform(low, high, size=(2 * n, 2))
    dist, v = _closest_approach(c, p, court)
    miss = dist > clearance
    return c[miss][:n], p[miss][:n], v[miss][:n]


def near_misses(
    arm: ArmSpec,
    conditions: np.ndarray,
    contact_poses: np.ndarray,
    rng: np.random.Generator,
    n: int,
    pose_noise: float = 0.1,
    court: Court | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Up to ``n`` bat positions just beside the ball's path, with its velocity as it passes.

    The expert's contact poses (radians) are perturbed by Gaussian noise of ``pose_noise`` rad
    per joint and held still against their launches; the poses whose arm the ball's free flight
    never touches (:func:`~coachgan_envs.tennis.interception.check_interception`) are misses
    where a bat centre comes closer to the path than :func:`free_flight_misses` goes, the band
    where a predictor fitted on contacts and far misses must interpolate. Returns
    ``(conditions, bat_positions, velocities)``.
    """
    court = court or Court()
    picks = rng.integers(len(conditions), size=n)
    c = np.asarray(conditions, dtype=np.float64)[picks]
    q = arm.clip(np.asarray(contact_poses)[picks] + rng.normal(0.0, pose_noise, (n, arm.n_joints)))
    untouched = check_interception(arm, q, c, court).contact_substep < 0
    c, p = c[untouched], arm.tool_position(q[untouched])
    return c, p, _closest_approach(c, p, court)[1]


class ReboundPredictor(nn.Module):
    """Predicts the ball's velocity just after bat contact from ``(condition, bat position)``.

    Fitted on recorded contacts, and on bat positions that miss the ball, labelled with the
    ball's unchanged velocity: far from its path (``miss_fraction > 0``,
    :func:`free_flight_misses`) and, given as ``misses``, just beside it
    (:func:`near_misses`). Trained on contacts alone it answers a plausible rebound for any bat
    position, even one the ball never reaches, and a student learning through it is rewarded
    for bats beside the path. Far misses alone leave the band within 0.2 m of the path to
    interpolation, and students found bats there: on the tennis study's seed 7, four rebound
    students learning through a predictor and teacher fitted with far misses only intercepted
    0.80-0.83 of the 500 held-out launches, 43-57 of them ending with no contact at all; with the
    near misses too, 0.91-0.95 and 22-29 (``benchmarks.coachgan_transfer_diagnostics
    --refit-rebound far near``, ``benchmarks/RESULTS.md``). One predictor's own errors are
    still there to be found: :class:`ReboundEnsemble` averages several.

    Args:
        condition_dim: size of the condition (5 for Tennis2D).
        hidden: hidden layer widths.
    """

    def __init__(self, condition_dim: int = 5, hidden: Sequence[int] = (128, 128)) -> None:
        super().__init__()
        self.condition_dim, self.hidden = condition_dim, tuple(int(h) for h in hidden)
        self.condition_norm = Standardizer(condition_dim)
        self.position_norm = Standardizer(2)
        self.output_norm = Standardizer(2)
        self.net = mlp(condition_dim + 2, 2, self.hidden)

    def get_config(self) -> dict[str, Any]:
        return {"condition_dim": self.condition_dim, "hidden": list(self.hidden)}

    @classmethod
    def from_config(cls, config: dict[str, Any]) -> ReboundPredictor:
        return cls(**config)

    def forward(self, condition: torch.Tensor, bat_position: torch.Tensor) -> torch.Tensor:
        inputs = torch.cat([self.condition_norm(condition), self.position_norm(bat_position)], -1)
        return self.output_norm.inverse(self.net(inputs.float()))

    def fit(
        self,
        conditions: np.ndarray,
        bat_positions: np.ndarray,
        rebound_velocities: np.ndarray,
        n_steps: int = 4_000,
        batch_size: int = 256,
        learning_rate: float = 1e-3,
        val_fraction: float = 0.2,
        miss_fraction: float = 0.5,
        seed: int = 0,
        misses: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
    ) -> dict[str, float]:
        """Fit on recorded contacts (plus ``miss_fraction`` times as many far misses, and the
        rows of ``misses``, e.g. :func:`near_misses`' ``(conditions, bat_positions,
        velocities)``, in training only); returns the validation error on held-out contacts in
        m/s (``mean_error``, ``p95_error``) and their mean speed (``mean_speed``)."""
        c, p, v = (as_float_tensor(a) for a in (conditions, bat_positions, rebound_velocities))
        n = c.shape[0]
        if n < 10 or p.shape != (n, 2) or v.shape != (n, 2) or c.shape[1] != self.condition_dim:
            raise ValueError(
                f"need at least 10 contacts with conditions (n, {self.condition_dim}), bat "
                f"positions (n, 2) and rebound velocities (n, 2); got {tuple(c.shape)}, "
                f"{tuple(p.shape)}, {tuple(v.shape)}"
            )
        gen = torch.Generator().manual_seed(seed)
        order = torch.randperm(n, generator=gen)
        n_val = max(1, round(n * val_fraction))
        val, train = order[:n_val], order[n_val:]
        if miss_fraction > 0:
            rng = np.random.default_rng(seed)
            extra = free_flight_misses(
                np.asarray(conditions)[train.numpy()],
                np.asarray(bat_positions)[train.numpy()],
                rng,
                round(miss_fraction * train.numel()),
            )
            c, p, v = (
                torch.cat([t, as_float_tensor(e)]) for t, e in zip((c, p, v), extra, strict=True)
            )
            train = torch.cat([train, torch.arange(n, c.shape[0])])
        if misses is not None:
            extra = [as_float_tensor(a) for a in misses]
            m = extra[0].shape[0]
            if [tuple(a.shape) for a in extra] != [(m, self.condition_dim), (m, 2), (m, 2)]:
                raise ValueError(
                    f"misses must be (conditions (m, {self.condition_dim}), bat positions (m, 2), "
                    f"velocities (m, 2)), got shapes {[tuple(a.shape) for a in extra]}"
                )
            start = c.shape[0]
            c, p, v = (torch.cat([t, e]) for t, e in zip((c, p, v), extra, strict=True))
            train = torch.cat([train, torch.arange(start, c.shape[0])])
        self.condition_norm.fit(c[train])
        self.position_norm.fit(p[train])
        self.output_norm.fit(v[train])
        with torch.no_grad():
            inputs = torch.cat([self.condition_norm(c[train]), self.position_norm(p[train])], -1)
            targets = self.output_norm(v[train])
        fit_regression(self.net, inputs, targets, n_steps, batch_size, learning_rate, gen)
        with torch.no_grad():
            error = (self(c[val], p[val]) - v[val]).norm(dim=-1)
        return {
            "mean_error": error.mean().item(),
            "p95_error": error.quantile(0.95).item(),
            "mean_speed": v[val].norm(dim=-1).mean().item(),
        }


class ReboundEnsemble(nn.Module):
    """The mean rebound velocity of several :class:`ReboundPredictor` s, fitted from different
    starts and misses.

    A student descends its teacher's verdict through the predictor, so it seeks out the bat
    positions where the predictor is wrong in its favour; members fitted from other starts are
    wrong elsewhere, and their mean is harder to fool. On the tennis study's seed 9, rebound
    students learning through the study's one predictor (student seeds 9, 0, 1) intercepted
    0.866-0.896 of the 500 held-out launches, nearly every miss a bat passing just beside the
    ball; through the mean of that predictor and two more, 0.940-0.956
    (``benchmarks.coachgan_transfer_diagnostics --rebound-members 1 3``,
    ``benchmarks/RESULTS.md``).

    Args:
        members: the fitted predictors, at least one, all of the same condition size.
    """

    def __init__(self, members: Sequence[ReboundPredictor]) -> None:
        super().__init__()
        members = list(members)
        if not members or not all(isinstance(m, ReboundPredictor) for m in members):
            raise ValueError(f"members must be one or more ReboundPredictors, got {members!r}")
        if len({m.condition_dim for m in members}) != 1:
            raise ValueError(
                f"members must share one condition_dim, got {[m.condition_dim for m in members]}"
            )
        self.members = nn.ModuleList(members)
        self.condition_dim = members[0].condition_dim

    def get_config(self) -> dict[str, Any]:
        return {"members": [module_spec(m) for m in self.members]}

    @classmethod
    def from_config(cls, config: dict[str, Any]) -> ReboundEnsemble:
        return cls([build_module(spec) for spec in config["members"]])

    def forward(self, condition: torch.Tensor, bat_position: torch.Tensor) -> torch.Tensor:
        return torch.stack([m(condition, bat_position) for m in self.members]).mean(dim=0)
