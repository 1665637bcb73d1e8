"""Callbacks that train a CoachGAN teacher while any SB3 algorithm learns."""

from __future__ import annotations

from stable_baselines3.common.callbacks import BaseCallback

from coachgan_envs.checks import check_int
from coachgan_envs.datasets import ISVDataset
from coachgan_envs.wrappers import ISVRecorder
from coachgan_sb3.gan import ConditionalWGANGP


class TeacherTrainingCallback(BaseCallback):
    """Train a teacher on the ISV rows an expert produces while it learns.

    Every env of the algorithm must be wrapped in
    :class:`~coachgan_envs.wrappers.ISVRecorder`. Every ``train_freq`` calls the callback
    gathers the episodes recorded since its last visit, keeps the successful ones (or the
    intercepted ones) and, once it has ``min_rows`` of them, trains the teacher for
    ``gradient_steps`` generator steps on all rows gathered so far. It trains once more when
    learning ends, so the expert's run finishes with its teacher ready.

    Args:
        teacher: the :class:`ConditionalWGANGP` to train.
        train_freq: callback calls (env steps of one env) between trainings, >= 1.
        gradient_steps: teacher generator steps per training, >= 1.
        min_rows: rows needed before the first training, >= 1.
        keep: ``"success"`` (intercepted and returned to the wall) or ``"intercepted"``.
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
        self.teacher.fit(data.condition, data.bat_position, n_steps=self.gradient_steps)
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
