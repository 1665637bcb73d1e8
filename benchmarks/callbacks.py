"""What the benchmark studies share on the SB3 side: a wall-clock budget, the timing of
training and a run's logger."""

from __future__ import annotations

import importlib.util
import time

from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import Logger, configure


def run_logger(folder: str) -> Logger:
    """SB3's logger writing CSV, and TensorBoard where it is installed, to ``folder``."""
    tensorboard = importlib.util.find_spec("tensorboard") is not None
    return configure(folder, ["csv", "tensorboard"] if tensorboard else ["csv"])


class TimeBudget(BaseCallback):
    """Stops learning after ``seconds`` of wall-clock time."""

    def __init__(self, seconds: float) -> None:
        super().__init__()
        self.seconds = seconds

    def _on_training_start(self) -> None:
        self.start = time.perf_counter()

    def _on_step(self) -> bool:
        return time.perf_counter() - self.start < self.seconds


class LearningTimer(BaseCallback):
    """Times training from the first step after the model's ``learning_starts`` (the warm-up of
    random actions costs no updates, so it is left out); subclasses add to
    ``excluded_seconds`` what they spend on their own work (evaluations) and do it in
    :meth:`_on_timed_step`."""

    def __init__(self, verbose: int = 0) -> None:
        super().__init__(verbose)
        self.learning_start: tuple[int, float] | None = None  # (num_timesteps, wall time)
        self.excluded_seconds = 0.0

    def _on_step(self) -> bool:
        if self.learning_start is None and self.num_timesteps > self.model.learning_starts:
            self.learning_start = (self.num_timesteps, time.perf_counter())
        return self._on_timed_step()

    def _on_timed_step(self) -> bool:
        return True

    def seconds_per_step(self, timesteps_per_step: int = 1) -> float | None:
        """Wall-clock per step since learning started, a step being ``timesteps_per_step``
        timesteps (the number of envs of a vectorised step); ``None`` before a whole one."""
        if self.learning_start is None:
            return None
        timesteps, wall = self.learning_start
        steps = (self.num_timesteps - timesteps) // timesteps_per_step
        elapsed = time.perf_counter() - wall - self.excluded_seconds
        return elapsed / steps if steps > 0 else None
