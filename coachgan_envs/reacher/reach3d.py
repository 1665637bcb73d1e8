"""ArmReach3D: any 3D arm of :class:`~coachgan_envs.arm3d.Arm3DSpec` reaches FetchReach's goals
in pose control, on a MuJoCo model generated from the arm."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces, utils

from coachgan_envs.arm3d import MJCF_TOOL_SITE, SHIPPED_ARMS, Arm3DSpec, shipped_arm
from coachgan_envs.checks import check_int, check_number
from coachgan_envs.env_checks import (
    RENDER_MODES,
    check_action,
    check_render_mode,
    warn_no_render_mode,
)
from coachgan_envs.reacher.common import MujocoRendering, set_mujoco_state

#: FetchReach-v4's ``initial_gripper_xpos``, the centre of its goal box: the world position of
#: site ``robot0:grip`` after ``reset``, measured once from ``gym.make("FetchReach-v4")``
#: (gymnasium-robotics 1.4.2, mujoco 3.11.0; the same after every reset, whatever the seed).
FETCH_INITIAL_GRIPPER_XPOS = (1.3418337013861898, 0.7491010210236664, 0.5347323744980056)
#: FetchReach-v4's ``target_range``: its goals are ``initial_gripper_xpos + uniform(-0.15,
#: 0.15)`` on each axis (``target_offset`` 0; ``MujocoFetchEnv._sample_goal``).
FETCH_TARGET_RANGE = 0.15
#: FetchReach-v4's ``distance_threshold``, its success radius in metres.
FETCH_DISTANCE_THRESHOLD = 0.05
#: Where FetchReach-v4's own shoulder sits after ``reset`` (the anchor of
#: ``robot0:shoulder_pan_joint``, measured as :data:`FETCH_INITIAL_GRIPPER_XPOS`): 0.62 m behind
#: the goal centre along -x, 0.19 m above it.
FETCH_SHOULDER_POSITION = (0.7243998902466278, 0.7441000000287356, 0.7272582288199408)
#: Where the first joint of a student arm goes by default: 0.55 m behind the goal centre
#: along -x (towards Fetch's base, as Fetch's shoulder is), level with it. From there a
#: least-squares IK with 6 random restarts puts the tool within 1 mm of at least 99.9% of 1000
#: FetchReach goals for each shipped arm (``arm4``, ``arm6``, ``pusher``); Fetch's shoulder
#: itself is too far for ``arm6`` (0.92) and too high for short arms.
DEFAULT_FIRST_JOINT_POSITION = (
    FETCH_INITIAL_GRIPPER_XPOS[0] - 0.55,
    FETCH_INITIAL_GRIPPER_XPOS[1],
    FETCH_INITIAL_GRIPPER_XPOS[2],
)
#: The arm of ``ArmReach3D-v0`` when none is named.
DEFAULT_ARM = "arm4"
#: Rotor inertia (kg m^2) of every joint, so that the servos see about the same inertia
#: whatever the arm's links weigh and its pose (the shipped arms' links add at most 0.35 kg m^2
#: to a joint's, in any pose).
SERVO_ARMATURE = 1.0
#: Simulation step of the model (that of :meth:`Arm3DSpec.to_mjcf` and of FetchReach).
TIMESTEP = 0.002

_REWARD_TYPES = ("dense", "sparse")


def _fs(values: Sequence[float]) -> str:
    return " ".join(repr(float(v)) for v in values)


class ArmReach3DEnv(MujocoRendering, gym.Env, utils.EzPickle):
    """A 3D arm of hinge joints must hold its tool on a goal drawn as FetchReach-v4 draws them.

    Any :class:`~coachgan_envs.arm3d.Arm3DSpec` (``env.unwrapped.arm``) is simulated in MuJoCo
    from its :meth:`~coachgan_envs.arm3d.Arm3DSpec.to_mjcf` model with a position servo on every
    joint, in the world frame of gymnasium-robotics' ``FetchReach-v4``: goals, tool positions,
    the arm's base and the observation are all in that one frame, so that a teacher fitted on
    FetchReach (or on another arm of this env) judges every student in the same coordinates.
    The arm is translated (not turned) so that its first joint's anchor, which no joint moves
    (``arm.first_joint_position``), sits at ``first_joint_position``: by default
    :data:`DEFAULT_FIRST_JOINT_POSITION`, 0.55 m behind FetchReach's goal centre (along -x,
    towards Fetch's base) and level with it, from where every shipped arm reaches almost all
    goals. ``env.unwrapped.arm`` is the arm so placed, whose
    ``tool_position(q)`` is the tool in the world frame.

    Nothing collides (every geom has ``contype="0"``: links pass through each other and the
    floor, which is only drawn), and gravity is off (as if the servos compensated it; FetchReach's
    gripper, moved by a mocap weld, holds its place too), so every pose within the joint limits
    is reached and held exactly.

    ## Action space

    ``Box(-1, 1, (n_joints,), float32)``: the target pose, the joint limits mapped to
    ``[-1, 1]`` (:meth:`Arm3DSpec.denormalize`), which MuJoCo position servos (torque ``kp
    (target - q) - kv qdot``) drive the joints to and hold, as ``PlanarReacher-v0`` with
    ``control="pose"``: what a CoachGAN student outputs. Values outside are clipped; NaN,
    infinite or wrongly shaped actions raise ``ValueError``. With the defaults (``kp`` 100 N m /
    rad, ``kv`` 20 N m s / rad: critical damping of the 1 kg m^2 armature of every joint) a
    constant action held for the 50 steps (2 s) of an episode ends with the tool within 1 mm of
    ``arm.tool_position(arm.denormalize(action))``: from random starts to random poses of each
    shipped arm, the tool is within 1 mm from the 28th step (1.1 s) on and within 1e-6 m at the
    end.

    ## Observation space

    ``Box(float64)`` of size ``3 * n_joints + 6`` (``n = n_joints``), laid out as
    ``PlanarReacher-v0``'s (cos, sin, target, speeds, then the tool):

    ========================  ==============================================  =====
    index                     observation                                     unit
    ========================  ==============================================  =====
    ``0 : n``                 cos of the joint angles                         -
    ``n : 2n``                sin of the joint angles                         -
    ``2n : 2n+3``             goal position (x, y, z): the condition          m
    ``2n+3 : 3n+3``           joint speeds                                    rad/s
    ``3n+3 : 3n+6``           tool position (x, y, z)                         m
    ========================  ==============================================  =====

    Positions are in FetchReach's world frame. The tool position is the MuJoCo tool site's
    after the step, with the kinematics recomputed for the joint angles returned: it equals
    ``arm.tool_position(q)`` of those angles (to 1e-6 m).

    ## Rewards

    ``reward_type="dense"`` (default): ``-distance``, the tool's distance in metres from the
    goal after the step (FetchReachDense's reward, and ``PlanarReacher-v0``'s ``reward_dist``
    with weight 1); ``"sparse"``: ``-1.0`` while ``distance > distance_threshold``, else ``0.0``
    (FetchReach's). No control penalty: the servos' torques are theirs, not the policy's.

    ## Starting state

    Joint angles uniform within ``+-reset_noise_scale`` (0.1 rad) of the middle of their limits
    (the normalised pose 0; clipped to the limits), at rest, the servos holding them; the goal
    ``FETCH_INITIAL_GRIPPER_XPOS + uniform(-0.15, 0.15)`` per axis, FetchReach-v4's
    distribution (:data:`FETCH_INITIAL_GRIPPER_XPOS`, :data:`FETCH_TARGET_RANGE`), drawn after
    the joint angles.

    ## Info: success and the ISV of reaching

    The ``info`` of ``reset`` and of every step holds: ``condition`` (the goal ``(x, y, z)``),
    ``tool_position`` (as the observation reports it) and ``joint_angles`` now, ``distance``
    (``||tool_position - goal||``, m), ``is_success`` (1.0 when ``distance <=
    distance_threshold``, else 0.0), ``goal_reached`` (whether any step of the episode so far
    ended within ``distance_threshold``; ``False`` at reset) and ``goal_step`` (the first such
    step, 1 for the first step after ``reset``; -1 before). From the goal step on, the ISV of
    reaching the goal, as ``PlanarReacher-v0``'s ``fingertip_at_goal`` and
    ``goal_joint_angles``: ``tool_at_goal`` (the tool position after that step) and
    ``goal_joint_angles`` (the joint angles after it). The last step's ``tool_position`` and
    ``joint_angles`` are the episode's final state: the ISV of a pose held to the end, which is
    what :class:`~coachgan_sb3.coachgan.isv_maps.AnalyticFK3D` of the arm gives for that pose.

    The ISV are left out until they exist rather than held as NaN (the env checkers compare
    the infos of two resets with the same seed, and NaN is unequal to itself);
    :meth:`info_placeholders` declares their "not yet" values, which
    :class:`~coachgan_envs.wrappers.FixedInfoKeys` fills in.

    ## CoachGAN conditions

    ``condition_space`` is the goal box ``Box(FETCH_INITIAL_GRIPPER_XPOS - 0.15,
    FETCH_INITIAL_GRIPPER_XPOS + 0.15, (3,), float64)`` and ``condition_slice = (2n, 2n+3)``
    where the observation holds the goal: with ``arm`` and ``control = "pose"``, the arm-env
    protocol a :class:`~coachgan_sb3.CoachGANStudent` reads
    (:mod:`coachgan_sb3.coachgan.protocol`); its ``isv_map="analytic"`` is the arm's
    :class:`~coachgan_sb3.coachgan.isv_maps.AnalyticFK3D`, the tool position.

    ## Episode end

    Never terminates; the registered ``ArmReach3D-v0`` is truncated after 50 steps (2 s), as
    FetchReach-v4 (50 steps of 0.04 s).

    ## Arguments

    - ``arm`` (``"arm4"``): an :class:`~coachgan_envs.arm3d.Arm3DSpec`, or the name of a
      shipped arm (:func:`~coachgan_envs.arm3d.shipped_arm`: ``"arm4"``, ``"arm6"``,
      ``"pusher"``). Its base position is replaced as below; its base rotation is kept.
    - ``first_joint_position`` (``None``): ``(x, y, z)`` in FetchReach's frame where the arm's
      first joint is placed; ``None``: :data:`DEFAULT_FIRST_JOINT_POSITION`. An arm whose
      ``reach`` falls short of every goal from there raises ``ValueError``.
    - ``distance_threshold`` (0.05): success radius in metres, > 0 (FetchReach's).
    - ``reward_type`` (``"dense"``): ``"dense"`` or ``"sparse"``, see above.
    - ``render_mode`` (``None``): ``None``, ``"human"`` (a window) or ``"rgb_array"`` (a
      ``(height, width, 3)`` uint8 image of the arm, the goal and the goal box, from a free
      camera; without a display it renders through OSMesa unless ``MUJOCO_GL`` says otherwise,
      see :func:`~coachgan_envs.reacher.common.make_renderer`). ``"human"`` without a display
      raises ``RuntimeError`` at the first render. ``close()`` frees the renderer.
    - ``frame_skip`` (20): MuJoCo steps of 0.002 s per env step (0.04 s, FetchReach's).
    - ``pose_kp`` (100 N m / rad), ``pose_kv`` (``None``: ``2 sqrt(kp * 1 kg m^2)``, critical
      damping of the joint armature :data:`SERVO_ARMATURE`): gains of the pose servos, the
      ``kv`` a joint damping (integrated implicitly by MuJoCo).
    - ``reset_noise_scale`` (0.1 rad): see "Starting state".
    - ``width``, ``height`` (480): size of rendered images.

    ``reset(options=...)`` accepts ``"condition"`` (the goal ``(x, y, z)``, which may lie
    outside the goal box), ``"joint_angles"`` (``n_joints`` angles within the limits) and
    ``"joint_velocities"``; each replaces its random draw (the draws still happen, so the rest
    of the episode's randomness does not move). :meth:`set_state` sets ``qpos`` (the joint
    angles) and ``qvel`` directly.
    """

    metadata = {"render_modes": list(RENDER_MODES), "render_fps": 25}

    def __init__(
        self,
        arm: Arm3DSpec | str = DEFAULT_ARM,
        first_joint_position: Sequence[float] | None = None,
        distance_threshold: float = FETCH_DISTANCE_THRESHOLD,
        reward_type: str = "dense",
        render_mode: str | None = None,
        frame_skip: int = 20,
        pose_kp: float = 100.0,
        pose_kv: float | None = None,
        reset_noise_scale: float = 0.1,
        width: int = 480,
        height: int = 480,
    ) -> None:
        utils.EzPickle.__init__(
            self,
            arm=arm,
            first_joint_position=first_joint_position,
            distance_threshold=distance_threshold,
            reward_type=reward_type,
            render_mode=render_mode,
            frame_skip=frame_skip,
            pose_kp=pose_kp,
            pose_kv=pose_kv,
            reset_noise_scale=reset_noise_scale,
            width=width,
            height=height,
        )
        if isinstance(arm, str):
            if arm not in SHIPPED_ARMS:
                raise ValueError(
                    f"arm must be an Arm3DSpec or one of {list(SHIPPED_ARMS)}, got {arm!r}"
                )
            arm = shipped_arm(arm)
        elif not isinstance(arm, Arm3DSpec):
            raise ValueError(
                f"arm must be an Arm3DSpec or one of {list(SHIPPED_ARMS)}, got {type(arm).__name__}"
            )
        if first_joint_position is None:
            first_joint_position = DEFAULT_FIRST_JOINT_POSITION
        try:
            mount = np.asarray(first_joint_position, dtype=np.float64)
        except (TypeError, ValueError):
            mount = np.full(0, np.nan)
        if mount.shape != (3,) or not np.all(np.isfinite(mount)):
            raise ValueError(
                f"first_joint_position must be 3 finite numbers (x, y, z), got "
                f"{first_joint_position!r}"
            )
        if reward_type not in _REWARD_TYPES:
            raise ValueError(f"reward_type must be one of {_REWARD_TYPES}, got {reward_type!r}")
        self.reward_type = reward_type
        self.control = "pose"
        self.render_mode = check_render_mode(render_mode)
        self.distance_threshold = check_number(
            "distance_threshold", distance_threshold, low=0.0, strict=True
        )
        self.frame_skip = check_int("frame_skip", frame_skip)
        self.pose_kp = check_number("pose_kp", pose_kp, low=0.0, strict=True)
        if pose_kv is None:
            pose_kv = 2.0 * math.sqrt(self.pose_kp * SERVO_ARMATURE)
        self.pose_kv = check_number("pose_kv", pose_kv, low=0.0)
        self.reset_noise_scale = check_number("reset_noise_scale", reset_noise_scale, low=0.0)
        self.width = check_int("width", width)
        self.height = check_int("height", height)

        centre = np.array(FETCH_INITIAL_GRIPPER_XPOS)
        self.goal_low = centre - FETCH_TARGET_RANGE
        self.goal_high = centre + FETCH_TARGET_RANGE
        shift = mount - arm.first_joint_position
        #: The arm in FetchReach's world frame: its first joint at ``first_joint_position``.
        self.arm: Arm3DSpec = dataclasses.replace(
            arm, base_position=tuple(np.asarray(arm.base_position) + shift)
        )
        nearest = np.clip(mount, self.goal_low, self.goal_high)
        if np.linalg.norm(nearest - mount) > self.arm.reach:
            raise ValueError(
                f"first_joint_position {mount.tolist()} puts every goal out of the arm's reach "
                f"({self.arm.reach:.3g} m from its first joint; the goal box is "
                f"{np.linalg.norm(nearest - mount):.3g} m away at its nearest)"
            )
        self.first_joint_position = self.arm.first_joint_position

        self.xml = self._mjcf()
        self.model = mujoco.MjModel.from_xml_string(self.xml)
        # Set on the model (self.xml keeps to_mjcf's values): see SERVO_ARMATURE, and gravity
        # off as the class docstring says.
        self.model.dof_armature[:] = SERVO_ARMATURE
        self.model.opt.gravity[:] = 0.0
        self.model.vis.global_.offwidth = max(self.model.vis.global_.offwidth, self.width)
        self.model.vis.global_.offheight = max(self.model.vis.global_.offheight, self.height)
        self.data = mujoco.MjData(self.model)
        self.metadata = {**type(self).metadata, "render_fps": 1.0 / self.dt}

        n = self.arm.n_joints
        self.n_joints = n
        self.action_space = spaces.Box(-1.0, 1.0, shape=(n,), dtype=np.float32)
        high = np.concatenate([np.ones(2 * n), np.full(n + 6, np.inf)])
        self.observation_space = spaces.Box(-high, high, dtype=np.float64)
        #: The goal box: the condition space of a CoachGAN teacher and student.
        self.condition_space = spaces.Box(self.goal_low, self.goal_high, dtype=np.float64)
        #: ``(start, stop)`` of the goal in the observation.
        self.condition_slice: tuple[int, int] = (2 * n, 2 * n + 3)

        # Views into MjData and MjModel (their arrays never move).
        self._q = self.data.qpos[:n]
        self._qvel = self.data.qvel[:n]
        self._ctrl = self.data.ctrl
        self._tool = self.data.site_xpos[self.model.site(MJCF_TOOL_SITE).id]
        self._goal = self.model.site_pos[self.model.site("goal").id]
        self._limits = self.arm.limits_array
        self._obs_size = 3 * n + 6
        self._step_count = 0
        self._goal_step = -1
        self._goal_tool = np.full(3, np.nan)
        self._goal_joint_angles = np.full(n, np.nan)

    def _mjcf(self) -> str:
        """The arm's model with its servos, plus the goal, the goal box and a floor (all drawn
        only: sites, and a geom that collides with nothing)."""
        xml = self.arm.to_mjcf(model_name="arm_reach3d", kp=self.pose_kp, damping=self.pose_kv)
        centre = _fs(FETCH_INITIAL_GRIPPER_XPOS)
        r = repr(FETCH_TARGET_RANGE)
        scene = [
            f'\t\t<light name="light" pos="{_fs(FETCH_INITIAL_GRIPPER_XPOS[:2])} 3" '
            'dir="0 0 -1" directional="true" castshadow="false"/>',
            '\t\t<geom name="floor" type="plane" size="2 2 0.05" '
            f'pos="{_fs(FETCH_INITIAL_GRIPPER_XPOS[:2])} 0" rgba="0.85 0.85 0.8 1"/>',
            f'\t\t<site name="goal_box" type="box" size="{r} {r} {r}" pos="{centre}" '
            'rgba="0.2 0.8 0.2 0.12"/>',
            f'\t\t<site name="goal" type="sphere" size="0.03" pos="{centre}" '
            'rgba="0.1 0.9 0.1 1"/>',
        ]
        head, tail = xml.split("\t</worldbody>")
        return head + "\n".join(scene) + "\n\t</worldbody>" + tail

    # --- state ----------------------------------------------------------------------------------

    @property
    def dt(self) -> float:
        """Seconds per env step."""
        return self.model.opt.timestep * self.frame_skip

    @property
    def joint_angles(self) -> np.ndarray:
        return self._q.copy()

    @property
    def joint_velocities(self) -> np.ndarray:
        return self._qvel.copy()

    @property
    def tool_position(self) -> np.ndarray:
        """The tool ``(x, y, z)`` as the observation reports it (the MuJoCo tool site)."""
        return self._tool.copy()

    @property
    def goal(self) -> np.ndarray:
        return self._goal.copy()

    @property
    def condition(self) -> np.ndarray:
        """The episode's CoachGAN condition: its goal (x, y, z), float64."""
        return self.goal

    def set_state(self, qpos: np.ndarray, qvel: np.ndarray) -> None:
        """Set ``qpos`` (the ``n_joints`` joint angles) and ``qvel``, then recompute the
        kinematics (``mj_forward``), as gymnasium's ``MujocoEnv.set_state``."""
        set_mujoco_state(self.model, self.data, qpos, qvel)

    # --- gymnasium API --------------------------------------------------------------------------

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        options = dict(options or {})
        joint_angles = options.pop("joint_angles", None)
        joint_velocities = options.pop("joint_velocities", None)
        goal = options.pop("condition", None)
        if options:
            raise ValueError(
                f"unknown reset options {sorted(options)}; allowed: 'condition' (the goal), "
                "'joint_angles', 'joint_velocities'"
            )
        n, rng = self.n_joints, self.np_random
        mujoco.mj_resetData(self.model, self.data)
        noise = self.reset_noise_scale
        q = self.arm.clip(self.arm.pose_center + rng.uniform(-noise, noise, size=n))
        drawn_goal = rng.uniform(self.goal_low, self.goal_high)
        qvel = np.zeros(n)
        if joint_angles is not None:
            q = self._check_vector("joint_angles", joint_angles, n)
            low, high = self._limits[:, 0], self._limits[:, 1]
            if np.any(q < low - 1e-9) or np.any(q > high + 1e-9):
                raise ValueError(
                    f"joint_angles must lie within the joint limits {self._limits.tolist()}, "
                    f"got {q.tolist()}"
                )
        if joint_velocities is not None:
            qvel = self._check_vector("joint_velocities", joint_velocities, n)
        self._goal[:] = drawn_goal if goal is None else self._check_vector("condition", goal, 3)
        self._ctrl[:] = q  # the servos hold the starting pose
        self.set_state(q, qvel)
        self._step_count, self._goal_step = 0, -1
        if self.render_mode == "human":
            self.render()
        return self._get_obs(), self._state_info(self._distance())

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        values = check_action(action, self.action_space.shape, clip=True)
        self._ctrl[:] = self.arm.denormalize(values)
        mujoco.mj_step(self.model, self.data, nstep=self.frame_skip)
        # mj_step leaves the positions of its last substep's start: recompute them for the
        # joint angles it returns.
        mujoco.mj_kinematics(self.model, self.data)
        distance = self._distance()
        if self.reward_type == "dense":
            reward = -distance
        else:
            reward = -1.0 if distance > self.distance_threshold else 0.0
        if self.render_mode == "human":
            self.render()
        return self._get_obs(), reward, False, False, self._goal_info(distance)

    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            warn_no_render_mode()
            return None
        # Between the arm's first joint and the goal box, seen from the side and a little above.
        lookat = 0.5 * (self.first_joint_position + np.array(FETCH_INITIAL_GRIPPER_XPOS))
        camera = {"lookat": lookat, "distance": 2.0, "elevation": -25.0, "azimuth": 120.0}
        return self._render(camera)

    # --- internals ------------------------------------------------------------------------------

    def _distance(self) -> float:
        return float(np.linalg.norm(self._tool - self._goal))

    def _get_obs(self) -> np.ndarray:
        n = self.n_joints
        obs = np.empty(self._obs_size)
        np.cos(self._q, out=obs[:n])
        np.sin(self._q, out=obs[n : 2 * n])
        obs[2 * n : 2 * n + 3] = self._goal
        obs[2 * n + 3 : 3 * n + 3] = self._qvel
        obs[3 * n + 3 :] = self._tool
        return obs

    def _goal_info(self, distance: float) -> dict[str, Any]:
        """Count the step and return its ``info`` (state, success and, from the goal step on,
        the ISV of reaching the goal) for a step that ended ``distance`` from the goal."""
        self._step_count += 1
        if distance <= self.distance_threshold and self._goal_step < 0:
            self._goal_step = self._step_count
            self._goal_tool = self._tool.copy()
            self._goal_joint_angles = self._q.copy()
        info = self._state_info(distance)
        if self._goal_step > 0:
            info["tool_at_goal"] = self._goal_tool.copy()
            info["goal_joint_angles"] = self._goal_joint_angles.copy()
        return info

    def _state_info(self, distance: float) -> dict[str, Any]:
        """The entries of every ``info``, from ``reset`` on."""
        return {
            "condition": self._goal.copy(),
            "tool_position": self._tool.copy(),
            "joint_angles": self._q.copy(),
            "distance": distance,
            "is_success": float(distance <= self.distance_threshold),
            "goal_reached": self._goal_step > 0,
            "goal_step": self._goal_step,
        }

    def info_placeholders(self) -> dict[str, Any]:
        """The "not yet" value of every ``info`` entry that is not in every ``info`` from
        ``reset`` on: NaN for the ISV of reaching the goal, of the shapes and types their real
        values have (see "Info" in the class docstring)."""
        return {
            "tool_at_goal": np.full(3, np.nan),
            "goal_joint_angles": np.full(self.n_joints, np.nan),
        }

    @staticmethod
    def _check_vector(name: str, value: Any, length: int) -> np.ndarray:
        try:
            v = np.asarray(value, dtype=np.float64)
        except (TypeError, ValueError):
            v = np.full(0, np.nan)
        if v.shape != (length,) or not np.all(np.isfinite(v)):
            raise ValueError(f"{name} must be {length} finite numbers, got {value!r}")
        return v
