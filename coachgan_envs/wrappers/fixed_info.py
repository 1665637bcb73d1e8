"""FixedInfoKeys: the same ``info`` keys from ``reset`` on, for whatever stacks infos.

The envs of this package leave an event's ``info`` entries (Tennis2D's bat contact, a
reacher's goal) out until it happened, so that the ``info`` of an env holds no placeholder for
Gymnasium's ``check_env`` to trip over: it compares the infos of two same-seed resets and steps
with ``data_equivalence``, and a NaN placeholder is unequal to itself. Each env declares the
"not yet" value of those entries instead (``env.unwrapped.info_placeholders()``); this wrapper
fills them in, so that a consumer that needs one fixed structure of ``info`` per episode, such
as Minari's ``DataCollector(record_infos=True)``, gets it.
"""

from __future__ import annotations

from typing import Any, SupportsFloat

import gymnasium as gym


class FixedInfoKeys(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """Fill the ``info`` of ``reset`` and of every step with the env's "not yet" placeholders
    (``env.unwrapped.info_placeholders()``, fresh copies each time) where the env has no value.

    So every ``info`` of an episode has the same keys, and every entry the same shape and type:
    NaN (or NaN arrays) until the event, then its values. The env's own entries pass through
    unchanged; what says whether an event happened is the env's flag, not the placeholder
    (Tennis2D's ``contact_step == -1``, a reacher's ``goal_step == -1``). The NaN placeholders
    make Gymnasium's ``check_env`` fail on the wrapped env (NaN is unequal to itself): check
    the env itself.

    Wrap the env ``gym.make`` returns. The wrapper records its (empty) constructor arguments,
    so the ``spec`` of the wrapped env names it and ``gym.make(spec)`` (Minari's
    ``recover_environment()``) wraps the env again.

    Args:
        env: an env whose ``unwrapped`` has ``info_placeholders()`` (every env of this package).

    Raises:
        TypeError: if ``env.unwrapped`` has no ``info_placeholders`` method.

    Example::

        env = minari.DataCollector(FixedInfoKeys(gym.make("Tennis2D-v0")), record_infos=True)
    """

    def __init__(self, env: gym.Env) -> None:
        if not callable(getattr(env.unwrapped, "info_placeholders", None)):
            raise TypeError(
                "FixedInfoKeys needs an env whose unwrapped env declares info_placeholders() "
                f"(the envs of coachgan_envs do), got {type(env.unwrapped).__name__}"
            )
        gym.utils.RecordConstructorArgs.__init__(self)
        gym.Wrapper.__init__(self, env)

    def _fill(self, info: dict[str, Any]) -> dict[str, Any]:
        return {**self.env.unwrapped.info_placeholders(), **info}

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        obs, info = self.env.reset(seed=seed, options=options)
        return obs, self._fill(info)

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        return obs, reward, terminated, truncated, self._fill(info)
