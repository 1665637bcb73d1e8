"""Callbacks of ModelBasedDDPG."""

from stable_baselines3.common.callbacks import BaseCallback


class DemoDiscriminatorCallback(BaseCallback):
    """
    Trains ModelBasedDDPG's demonstration discriminator L(s) during ``learn``: expert states
    against the agent's states from the replay buffer (WGAN-GP), so that the reward
    L(s') - L(s) follows the agent as it improves.

    ``ModelBasedDDPG.learn`` adds one with the default settings when the model has demonstrations
    and is given no such callback; pass your own to change how (or from when) L is trained.

    :param train_freq: Train L every ``train_freq`` calls (environment steps of the vectorised env)
    :param gradient_steps: L updates per training
    :param batch_size: Minibatch size of expert and of agent states; ``None``: the model's
        ``batch_size``
    :param start_step: Train only from this many environment steps on (the model's
        ``learning_starts`` at least, so the replay buffer can be sampled)
    :param verbose: Verbosity level: 0 for no output, 1 for info messages
    """

    def __init__(
        self,
        train_freq: int = 1,
        gradient_steps: int = 1,
        batch_size: int | None = None,
        start_step: int = 0,
        verbose: int = 0,
    ):
        super().__init__(verbose)
        for name, value in (("train_freq", train_freq), ("gradient_steps", gradient_steps)):
            if not value > 0:
                raise ValueError(f"{name} must be > 0, got {value}")
        if batch_size is not None and not batch_size > 0:
            raise ValueError(f"batch_size must be > 0 or None, got {batch_size}")
        if not start_step >= 0:
            raise ValueError(f"start_step must be >= 0, got {start_step}")
        self.train_freq = train_freq
        self.gradient_steps = gradient_steps
        self.batch_size = batch_size
        self.start_step = start_step

    def _init_callback(self) -> None:
        if getattr(self.model, "demo_discriminator", None) is None:
            raise ValueError(
                "DemoDiscriminatorCallback needs a ModelBasedDDPG built with demonstrations=, "
                f"got {type(self.model).__name__}"
            )

    def _on_step(self) -> bool:
        start = max(self.start_step, self.model.learning_starts)  # type: ignore[attr-defined]
        if self.num_timesteps > start and self.n_calls % self.train_freq == 0:
            self.model.train_demo_discriminator(  # type: ignore[attr-defined]
                self.gradient_steps, self.batch_size
            )
        return True
