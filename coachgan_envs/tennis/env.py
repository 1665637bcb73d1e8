"""Tennis2D: a planar arm with a bat returns a ball to a target on a wall (pymunk physics)."""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
import pymunk
from gymnasium import spaces

from coachgan_envs.arm import DEFAULT_TOOL_LENGTH, ArmSpec
from coachgan_envs.checks import check_int, check_number
from coachgan_envs.env_checks import (
    RENDER_MODES,
    check_action,
    check_render_mode,
    warn_no_render_mode,
)
from coachgan_envs.registration import max_episode_steps
from coachgan_envs.tennis.court import CONDITION_NAMES, Court, LaunchRanges, check_launches

# Collision types of the pymunk shapes.
_BALL, _BAT, _LINK = range(1, 4)
_CONTROLS = ("velocity", "pose")
_set_position = pymunk.Body.position.fset
_set_angle = pymunk.Body.angle.fset
_set_velocity = pymunk.Body.velocity.fset
_set_angular_velocity = pymunk.Body.angular_velocity.fset
# Chipmunk's own step and position getter, called directly in the physics loop: pymunk's
# wrappers cost more than the step itself for this small world, and they only add the
# bookkeeping of bodies added or removed during a step, which this env never does.
_space_step = pymunk._chipmunk.lib.cpSpaceStep
_body_position = pymunk._chipmunk.lib.cpBodyGetPosition


N_CONDITION = len(CONDITION_NAMES)


def condition_from_observation(obs: np.ndarray) -> np.ndarray:
    """The launch condition ``(x, y, vx, vy, target_height)``: the last entries of a Tennis2D
    observation, or of a batch of them."""
    return obs[..., -N_CONDITION:]


class Tennis2DEnv(gym.Env):
    """A planar serial arm with a bat must intercept a ball and send it back to a wall target.

    The task of the CoachGAN paper (Mounsif et al., ICINCO 2020, section 4). The court is 2D, in
    metres and seconds, with gravity: the floor is ``y = 0``, the wall is ``x = 0`` with a target
    height on it, and the arm stands on the floor at ``x = 2.5`` (by default). Each episode a ball
    is launched from near the wall towards the arm; the arm must hit it with its bat so that it
    flies back and strikes the wall close to the target height. The ball, the floor, the wall and
    the collisions are simulated by pymunk; the arm is kinematic (it goes where its joint
    controller sends it, whatever it hits) and follows :meth:`ArmSpec.forward_kinematics` exactly
    at every control step and along the chord between two steps.

    ## Action space

    ``Box(-1, 1, (n_joints,), float32)``; values outside are clipped, NaN, infinite or wrongly
    shaped actions raise ``ValueError``.

    - ``control="velocity"``: joint speeds as a fraction of ``max_joint_speed`` (the MDP the
      paper's PPO expert is trained on). Joints stop at their limits.
    - ``control="pose"``: a target pose, the joint limits mapped to ``[-1, 1]``
      (:meth:`ArmSpec.normalize`). A joint controller drives every joint towards its target at up
      to ``max_joint_speed`` and holds it there: what a CoachGAN student outputs for a ball.

    ## Observation space

    ``Box(float32)`` of size ``3 * n_joints + 9``:

    ==============================  =========================================  =====
    index                           observation                                unit
    ==============================  =========================================  =====
    ``0 : n``                       cos of the joint angles                    -
    ``n : 2n``                      sin of the joint angles                    -
    ``2n : 3n``                     joint speeds                               rad/s
    ``3n : 3n+2``                   ball position (x, y)                       m
    ``3n+2 : 3n+4``                 ball velocity (vx, vy)                     m/s
    ``3n+4 : 3n+8``                 launch state (x, y, vx, vy) of the episode m, m/s
    ``3n+8``                        target height on the wall                  m
    ==============================  =========================================  =====

    The last five entries, in the order of :data:`CONDITION_NAMES`, are the launch condition
    ``c`` of the paper's conditional GAN (:func:`condition_from_observation` reads them, and
    ``condition_slice`` says where they are); ``env.unwrapped.condition`` gives it in float64.
    With ``arm``, ``control`` and ``condition_space``, this is the arm-env protocol a
    :class:`~coachgan_sb3.CoachGANStudent` reads (:mod:`coachgan_sb3.coachgan.protocol`).

    ## Rewards

    The paper's equation 6, ``r = alpha * [ball above height_threshold]
    + c_wall * (beta + gamma * exp(-d))``: ``c_wall`` is 1 on the step the ball strikes the wall
    after a bat contact, ``d`` is the distance (m) between that impact and the target height.
    An optional shaping term ``contact_bonus`` (0 by default, so eq. 6 exactly) is paid on the
    step the ball is intercepted. ``info["reward_height"]``, ``info["reward_contact"]`` and
    ``info["reward_wall"]`` hold the terms.

    ## Episode end

    Terminated when the ball touches the floor, leaves the court behind the arm (its centre
    within a radius of the out line ``x = 4.2``) or strikes the wall, whatever its speed: the
    boundaries are tested as half-planes after every physics step, the episode ends at the exact
    crossing, and the last observation shows the ball where it struck, with the velocity it
    struck with; ``info["terminated_by"]`` says which (``"floor"``, ``"wall"`` or ``"out"``).
    Truncated by the ``TimeLimit`` of the registered id after 150 steps (3 s).

    ## Info: the intermediate state variables (ISV)

    Always: ``condition``, ``bat_contact`` and ``contact_step`` (first bat contact and its env
    step, -1 before), ``intercepted`` (the ball's first contact with the arm was the bat),
    ``is_success`` (intercepted and returned to the wall), ``terminated_by`` (``""`` until the
    episode terminates) and the reward terms. From the first
    bat contact on: ``bat_position`` (bat centre at that contact), ``contact_joint_angles`` and
    ``rebound_velocity`` (ball velocity just after it). From the wall impact of a hit ball on:
    ``wall_impact_height``.

    An event's entries are left out until it happened, rather than held as NaN placeholders:
    Gymnasium's ``check_env`` (and SB3's) compare the infos of two resets and steps with the
    same seed, and NaN is unequal to itself. :meth:`info_placeholders` declares their "not yet"
    values (NaN; ``contact_step == -1`` and ``not bat_contact`` already say there was no
    contact), and :class:`~coachgan_envs.wrappers.FixedInfoKeys` fills them in for whatever
    needs the same keys in every ``info`` from ``reset`` on, such as Minari's ``DataCollector``.

    ## Well posed

    Measured with ``python -m benchmarks.tennis_well_posed --launches 1000`` (seed 0): some pose
    intercepts 99.4% of the launches for the default 4-joint arm and 99.5% for the 5-joint arm;
    the best fixed pose found intercepts 21.3% (4 joints) and 21.1% (5 joints) of the launches
    it was picked on, 17.9% and 20.2% of as many held-out launches.

    ## Arguments

    - ``n_joints`` (4): joints of the arm, each with a link.
    - ``link_lengths`` (``None``): one length per joint; by default ``n_joints`` equal links of
      1.5 m in all, so that arms of 3 to 6 joints can all solve the task.
    - ``bat_length`` (0.2): length of the bat, held in line with the last link (the arm's
      tool: ``arm.tool_length``).
    - ``control`` (``"velocity"``): ``"velocity"`` or ``"pose"``, see above.
    - ``render_mode`` (``None``): ``None``, ``"human"`` (a window) or ``"rgb_array"``.
    - ``launch_x``, ``launch_y``, ``launch_vx``, ``launch_vy``, ``target_height``: ``(low, high)``
      uniform ranges of the launch condition (defaults in :class:`LaunchRanges`). Every launch
      they allow must start inside the court between the wall and the arm, above the floor, move
      towards the arm at a speed the physics step carries, and aim at the wall above the floor
      (:func:`~coachgan_envs.tennis.court.check_launches`; ``ValueError`` naming the entry
      otherwise). ``options["condition"]`` at reset follows the same rule.
    - ``alpha`` (0.01), ``beta`` (1.0), ``gamma`` (2.0), ``height_threshold`` (0.3 m): reward
      constants of eq. 6; ``contact_bonus`` (0.0): reward for intercepting the ball.
    - ``max_joint_speed`` (8.0 rad/s): the speed of a joint at action 1 (velocity control), the
      controller's speed limit (pose control). Any finite speed keeps the ball in the court, and
      while a link that can reach the ball moves fast the control step takes more physics
      steps, so that no point of the arm moves more than a contact margin (ball radius plus the
      arm's thinnest radius) relative to the ball per physics step.
    - ``reset_noise_scale`` (0.05 rad): uniform noise added to the rest pose (arm straight up)
      at reset.
    - ``physics_substeps`` (5): pymunk steps per 0.02 s control step, at the least (see
      ``max_joint_speed``).

    ``reset(options=...)`` accepts ``"condition"`` (a launch condition to use instead of a random
    one) and ``"joint_angles"`` (the initial pose instead of the noisy rest pose).
    """

    metadata = {"render_modes": list(RENDER_MODES), "render_fps": 50}

    def __init__(
        self,
        n_joints: int = 4,
        link_lengths: Sequence[float] | None = None,
        bat_length: float = DEFAULT_TOOL_LENGTH,
        control: str = "velocity",
        render_mode: str | None = None,
        launch_x: Sequence[float] = LaunchRanges.x,
        launch_y: Sequence[float] = LaunchRanges.y,
        launch_vx: Sequence[float] = LaunchRanges.vx,
        launch_vy: Sequence[float] = LaunchRanges.vy,
        target_height: Sequence[float] = LaunchRanges.target_height,
        alpha: float = 0.01,
        beta: float = 1.0,
        gamma: float = 2.0,
        height_threshold: float = 0.3,
        contact_bonus: float = 0.0,
        max_joint_speed: float = 8.0,
        reset_noise_scale: float = 0.05,
        physics_substeps: int = 5,
    ) -> None:
        check_int("n_joints", n_joints)
        if link_lengths is not None and np.ndim(link_lengths) != 1:
            raise ValueError(
                f"link_lengths must be a sequence of one length per joint, got {link_lengths!r}"
            )
        if link_lengths is not None and len(link_lengths) != n_joints:
            raise ValueError(
                f"link_lengths must have one entry per joint (n_joints={n_joints}), "
                f"got {len(link_lengths)}: {list(link_lengths)}"
            )
        if control not in _CONTROLS:
            raise ValueError(f"control must be one of {_CONTROLS}, got {control!r}")
        for name, value in {
            "alpha": alpha,
            "beta": beta,
            "gamma": gamma,
            "height_threshold": height_threshold,
            "contact_bonus": contact_bonus,
            "reset_noise_scale": reset_noise_scale,
        }.items():
            check_number(name, value, low=0.0)
        check_number("max_joint_speed", max_joint_speed, low=0.0, strict=True)
        check_number("bat_length", bat_length, low=0.0, strict=True)  # named as the env takes it

        # The bat is the arm's tool.
        if link_lengths is None:
            self.arm = ArmSpec.default(int(n_joints), tool_length=bat_length)
        else:
            self.arm = ArmSpec(link_lengths=tuple(link_lengths), tool_length=bat_length)
        self.court = Court(substeps=physics_substeps)
        self.launch_ranges = LaunchRanges(
            x=launch_x, y=launch_y, vx=launch_vx, vy=launch_vy, target_height=target_height
        )
        check_launches(self.court, self.arm, self.launch_ranges.low, self.launch_ranges.high)
        self.control = control
        self.render_mode = check_render_mode(render_mode)
        self.alpha, self.beta, self.gamma = float(alpha), float(beta), float(gamma)
        self.height_threshold = float(height_threshold)
        self.contact_bonus = float(contact_bonus)
        self.max_joint_speed = float(max_joint_speed)
        self.reset_noise_scale = float(reset_noise_scale)

        n = self.arm.n_joints
        self.action_space = spaces.Box(-1.0, 1.0, shape=(n,), dtype=np.float32)
        high = np.concatenate(
            [np.ones(2 * n), np.full(n, self.max_joint_speed), np.full(9, np.inf)]
        )
        high = high.astype(np.float32)
        self.observation_space = spaces.Box(-high, high, dtype=np.float32)
        #: Box of launch conditions the env samples from (the GAN condition space).
        self.condition_space = spaces.Box(
            self.launch_ranges.low, self.launch_ranges.high, dtype=np.float64
        )
        #: ``(start, stop)`` of the condition in the observation: its last five entries.
        self.condition_slice = (3 * n + 4, 3 * n + 9)

        # The per-step arm state is kept in plain Python floats: on arrays of a few joints,
        # numpy's per-call overhead costs more than the arithmetic (see ``step``). Pose control
        # computes ArmSpec.denormalize, low + (u + 1) * half range, on these floats.
        self._limits = self.arm.limits_array
        self._low = self._limits[:, 0].tolist()
        self._high = self._limits[:, 1].tolist()
        self._half_range = self.arm.pose_half_range.tolist()
        self._max_delta = self.max_joint_speed * self.court.dt
        self._rest_pose = self.arm.pose_center  # normalized pose 0: straight up
        self._q: list[float] = self._rest_pose.tolist()
        self._qdot: list[float] = [0.0] * n
        self._n_dynamic = 3 * n + 4  # observation entries that change within an episode
        # Farthest point of each link's shapes from its joint, and the relative travel per
        # physics step under which the ball cannot pass through a link or the bat.
        arm = self.arm
        extents = [length + arm.link_radius for length in arm.link_lengths]
        extents[-1] += arm.tool_length + arm.tool_radius - arm.link_radius
        self._link_extents = extents
        self._contact_margin = self.court.contact_margin(arm)
        self._condition = self.launch_ranges.low.copy()
        # The ball's path over (at most) an episode, for the renderer.
        self._trail: deque[tuple[float, float]] = deque(maxlen=max_episode_steps("Tennis2D-v0"))
        self._touched: set[int] = set()  # collision types the ball began touching this substep
        self._renderer = None
        self._space: pymunk.Space | None = None

    # --- public state -------------------------------------------------------------------------

    @property
    def condition(self) -> np.ndarray:
        """The launch condition of the current episode, ``(x, y, vx, vy, target_height)``."""
        return self._condition.copy()

    @property
    def joint_angles(self) -> np.ndarray:
        return np.array(self._q)

    @property
    def ball_state(self) -> np.ndarray:
        """Ball ``(x, y, vx, vy)`` now."""
        (x, y), (vx, vy) = self._ball.position, self._ball.velocity
        return np.array([x, y, vx, vy])

    # --- physics world ------------------------------------------------------------------------

    def _build_space(self) -> None:
        """The pymunk world: static court, ball and the kinematic links of the arm."""
        court, arm = self.court, self.arm
        space = pymunk.Space()
        space.gravity = (0.0, -court.gravity)
        # Chipmunk's default slop (0.1) is tuned for pixels; the court is in metres.
        space.collision_slop = 1e-4
        # No positional correction: the only bodies that touch are the ball and rigid, kinematic
        # or static shapes, and without it no body carries a bias velocity between episodes.
        space.collision_bias = 1.0
        # The spatial hash is rebuilt every step, so unlike the default tree it has no history.
        space.use_spatial_hash(0.7, 64)
        # The court's boundaries are not pymunk shapes: a thin segment lets a fast ball pass in
        # one physics step. ``step`` tests them as half-planes after every physics step.
        self._space = space
        links = []
        for i, length in enumerate(arm.link_lengths):
            body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
            shape = pymunk.Segment(body, (0.0, 0.0), (length, 0.0), arm.link_radius)
            shape.collision_type = _LINK
            shape.elasticity = court.bat_elasticity
            shapes = [shape]
            if i == arm.n_joints - 1:
                bat = pymunk.Segment(
                    body, (length, 0.0), (length + arm.tool_length, 0.0), arm.tool_radius
                )
                bat.collision_type = _BAT
                bat.elasticity = court.bat_elasticity
                shapes.append(bat)
            links.append((body, shapes))

        space.on_collision(_BALL, None, begin=self._on_contact)
        space.add(*(obj for body, shapes in links for obj in (body, *shapes)))
        self._links = [body for body, _ in links]

        r, mass = court.ball_radius, 0.057  # kg: a tennis ball (the kinematic arm ignores it)
        self._ball = pymunk.Body(mass, pymunk.moment_for_circle(mass, 0.0, r))
        ball_shape = pymunk.Circle(self._ball, r)
        ball_shape.elasticity, ball_shape.friction = court.ball_elasticity, 0.0
        ball_shape.collision_type = _BALL
        space.add(self._ball, ball_shape)

    def _reset_world(self) -> None:
        """Bring the pymunk world back to the state of a new one, without rebuilding it.

        Building a world per episode costs more than most of its steps. Reuse is exact because
        nothing is ever removed or re-added (shape ids, and with them the order contacts are
        solved in, stay fixed), the spatial hash keeps no history, the collision bias is off (so
        no body keeps a bias velocity), and the parked ball lets chipmunk drop the cached
        contacts of the last episode before the new one starts.
        """
        if self._space is None:
            self._build_space()
        else:
            ball = self._ball
            ball.position, ball.velocity = (-1e3, -1e3), (0.0, 0.0)
            ball.angle, ball.angular_velocity = 0.0, 0.0  # contacts leave ulp-sized spins
            for _ in range(self._space.collision_persistence + 1):
                self._space.step(self.court.substep_dt)
        self._place_arm()

    def _on_contact(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: Any) -> None:
        ball, other = arbiter.shapes
        self._touched.add(other.collision_type)

    # --- gymnasium API ------------------------------------------------------------------------

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        options = dict(options or {})
        condition = options.pop("condition", None)
        joint_angles = options.pop("joint_angles", None)
        if options:
            raise ValueError(
                f"unknown reset options {sorted(options)}; allowed: 'condition', 'joint_angles'"
            )
        if condition is None:
            self._condition = self.launch_ranges.sample(self.np_random)
        else:
            self._condition = self._check_condition(condition)
        if joint_angles is None:
            noise = self.np_random.uniform(-1.0, 1.0, self.arm.n_joints) * self.reset_noise_scale
            self._q = self.arm.clip(self._rest_pose + noise).tolist()
        else:
            self._q = self._check_pose(joint_angles).tolist()
        self._qdot = [0.0] * self.arm.n_joints

        self._reset_world()
        x, y, vx, vy = self._condition[:4].tolist()
        self._ball.position, self._ball.velocity = (x, y), (vx, vy)
        self._obs_buffer = np.empty(self.observation_space.shape, dtype=np.float32)
        self._obs_buffer[-N_CONDITION:] = self._condition
        self._ball_obs = [x, y, vx, vy]  # the ball starts at its launch condition

        self._step_count = 0
        self._arm_touched = False
        self._touched.clear()
        # The ISV part of info: an event's entries appear once it happened (no NaN placeholders).
        self._isv = {
            "condition": self._condition.copy(),
            "bat_contact": False,
            "contact_step": -1,
            "intercepted": False,
            "is_success": False,
            "terminated_by": "",
        }
        self._trail.clear()
        self._trail.append((x, y))

        if self.render_mode == "human":
            self.render()
        return self._get_obs(), self._get_info(0.0, 0.0, 0.0)

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self._space is None:
            raise gym.error.ResetNeeded("Cannot call Tennis2DEnv.step() before calling reset()")
        a = check_action(action, self.action_space.shape, clip=True)
        q0, dt, m = self._q, self.court.dt, self._max_delta
        if self.control == "velocity":
            q1 = [
                min(hi, max(lo, q + u * m))
                for q, u, lo, hi in zip(q0, a, self._low, self._high, strict=True)
            ]
        else:  # towards the target pose (ArmSpec.denormalize), at most max_joint_speed
            q1 = [
                q + min(m, max(-m, lo + (u + 1.0) * half - q))
                for q, u, lo, half in zip(q0, a, self._low, self._half_range, strict=True)
            ]
        qdot = [(end - start) / dt for start, end in zip(q0, q1, strict=True)]
        n_steps = self._set_arm_motion(q1)
        terminated = wall_hit = False
        was_intercepted = self._isv["intercepted"]
        h, space, ball = dt / n_steps, self._space._space, self._ball._body
        low, high = self.court.ball_radius, self.court.width - self.court.ball_radius
        x, y = self._ball_obs[0], self._ball_obs[1]
        for j in range(n_steps):
            _space_step(space, h)
            if self._touched:
                t = (j + 1) * h
                self._record_arm_contacts(
                    [start + v * t for start, v in zip(q0, qdot, strict=True)]
                )
                self._touched.clear()
            x0, y0 = x, y
            position = _body_position(ball)
            x, y = position.x, position.y
            if x < low or y < low or x > high:
                wall_hit = self._end_flight(x0, y0, x, y)
                terminated = True
                break
        self._q, self._qdot = q1, qdot
        self._step_count += 1

        (x, y), (vx, vy) = self._ball.position, self._ball.velocity
        reward_height = self.alpha if y > self.height_threshold else 0.0
        reward_contact = self.contact_bonus if self._isv["intercepted"] > was_intercepted else 0.0
        reward_wall = 0.0
        if wall_hit:
            offset = abs(self._isv["wall_impact_height"] - self._condition[4])
            reward_wall = self.beta + self.gamma * math.exp(-offset)
        self._trail.append((x, y))
        self._ball_obs = [x, y, vx, vy]

        if self.render_mode == "human":
            self.render()
        info = self._get_info(reward_height, reward_contact, reward_wall)
        reward = reward_height + reward_contact + reward_wall
        return self._get_obs(), reward, terminated, False, info

    def _record_arm_contacts(self, q: list[float]) -> None:
        """Record the ISV events of the arm contacts of one physics step (the arm in pose ``q``)."""
        touched, isv = self._touched, self._isv
        bat = _BAT in touched
        if not self._arm_touched and (bat or _LINK in touched):
            self._arm_touched = True
            isv["intercepted"] = bat
        if bat and not isv["bat_contact"]:
            q = np.array(q)
            isv["bat_contact"] = True
            isv["contact_step"] = self._step_count
            isv["contact_joint_angles"] = q
            isv["bat_position"] = self.arm.tool_position(q)
            isv["rebound_velocity"] = np.array(self._ball.velocity)

    def _end_flight(self, x0: float, y0: float, x1: float, y1: float) -> bool:
        """End the flight at the first court boundary the ball centre crossed on its way from
        ``(x0, y0)`` to ``(x1, y1)`` in the last physics step; return whether it was a wall hit
        of a batted ball.

        The ball moves in a straight line within a physics step, so the crossing is found
        exactly, at any speed; the ball is put where it struck (its centre one radius from the
        boundary), with the velocity it struck with.
        """
        r, width = self.court.ball_radius, self.court.width
        crossings = []  # (fraction of the step, boundary)
        if y1 < r:
            crossings.append(((y0 - r) / (y0 - y1), "floor"))
        if x1 < r:
            crossings.append(((x0 - r) / (x0 - x1), "wall"))
        if x1 > width - r:
            crossings.append(((width - r - x0) / (x1 - x0), "out"))
        t, boundary = min(crossings)
        x, y = x0 + t * (x1 - x0), y0 + t * (y1 - y0)
        _set_position(self._ball, (x, y))
        isv = self._isv
        isv["terminated_by"] = boundary
        wall_hit = boundary == "wall" and isv["bat_contact"]
        if wall_hit:
            isv["wall_impact_height"] = y
            isv["is_success"] = isv["intercepted"]
        return wall_hit

    def _link_frames(self, q: list[float]) -> list[tuple[float, float, float]]:
        """``(x, y, absolute angle)`` of the start of every link for pose ``q``: the forward
        kinematics of :meth:`ArmSpec.link_frames`, in the same order of operations, on floats."""
        (x, y), angle, frames = self.arm.base, 0.0, []
        for qi, length in zip(q, self.arm.link_lengths, strict=True):
            angle += qi
            frames.append((x, y, angle))
            x += length * math.cos(angle)
            y += length * math.sin(angle)
        return frames

    def _set_arm_motion(self, q1: list[float]) -> int:
        """Move every link along the chord from its FK pose for the current pose to its FK pose
        for ``q1`` over one control step (pymunk integrates the motion and uses the link
        velocities in the collision response); return the number of physics steps it needs.

        That is ``court.substeps``, or more while a link that can reach the ball in this step
        moves fast relative to it: no point of such a link moves more than a contact margin
        (:meth:`Court.max_ball_speed` times the physics step) relative to the ball per physics
        step, so the ball cannot pass through it. A held arm with a ball the launch rule allows
        keeps ``court.substeps``, the physics step of the batched interception check.
        """
        frames0, self._frames = self._frames, self._link_frames(q1)
        dt = self.court.dt
        inv_dt = 1.0 / dt
        bx, by, bvx, bvy = self._ball_obs
        ball_travel = math.hypot(bvx, bvy) * dt
        reach = self.court.ball_radius + ball_travel
        travel = 0.0  # the largest relative travel of a link that can reach the ball
        # The property setters called directly skip pymunk's slow __setattr__ hook.
        for body, (x0, y0, a0), (x1, y1, a1), extent in zip(
            self._links, frames0, self._frames, self._link_extents, strict=True
        ):
            dx, dy, da = x1 - x0, y1 - y0, a1 - a0
            _set_velocity(body, (dx * inv_dt, dy * inv_dt))
            _set_angular_velocity(body, da * inv_dt)
            link_travel = math.hypot(dx, dy) + abs(da) * extent
            if math.hypot(bx - x0, by - y0) < extent + link_travel + reach:
                travel = max(travel, link_travel + ball_travel)
        return max(self.court.substeps, math.ceil(travel / self._contact_margin))

    def _place_arm(self) -> None:
        """Put every link at rest at its FK pose for the current pose."""
        self._frames = self._link_frames(self._q)
        for body, (x, y, angle) in zip(self._links, self._frames, strict=True):
            _set_position(body, (x, y))
            _set_angle(body, angle)
            _set_velocity(body, (0.0, 0.0))
            _set_angular_velocity(body, 0.0)

    # --- observation, info, validation -------------------------------------------------------

    def info_placeholders(self) -> dict[str, Any]:
        """The "not yet" value of every ``info`` entry that is not in every ``info`` from
        ``reset`` on: NaN for the numbers of the first bat contact and of the wall impact, of
        the shapes and types their real values have (see "Info" in the class docstring)."""
        return {
            "bat_position": np.full(2, np.nan),
            "contact_joint_angles": np.full(self.arm.n_joints, np.nan),
            "rebound_velocity": np.full(2, np.nan),
            "wall_impact_height": math.nan,
        }

    def _get_obs(self) -> np.ndarray:
        obs = self._obs_buffer
        q = self._q
        obs[: self._n_dynamic] = [
            *map(math.cos, q),
            *map(math.sin, q),
            *self._qdot,
            *self._ball_obs,
        ]
        return obs.copy()

    def _get_info(
        self, reward_height: float, reward_contact: float, reward_wall: float
    ) -> dict[str, Any]:
        info = {k: v.copy() if isinstance(v, np.ndarray) else v for k, v in self._isv.items()}
        info["reward_height"] = reward_height
        info["reward_contact"] = reward_contact
        info["reward_wall"] = reward_wall
        return info

    def _check_condition(self, condition: Any) -> np.ndarray:
        c = np.asarray(condition, dtype=np.float64)
        if c.shape != (N_CONDITION,) or not np.all(np.isfinite(c)):
            raise ValueError(
                f"options['condition'] must be {N_CONDITION} finite numbers "
                f"{CONDITION_NAMES}, got {condition!r}"
            )
        names = tuple(f"options['condition'][{i}] ({n})" for i, n in enumerate(CONDITION_NAMES))
        check_launches(self.court, self.arm, c, c, names)
        return c

    def _check_pose(self, joint_angles: Any) -> np.ndarray:
        q = np.asarray(joint_angles, dtype=np.float64)
        lim = self._limits
        if q.shape != (self.arm.n_joints,) or not np.all(np.isfinite(q)):
            raise ValueError(
                f"options['joint_angles'] must be {self.arm.n_joints} finite angles, "
                f"got {joint_angles!r}"
            )
        if np.any(q < lim[:, 0]) or np.any(q > lim[:, 1]):
            raise ValueError(
                f"options['joint_angles'] must lie within the joint limits {lim.tolist()}, "
                f"got {q.tolist()}"
            )
        return q

    # --- rendering ----------------------------------------------------------------------------

    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            warn_no_render_mode()
            return None
        if self._space is None:
            raise gym.error.ResetNeeded("Cannot call Tennis2DEnv.render() before calling reset()")
        if self._renderer is None:
            from coachgan_envs.tennis.render import CourtRenderer

            self._renderer = CourtRenderer(self.court, self.arm, self.render_mode, self.metadata)
        return self._renderer.draw(
            q=np.array(self._q),
            ball=tuple(self._ball.position),
            trail=list(self._trail),
            target_height=float(self._condition[4]),
            bat_position=self._isv.get("bat_position"),
        )

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
