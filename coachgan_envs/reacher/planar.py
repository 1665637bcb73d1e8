"""PlanarReacher: Gymnasium's Reacher-v5 generalised to N links, on a generated MuJoCo model."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces, utils

from coachgan_envs.arm import ArmSpec
from coachgan_envs.checks import check_int, check_number
from coachgan_envs.env_checks import (
    RENDER_MODES,
    check_action,
    check_render_mode,
    warn_no_render_mode,
)
from coachgan_envs.reacher.common import MujocoRendering, set_mujoco_state
from coachgan_envs.reacher.mjcf import (
    CONTROLS,
    REACHER_GEAR,
    arena_scale,
    reacher_arm,
    reacher_mjcf,
)


class PlanarReacherEnv(MujocoRendering, gym.Env, utils.EzPickle):
    """A planar arm of ``n_links`` hinged links must bring its fingertip to a random target.

    Gymnasium's Reacher-v5 generalised to any number of links: the MuJoCo model is generated
    from the arm's :class:`ArmSpec` (``env.unwrapped.arm``, base at the origin, ``q[0]``
    absolute, ``q[i]`` relative to link ``i-1``). With ``n_links=2`` and the default arguments
    the model is ``reacher.xml`` (same masses, inertias, joints, actuators, contacts, timestep
    0.01 s, RK4, ``frame_skip`` 2) and the env is Reacher-v5: from the same state and actions
    both give the same observations and rewards, and a seed gives both the same initial state.

    Nothing collides (as in reacher.xml, every geom has ``contype="0"``): the links pass
    through each other, the walls are only drawn, and every pose within the joint limits can
    be reached.

    The fingertip is 1 cm beyond the end of the last link, as in ``reacher.xml``: it is the
    tip of the arm's tool, ``arm.forward_kinematics(q).tool_tip`` (``arm.tool_length`` is that
    offset).
    Distances are in metres; the default links share 0.2 m whatever their number, so every
    ``n_links`` works in Reacher-v5's arena. Other lengths scale reacher.xml's arena, the target
    disc, the default fingertip offset, the geoms' radii and the camera by ``scale``, the total
    link length over 0.2 m (:func:`~coachgan_envs.reacher.mjcf.arena_scale`).

    ## Action space

    ``Box(-1, 1, (n_links,), float32)``; values outside are clipped, NaN, infinite or wrongly
    shaped actions raise ``ValueError``. (Reacher-v5 leaves the clamping to MuJoCo and
    penalises the unclipped action; inside the action space the two agree.)

    - ``control="torque"``: joint torques as a fraction of ``max_torque`` (200 N m, the gear of
      reacher.xml's motors), Reacher-v5's action.
    - ``control="pose"``: a target pose, the joint limits mapped to ``[-1, 1]``
      (:meth:`ArmSpec.denormalize`): MuJoCo PD position servos (torque ``kp (target - q) -
      kv qdot``, at most ``max_torque``) drive the joints there and hold them. What a CoachGAN
      student outputs. The servos run inside MuJoCo's integrator, at every RK4 stage, so they
      stay stable and cost no Python per substep.

    ## Observation space

    ``Box(float64)`` of size ``3 * n_links + 4``, Reacher-v5's layout (its 10 entries for two
    links):

    ========================  ==============================================  =====
    index                     observation                                     unit
    ========================  ==============================================  =====
    ``0 : n``                 cos of the joint angles                         -
    ``n : 2n``                sin of the joint angles                         -
    ``2n : 2n+2``             target position (x, y)                          m
    ``2n+2 : 3n+2``           joint speeds                                    rad/s
    ``3n+2 : 3n+4``           fingertip - target (x, y)                       m
    ========================  ==============================================  =====

    The fingertip position is MuJoCo's ``data.xpos`` of body ``fingertip`` after the step, as
    Reacher-v5 reads it. With RK4 that is the position at the integrator's last stage: it can
    differ from the forward kinematics of the returned joint angles by up to about 8 mm while
    the arm swings at full torque, and equals it at rest.

    ## Rewards

    ``reward = reward_dist + reward_ctrl`` with ``reward_dist = -reward_dist_weight *
    ||fingertip - target||`` (after the step) and ``reward_ctrl = -reward_control_weight *
    ||tau / max_torque||^2``, ``tau`` the joint torques: the (clipped) action itself under
    torque control, the servo torques at the end of the step under pose control. ``info``
    holds ``reward_dist`` and ``reward_ctrl``. The weights default to 1 and 1, the values
    ``gym.make("Reacher-v5")`` uses (its documentation says 0.1 for the control weight, its
    code uses 1).

    ## Starting state

    As Reacher-v5: joint angles uniform in ``+-reset_noise_scale`` (0.1 rad), joint speeds
    uniform in ``+-reset_velocity_noise`` (0.005 rad/s), the target uniform in the disc of
    radius ``target_radius`` (0.2 m by default, the total link length in general), drawn in
    Reacher-v5's order so that a seed gives the same episode.

    ## Info: success and the ISV of reaching

    The ``info`` of ``reset`` and of every step holds: ``condition`` (the target ``(x, y)``),
    ``fingertip`` (``(x, y)``, as the observation reports it) and ``joint_angles`` now,
    ``distance`` (``||fingertip - target||``, m), ``is_success`` (1.0 when ``distance <=
    distance_threshold``, else 0.0), ``goal_reached`` (whether any step of the episode so far
    ended within ``distance_threshold``; ``False`` at reset) and ``goal_step`` (the first such
    step, 1 for the first step after ``reset``; -1 before). Every step's also holds
    ``reward_dist`` and ``reward_ctrl``. From the goal step on, the intermediate state variables
    (ISV) of reaching the goal: ``fingertip_at_goal`` (the fingertip after that step) and
    ``goal_joint_angles`` (the joint angles after it).
    :class:`~coachgan_envs.wrappers.GoalISVRecorder` turns episodes into datasets of them.

    The ISV (and the reward terms, at reset) are left out until they exist, rather than held
    as NaN placeholders: Gymnasium's ``check_env`` (and SB3's) compare the infos of two resets
    and steps with the same seed, and NaN is unequal to itself. :meth:`info_placeholders`
    declares their "not yet" values (NaN; ``goal_step == -1`` already says the goal was not
    reached), and :class:`~coachgan_envs.wrappers.FixedInfoKeys` fills them in for whatever
    needs the same keys in every ``info`` from ``reset`` on, such as Minari's ``DataCollector``.

    ## CoachGAN conditions

    ``condition_space`` is the ``Box(-target_radius, target_radius, (2,), float64)`` around the
    disc the targets are drawn from, and ``condition_slice = (2n, 2n+2)`` where the
    observation holds the target: with ``arm`` and ``control``, the arm-env protocol a
    :class:`~coachgan_sb3.CoachGANStudent` reads (:mod:`coachgan_sb3.coachgan.protocol`).

    ## Episode end

    Never terminates; the registered ``PlanarReacher-v0`` is truncated after 50 steps (1 s).

    ## Arguments

    - ``n_links`` (2): links (and hinge joints) of the arm, any integer >= 1.
    - ``link_lengths`` (``None``): one length per link; by default ``n_links`` equal links of
      0.2 m in all (two of 0.1 m: Reacher-v5's).
    - ``control`` (``"torque"``): ``"torque"`` or ``"pose"``, see above.
    - ``render_mode`` (``None``): ``None``, ``"human"`` (a window) or ``"rgb_array"`` (a
      top-down ``(height, width, 3)`` uint8 image of the whole arena; works without a display
      through OSMesa). ``"human"`` without a display raises ``RuntimeError`` at the first
      render (GLFW would abort the process). ``close()`` frees the renderer; an env nobody
      closes frees it when garbage collected or at interpreter exit.
    - ``reward_dist_weight`` (1.0), ``reward_control_weight`` (1.0): reward weights, >= 0.
    - ``frame_skip`` (2): MuJoCo steps of 0.01 s per env step.
    - ``fingertip_offset`` (``None``): fingertip beyond the end of the last link, > 0;
      ``None``: 0.01 m (reacher.xml's) times the scale.
    - ``joint_limits`` (``None``): ``(low, high)`` radians per joint, the range of pose
      control. ``None``: ``(-pi, pi)`` for the first joint, which is unlimited in MuJoCo (any
      range of a full turn is), and ``(-3, 3)`` for the others, Reacher-v5's ``joint1``.
    - ``target_radius`` (``None``): radius of the disc targets are drawn from, at most
      ``0.27 * scale`` (the target's slide range, inside the walls); ``None``: the total link
      length.
    - ``max_torque`` (200.0 N m): torque at action 1 (torque control), servo torque limit
      (pose control).
    - ``pose_kp`` (100 N m / rad), ``pose_kv`` (``None``: ``2 sqrt(kp) - 1``, critical damping
      of a joint's unit armature less its damping of 1): gains of the pose servos. With the defaults
      a joint moving across its whole range (6 rad, at the torque limit most of the way) is
      within 0.03 rad of its target after 40 steps (0.8 s), within 0.005 rad after 50.
    - ``reset_noise_scale`` (0.1 rad), ``reset_velocity_noise`` (0.005 rad/s): see above.
    - ``width``, ``height`` (480): size of rendered images.
    - ``distance_threshold`` (``None``): success radius in metres, > 0; ``None`` gives a tenth
      of the total link length, 0.02 m for the default links (twice the fingertip's radius).

    ``reset(options=...)`` accepts ``"joint_angles"`` (``n_links`` angles), ``"joint_velocities"``
    and ``"condition"`` (the target x, y, as every CoachGAN arm env names its condition;
    ``"target"`` is the same); each replaces its random draw (the draws still happen, so the rest
    of the episode's randomness does not move). :meth:`set_state` sets ``qpos`` (joint angles,
    then target x, y) and ``qvel`` directly, like MuJoCo envs' ``set_state``.
    """

    metadata = {"render_modes": list(RENDER_MODES), "render_fps": 50}

    def __init__(
        self,
        n_links: int = 2,
        link_lengths: Sequence[float] | None = None,
        control: str = "torque",
        render_mode: str | None = None,
        reward_dist_weight: float = 1.0,
        reward_control_weight: float = 1.0,
        frame_skip: int = 2,
        fingertip_offset: float | None = None,
        joint_limits: Sequence[Sequence[float]] | None = None,
        target_radius: float | None = None,
        max_torque: float = REACHER_GEAR,
        pose_kp: float = 100.0,
        pose_kv: float | None = None,
        reset_noise_scale: float = 0.1,
        reset_velocity_noise: float = 0.005,
        width: int = 480,
        height: int = 480,
        distance_threshold: float | None = None,
    ) -> None:
        utils.EzPickle.__init__(
            self,
            n_links=n_links,
            link_lengths=link_lengths,
            control=control,
            render_mode=render_mode,
            reward_dist_weight=reward_dist_weight,
            reward_control_weight=reward_control_weight,
            frame_skip=frame_skip,
            fingertip_offset=fingertip_offset,
            joint_limits=joint_limits,
            target_radius=target_radius,
            max_torque=max_torque,
            pose_kp=pose_kp,
            pose_kv=pose_kv,
            reset_noise_scale=reset_noise_scale,
            reset_velocity_noise=reset_velocity_noise,
            width=width,
            height=height,
            distance_threshold=distance_threshold,
        )
        if control not in CONTROLS:
            raise ValueError(f"control must be one of {CONTROLS}, got {control!r}")
        self.arm: ArmSpec = reacher_arm(n_links, link_lengths, fingertip_offset, joint_limits)
        self.control = control
        self.render_mode = check_render_mode(render_mode)
        self.frame_skip = check_int("frame_skip", frame_skip)
        self.width = check_int("width", width)
        self.height = check_int("height", height)
        self.reward_dist_weight = check_number("reward_dist_weight", reward_dist_weight, low=0.0)
        self.reward_control_weight = check_number(
            "reward_control_weight", reward_control_weight, low=0.0
        )
        self.max_torque = check_number("max_torque", max_torque, low=0.0, strict=True)
        self.pose_kp = check_number("pose_kp", pose_kp, low=0.0, strict=True)
        if pose_kv is None:
            # Critical damping of a joint of inertia ~1 (the armature; the links weigh grams),
            # less the joint's own damping of 1.
            pose_kv = max(0.0, 2.0 * math.sqrt(self.pose_kp) - 1.0)
        self.pose_kv = check_number("pose_kv", pose_kv, low=0.0)
        self.reset_noise_scale = check_number("reset_noise_scale", reset_noise_scale, low=0.0)
        self.reset_velocity_noise = check_number(
            "reset_velocity_noise", reset_velocity_noise, low=0.0
        )
        scale = arena_scale(self.arm)
        max_radius = 0.27 * scale
        if target_radius is None:
            target_radius = sum(self.arm.link_lengths)
        self.target_radius = check_number("target_radius", target_radius, low=0.0, strict=True)
        if self.target_radius > max_radius:
            raise ValueError(
                f"target_radius must be <= {max_radius:.4g} (the target's range inside the "
                f"walls for these links), got {self.target_radius!r}"
            )
        if distance_threshold is None:
            distance_threshold = 0.1 * sum(self.arm.link_lengths)
        self.distance_threshold = check_number(
            "distance_threshold", distance_threshold, low=0.0, strict=True
        )

        # A string, not a temporary file: nothing to clean up, nothing written to disk, and
        # gymnasium's MujocoEnv (which needs a path) is not needed for a loop this small.
        self.xml = reacher_mjcf(
            self.arm,
            control=control,
            max_torque=self.max_torque,
            kp=self.pose_kp,
            kv=self.pose_kv,
        )
        self.model = mujoco.MjModel.from_xml_string(self.xml)
        self.model.vis.global_.offwidth = max(self.model.vis.global_.offwidth, self.width)
        self.model.vis.global_.offheight = max(self.model.vis.global_.offheight, self.height)
        self.data = mujoco.MjData(self.model)
        self.init_qpos = self.data.qpos.copy()
        self.init_qvel = self.data.qvel.copy()
        self.metadata = {**self.metadata, "render_fps": int(round(1.0 / self.dt))}

        n = self.arm.n_joints
        self.n_links = n
        self.action_space = spaces.Box(-1.0, 1.0, shape=(n,), dtype=np.float32)
        high = np.concatenate([np.ones(2 * n), np.full(n + 4, np.inf)])
        self.observation_space = spaces.Box(-high, high, dtype=np.float64)
        r = self.target_radius
        #: Box around the targets' disc: the condition space of a CoachGAN teacher and student.
        self.condition_space = spaces.Box(-r, r, shape=(2,), dtype=np.float64)
        #: ``(start, stop)`` of the target in the observation.
        self.condition_slice: tuple[int, int] | None = (2 * n, 2 * n + 2)

        # Views into MjData, read every step without named look-ups (MjData's arrays never move).
        data = self.data
        tip = self.model.body("fingertip").id
        target = self.model.body("target").id
        self._q = data.qpos[:n]
        self._qvel = data.qvel[:n]
        self._target_qpos = data.qpos[n : n + 2]
        self._tip_xy = data.xpos[tip, :2]
        self._target_xy = data.xpos[target, :2]
        self._ctrl = data.ctrl
        self._actuator_force = data.actuator_force
        self._obs_size = 3 * n + 4
        # The episode's steps so far and its ISV of reaching the goal (see _goal_info).
        self._step_count = 0
        self._goal_step = -1
        self._goal_fingertip = np.full(2, np.nan)
        self._goal_joint_angles = np.full(n, np.nan)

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
    def fingertip(self) -> np.ndarray:
        """Fingertip ``(x, y)`` as the observation reports it (MuJoCo's body position)."""
        return self._tip_xy.copy()

    @property
    def target(self) -> np.ndarray:
        return self._target_qpos.copy()

    @property
    def condition(self) -> np.ndarray:
        """The episode's CoachGAN condition: its target (x, y), float64."""
        return self.target

    def set_state(self, qpos: np.ndarray, qvel: np.ndarray) -> None:
        """Set ``qpos`` (``n_links`` joint angles, target x, y) and ``qvel``, then recompute
        the kinematics (``mj_forward``), as gymnasium's ``MujocoEnv.set_state``."""
        set_mujoco_state(self.model, self.data, qpos, qvel)

    # --- gymnasium API --------------------------------------------------------------------------

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        super().reset(seed=seed)
        options = dict(options or {})
        joint_angles = options.pop("joint_angles", None)
        joint_velocities = options.pop("joint_velocities", None)
        target = options.pop("condition", None)
        if "target" in options:  # its name before every arm env took "condition"
            if target is not None:
                raise ValueError("give reset option 'condition' or 'target', not both")
            target = options.pop("target")
        if options:
            raise ValueError(
                f"unknown reset options {sorted(options)}; allowed: 'joint_angles', "
                "'joint_velocities', 'condition' (the target; 'target' is the same)"
            )
        mujoco.mj_resetData(self.model, self.data)
        n, rng = self.n_links, self.np_random
        # Reacher-v5's draws, in its order: noise for all of qpos (the target's is overwritten),
        # the target by rejection from the square, noise for all of qvel.
        qpos = self.init_qpos + rng.uniform(
            low=-self.reset_noise_scale, high=self.reset_noise_scale, size=self.model.nq
        )
        r = self.target_radius
        while True:
            goal = rng.uniform(low=-r, high=r, size=2)
            if np.linalg.norm(goal) < r:
                break
        qpos[n:] = goal
        qvel = self.init_qvel + rng.uniform(
            low=-self.reset_velocity_noise, high=self.reset_velocity_noise, size=self.model.nv
        )
        qvel[n:] = 0.0
        if joint_angles is not None:
            qpos[:n] = self._check_vector("joint_angles", joint_angles, n)
        if joint_velocities is not None:
            qvel[:n] = self._check_vector("joint_velocities", joint_velocities, n)
        if target is not None:
            goal = self._check_vector("target", target, 2)
            limit = self.model.jnt_range[self.model.joint("target_x").id, 1]
            if np.max(np.abs(goal)) > limit:
                raise ValueError(f"target must lie within +-{limit:.4g} on each axis, got {goal}")
            qpos[n:] = goal
        self.set_state(qpos, qvel)
        self._step_count, self._goal_step = 0, -1
        if self.render_mode == "human":
            self.render()
        return self._get_obs(), self._reset_info()

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        reward_ctrl = self._simulate(action)
        obs = self._get_obs()
        distance = math.hypot(obs[-2], obs[-1])
        reward_dist = -self.reward_dist_weight * distance
        if self.render_mode == "human":
            self.render()
        info = {"reward_dist": reward_dist, "reward_ctrl": reward_ctrl, **self._goal_info(distance)}
        return obs, reward_dist + reward_ctrl, False, False, info

    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            warn_no_render_mode()
            return None
        height = float(self.model.cam_pos[self.model.camera("top").id, 2])
        # The window's free camera, set like the "top" camera the images come from.
        free_camera = {
            "lookat": np.zeros(3),
            "distance": height,
            "elevation": -90.0,
            "azimuth": 90.0,
        }
        return self._render(free_camera, "top" if self.render_mode == "rgb_array" else None)

    # --- internals, shared with the goal-conditioned variant ------------------------------------

    def _simulate(self, action: Any) -> float:
        """Check and apply ``action`` for one env step; return the step's ``reward_ctrl``."""
        values = check_action(action, self.action_space.shape, clip=True)
        self._ctrl[:] = values
        mujoco.mj_step(self.model, self.data, nstep=self.frame_skip)
        if self.control == "torque":
            effort = sum(v * v for v in values)
        else:
            force = self._actuator_force
            effort = float(force @ force) / (self.max_torque * self.max_torque)
        return -self.reward_control_weight * effort

    def _get_obs(self) -> Any:
        n = self.n_links
        obs = np.empty(self._obs_size)
        np.cos(self._q, out=obs[:n])
        np.sin(self._q, out=obs[n : 2 * n])
        obs[2 * n : 2 * n + 2] = self._target_qpos
        obs[2 * n + 2 : 3 * n + 2] = self._qvel
        np.subtract(self._tip_xy, self._target_xy, out=obs[3 * n + 2 :])
        return obs

    def _goal_info(self, distance: float) -> dict[str, Any]:
        """Count the step and return ``info``'s state, success and ISV entries for a step that
        ended ``distance`` from the target."""
        self._step_count += 1
        success = distance <= self.distance_threshold
        if success and self._goal_step < 0:
            self._goal_step = self._step_count
            self._goal_fingertip = self._tip_xy.copy()
            self._goal_joint_angles = self._q.copy()
        info = self._state_info(distance)
        if self._goal_step > 0:
            info["fingertip_at_goal"] = self._goal_fingertip.copy()
            info["goal_joint_angles"] = self._goal_joint_angles.copy()
        return info

    def _state_info(self, distance: float) -> dict[str, Any]:
        """The entries of every ``info``, from ``reset`` on (the last step's are the final
        state a :class:`~coachgan_envs.wrappers.GoalISVRecorder` row records)."""
        return {
            "condition": self._target_qpos.copy(),
            "fingertip": self._tip_xy.copy(),
            "joint_angles": self._q.copy(),
            "distance": distance,
            "is_success": float(distance <= self.distance_threshold),
            "goal_reached": self._goal_step > 0,
            "goal_step": self._goal_step,
        }

    def _reset_info(self) -> dict[str, Any]:
        return self._state_info(float(np.linalg.norm(self._tip_xy - self._target_qpos)))

    def info_placeholders(self) -> dict[str, Any]:
        """The "not yet" value of every ``info`` entry that is not in every ``info`` from
        ``reset`` on: NaN for the ISV of reaching the goal and for the reward terms at reset,
        of the shapes and types their real values have (see "Info" in the class docstring)."""
        return {
            "reward_dist": math.nan,
            "reward_ctrl": math.nan,
            "fingertip_at_goal": np.full(2, np.nan),
            "goal_joint_angles": np.full(self.n_links, np.nan),
        }

    @staticmethod
    def _check_vector(name: str, value: Any, length: int) -> np.ndarray:
        v = np.asarray(value, dtype=np.float64)
        if v.shape != (length,) or not np.all(np.isfinite(v)):
            raise ValueError(f"{name} must be {length} finite numbers, got {value!r}")
        return v
