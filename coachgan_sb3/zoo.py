"""rl-baselines3-zoo for this package: its algorithms, envs and recipes in rl-zoo3's commands.

Usage (the ``zoo`` extra)::

    python -m coachgan_sb3.zoo train --algo mbddpg --env Pendulum-v1 -n 5000 --seed 0
    python -m coachgan_sb3.zoo train --algo ppo --env Tennis2D-v0       # the CoachGAN expert
    python -m coachgan_sb3.zoo enjoy --algo mbddpg --env Pendulum-v1 -f logs/

Everything after ``train``/``enjoy`` is rl-zoo3's own arguments (``python -m rl_zoo3.train
--help``). On top of rl-zoo3 this adds ``mbddpg`` (:class:`~coachgan_sb3.ModelBasedDDPG`) to its
algorithms, imports ``coachgan_envs`` (``--gym-packages``) so this package's env ids exist, and
reads the recipe from ``coachgan_sb3/hyperparams/<algo>.yml`` (``--conf-file``) where that file
has one for the env, rl-zoo3's own otherwise; an explicit ``--gym-packages``/``--conf-file``
wins. It also makes the evaluation env with a recipe's ``env_kwargs``: rl-zoo3 2.9 gives them to
the training envs only (unless they are also on the command line), so an env whose observation
depends on them breaks ``normalize``'s statistics sync with a broadcast error.

Importing rl-zoo3 patches Gymnasium's ``TimeLimit`` for the whole process (its ``info`` gets a
``"TimeLimit.truncated"`` key): this module imports it only when a command runs, and
:func:`register` is for a process that runs rl-zoo3 anyway.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

from coachgan_sb3.hyperparams import HYPERPARAMS_DIR, has_recipe
from coachgan_sb3.mbddpg import ModelBasedDDPG

#: This package's algorithms, by rl-zoo3 name.
ALGORITHMS = {"mbddpg": ModelBasedDDPG}
COMMANDS = ("train", "enjoy")


def register() -> None:
    """Add :data:`ALGORITHMS` to rl-zoo3's and give recipes' ``env_kwargs`` to its eval env."""
    import rl_zoo3
    from rl_zoo3.exp_manager import ExperimentManager

    rl_zoo3.ALGOS.update(ALGORITHMS)  # the dict rl_zoo3.train and rl_zoo3.enjoy read
    if getattr(ExperimentManager, "_coachgan_eval_env_kwargs", False):
        return
    preprocess = ExperimentManager._preprocess_hyperparams

    def preprocess_with_eval_env_kwargs(self, hyperparams):
        out = preprocess(self, hyperparams)
        if self._eval_env_kwargs_args is None:  # none given on the command line
            self.eval_env_kwargs = self.env_kwargs
        return out

    ExperimentManager._preprocess_hyperparams = preprocess_with_eval_env_kwargs
    ExperimentManager._coachgan_eval_env_kwargs = True


def zoo_arguments(command: str, args: Sequence[str]) -> list[str]:
    """rl-zoo3's arguments for ``command`` with this package's env ids and, for ``train``
    where this package has one, its recipe file (``enjoy`` reads the trained run's)."""
    args = list(args)
    if "--gym-packages" not in args:
        args += ["--gym-packages", "coachgan_envs"]
    algo, env = _value(args, "--algo"), _value(args, "--env")
    no_conf = "--conf-file" not in args and "-conf" not in args
    if command == "train" and no_conf and algo and env:
        if has_recipe(algo, env):
            args += ["--conf-file", str(HYPERPARAMS_DIR / f"{algo}.yml")]
    return args


def _value(args: list[str], flag: str) -> str | None:
    for i, arg in enumerate(args):
        if arg == flag and i + 1 < len(args):
            return args[i + 1]
        if arg.startswith(flag + "="):
            return arg.split("=", 1)[1]
    return None


def main(argv: Sequence[str] | None = None) -> None:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] not in COMMANDS:
        raise SystemExit(
            f"usage: python -m coachgan_sb3.zoo {{{','.join(COMMANDS)}}} [rl-zoo3 arguments]"
        )
    try:
        from rl_zoo3 import enjoy, train
    except ImportError:
        raise SystemExit("rl-zoo3 is not installed: pip install 'coachgan[zoo]'") from None
    register()
    command, args = argv[0], zoo_arguments(argv[0], argv[1:])
    sys.argv = [f"rl_zoo3.{command}", *args]
    (train.train if command == "train" else enjoy.enjoy)()


if __name__ == "__main__":
    main()
