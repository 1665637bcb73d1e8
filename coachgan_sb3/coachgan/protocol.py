"""The arm-env protocol: what an env must expose to host a CoachGAN student.

A student never steps its env; it reads from it the arm it proposes poses for, the space of
task conditions its teacher was conditioned on, and where the condition sits in the
observation. Any Gymnasium env with these attributes (on ``env.unwrapped``) hosts one:

==========================  ======================================================================
attribute                   meaning
==========================  ======================================================================
``arm``                     the :class:`~coachgan_envs.arm.ArmSpec` of a planar arm, or the
                            :class:`~coachgan_envs.arm3d.Arm3DSpec` of a 3D one (joint limits,
                            links, tool), whose forward kinematics the ISV maps use
``control``                 ``"pose"``: an action is a target pose, the joint limits mapped to
                            ``[-1, 1]`` (:meth:`ArmSpec.normalize`), held by the env's servos
``condition_space``         a ``Box`` bounding the task condition ``c`` (a launch, a target)
``condition_slice``         ``(start, stop)``: the condition is ``obs[start:stop]`` of the flat
                            ``Box`` observation
``condition``               the condition of the current episode (float64)
``reset(options=...)``      ``options={"condition": c}`` starts an episode for condition ``c``;
                            without it the env draws one from ``condition_space``
==========================  ======================================================================

``Tennis2D-v0`` (in pose control), ``PlanarReacher-v0`` (in pose control) and ``ArmReach3D-v0``
(a 3D arm) implement it; see
``examples/coachgan_custom_arm.py`` for an env written from scratch.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.vec_env import VecEnv

from coachgan_envs.arm import ArmSpec
from coachgan_envs.arm3d import Arm3DSpec

#: The attributes :func:`arm_env_description` reads.
ATTRIBUTES = ("arm", "control", "condition_space", "condition_slice")


@runtime_checkable
class ArmEnv(Protocol):
    """An env that can host a CoachGAN student (see the module docstring)."""

    arm: ArmSpec | Arm3DSpec
    control: str
    condition_space: spaces.Box
    condition_slice: tuple[int, int]

    @property
    def condition(self) -> np.ndarray: ...

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]: ...


@dataclass(frozen=True)
class ArmEnvDescription:
    """What a student reads from its env: the protocol's attributes, checked."""

    arm: ArmSpec | Arm3DSpec
    control: str
    condition_space: spaces.Box
    condition_slice: tuple[int, int]

    @property
    def condition_dim(self) -> int:
        return self.condition_space.shape[0]


def arm_env_description(env: Any, control: str | None = "pose") -> ArmEnvDescription:
    """Read and check the arm-env protocol of ``env`` (a Gymnasium env, possibly wrapped, or a
    ``VecEnv`` whose first env is read); ``control``: the control it must use (``None``: any).

    Raises:
        ValueError: naming what is missing or wrong, and what is needed.
    """
    if isinstance(env, VecEnv):
        missing = [name for name in ATTRIBUTES if not env.has_attr(name)]
        values = {} if missing else {name: env.get_attr(name, [0])[0] for name in ATTRIBUTES}
        obs_space = env.observation_space
    else:
        base = getattr(env, "unwrapped", env)
        missing = [name for name in ATTRIBUTES if not hasattr(base, name)]
        values = {} if missing else {name: getattr(base, name) for name in ATTRIBUTES}
        obs_space = getattr(env, "observation_space", None)
    if missing:
        raise ValueError(
            "a CoachGAN student needs an arm env (coachgan_sb3.coachgan.protocol): the "
            "attributes arm (an ArmSpec), control ('pose'), condition_space (a Box) and "
            "condition_slice (where the condition sits in the observation), as "
            "gym.make('Tennis2D-v0', control='pose'), gym.make('PlanarReacher-v0', "
            "control='pose') or gym.make('ArmReach3D-v0') (its arm an Arm3DSpec) have them; "
            f"this env has no {', '.join(missing)}"
        )
    arm, condition_space, location = (
        values["arm"],
        values["condition_space"],
        values["condition_slice"],
    )
    if control is not None and values["control"] != control:
        raise ValueError(f"the env must use control={control!r}, got {values['control']!r}")
    if not isinstance(arm, ArmSpec | Arm3DSpec):
        raise ValueError(
            f"the env's arm must be an ArmSpec or an Arm3DSpec, got {type(arm).__name__}"
        )
    if not (isinstance(condition_space, spaces.Box) and len(condition_space.shape) == 1):
        raise ValueError(f"the env's condition_space must be a flat Box, got {condition_space!r}")
    if not (isinstance(obs_space, spaces.Box) and len(obs_space.shape) == 1):
        raise ValueError(
            f"a student reads the condition from a flat Box observation, got {obs_space}"
        )
    size = condition_space.shape[0]
    try:
        start, stop = (int(v) for v in location)
    except (TypeError, ValueError):
        start, stop = -1, -1
    if not (0 <= start and stop - start == size and stop <= obs_space.shape[0]):
        raise ValueError(
            f"the env's condition_slice must be (start, stop) with stop - start = {size} (its "
            f"condition size) inside the observation of size {obs_space.shape[0]}, got {location!r}"
        )
    return ArmEnvDescription(arm, values["control"], condition_space, (start, stop))
