"""UnityReacher: the Unity ML-Agents "Reacher" benchmark (a double-jointed 3D arm follows a goal
sphere that circles it) rebuilt in MuJoCo, with Unity's way of scoring it.

Unity facts this follows (ML-Agents ``Examples/Reacher``: ``ReacherAgent.cs``, ``ReacherGoal.cs``
and ``Prefabs/Agent.prefab``; the ML-Agents "Learning-Environment-Examples" page; the Udacity
DRLND "Continuous Control" project):

- The arm hangs from a fixed sphere (radius 0.5): an upper arm and a forearm, each a capsule of
  radius 0.5 and length 6 with mass 1. The shoulder pivot is at the base's centre and the upper
  arm's centre 4 below it, the elbow 7 below it and the forearm's centre 10 below it; the hand,
  a sphere of radius 1, sits at the forearm's end, 13 below the pivot. Each joint is a Unity
  ``ConfigurableJoint`` free about two axes (x and z, y-up) and locked about the link's own long
  axis. At reset the arm hangs straight down at rest.
- ``OnActionReceived``: 4 actions, clamped to ``[-1, 1]`` and scaled by 150, are torques about
  the two axes of each joint. It runs on every 0.02 s physics step and a decision is taken every
  4 steps (``DecisionPeriod: 4``, ``TakeActionsBetweenDecisions``), so one decision (one env
  step here) is 0.08 s, and ``MaxStep: 4000`` physics steps are the 1000-step episode.
- The goal circles the vertical axis through the base at radius 8, at the pivot's height plus
  ``deviation * cos(deviation_freq * angle)`` (both 0 by default), starting at a random angle.
  Its speed is ``Random.Range(-1, 1) * goal_speed`` (default ``goal_speed`` 1) degrees per
  physics step: up to 50 deg/s = 0.873 rad/s, either way round.
- The goal sphere has scale ``goal_size`` 5 on Unity's unit-diameter sphere: radius 2.5. It is
  a trigger: the agent is rewarded while the hand's collider overlaps it, i.e. while the hand's
  centre is closer than 2.5 + 1 to the goal's centre.
- Score: the undiscounted sum of an arm's rewards over its episode; with 20 arms, the mean over
  the arms of each episode; solved when the mean of that over 100 consecutive episodes is at
  least 30 (:data:`SOLVED_SCORE`, :data:`SOLVED_WINDOW`, :class:`UnityScoreTracker`).

What is MuJoCo's own, and why (numerics):

- Each joint is two hinges, ``*_x`` then ``*_y`` about the once-rotated y axis (Cardan angles).
  They have a gimbal pole that Unity's swing-twist joint has not: when a link lies along its
  joint's first axis (the upper arm horizontal along x, or the forearm along the upper arm's x
  axis), ``*_x`` only spins the link about its own long axis, whose inertia is tiny (0.24 for
  the whole arm, 0.12 for the forearm, against 122 and 12 for a swing at rest), and a link
  swinging past the pole must spin fast about that axis.
- There the Coriolis and gyroscopic forces are large and change fast with the joint speeds.
  MuJoCo's ``implicitfast`` integrator takes them explicitly, and at the 0.02 s step that was
  unstable under the persistent, saturated torques of a learning policy (about 1 env step in
  10,000 in 20-arm DDPG training, 2 episodes in 3 under held bang-bang torques: MuJoCo's
  "Nan, Inf or huge value in QACC", then its reset of the arm mid-episode). Halving the step
  only moves the edge (unstable again with ``joint_damping`` 17 instead of 20).
- So the step is Unity's 0.02 s with the ``implicit`` integrator, which also integrates the
  speed dependence of the Coriolis forces implicitly, and every hinge has an ``armature`` of 1
  (:data:`JOINT_ARMATURE`, a rotor inertia: 0.8 % of the shoulder's and 8 % of the elbow's
  swing inertia at rest, 4 to 8 times the spin inertia at the pole). Without it ``implicit``
  turns near-singular at the pole and throws a joint's speed to hundreds or thousands of rad/s
  for a step (with no warning); with it the speeds stay physical (at most about 20 rad/s under
  held saturated torques). The armature moves an env step about as far from the model without
  it as the 0.02 s step errs anyway (median 0.014 rad and 0.3 rad/s from a fine-step
  reference, against 0.012 rad and 0.25 rad/s). The cost is about a fifth of the step rate
  (``implicit`` does more work per physics step than ``implicitfast``).
- Less damping (a faster arm) or less armature brings the instability back, so the env refuses
  ``joint_damping`` below 15 and ``joint_armature`` below 1 (:data:`MIN_JOINT_DAMPING`,
  :data:`MIN_JOINT_ARMATURE`). Measured over 100 episodes of 1000 steps of held saturated
  torques (the regression test's) at gravity 4, 9.81 and 20: within those bounds no episode had
  a BADQACC reset or a joint speed above 100 rad/s (the fastest 33 rad/s); at damping 10 (with
  armature 1) 14 episodes of 100 threw a joint above 100 rad/s (up to 2900), at 12 one; at
  armature 0.5 (with damping 15) 2; with both 0, 23 episodes had BADQACC resets. Some pairs
  outside the bounds held (damping 20 with armature 0.25), but no bound on one holds whatever
  the other; more of either only slows the arm.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from typing import Any, NamedTuple

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces

from coachgan_envs.checks import check_int, check_number, check_range
from coachgan_envs.env_checks import (
    RENDER_MODES,
    check_action,
    check_render_mode,
    warn_no_render_mode,
)
from coachgan_envs.reacher.common import MujocoRendering

#: Mean score over 100 consecutive episodes (and over the arms) that counts as solved.
SOLVED_SCORE = 30.0
#: Number of consecutive episodes the solved score is averaged over.
SOLVED_WINDOW = 100
#: Torque per unit of action about each joint axis (Unity: ``Mathf.Clamp(a, -1, 1) * 150f``).
TORQUE_SCALE = 150.0
#: Unity's fixed physics step and the decision period: an env step is 4 x 0.02 s = 0.08 s.
PHYSICS_TIMESTEP = 0.02
FRAME_SKIP = 4
#: Unity's goal: orbit radius 8, sphere radius 2.5 (scale 5), at the shoulder's height.
GOAL_ORBIT_RADIUS = 8.0
GOAL_RADIUS = 2.5
#: Radius of the hand sphere (Unity: scale 2 on a unit-diameter sphere).
HAND_RADIUS = 1.0
#: Rotor inertia added to every hinge: keeps the ``implicit`` integrator stable near the hinges'
#: gimbal pole (see the module docstring, "numerics").
JOINT_ARMATURE = 1.0
#: Smallest ``joint_damping`` and ``joint_armature`` accepted: below them the simulation was
#: measured unstable (module docstring, "numerics").
MIN_JOINT_DAMPING = 15.0
MIN_JOINT_ARMATURE = 1.0
#: Unity's fastest goal: 1 degree per 0.02 s physics step, in rad/s (about 0.873).
MAX_GOAL_SPEED = math.radians(1.0) / PHYSICS_TIMESTEP
#: Distances from the shoulder pivot down to the link centres, the elbow and the hand.
UPPER_ARM_CENTER, ELBOW, FOREARM_CENTER, HAND = 4.0, 7.0, 10.0, 13.0
#: Reward for a step that ends with the hand touching the goal (the Unity docs and Udacity).
REWARD_IN_GOAL = 0.1

#: Slices of the 33-value observation (see :class:`UnityReacherEnv`).
OBS_UPPER_ARM = slice(0, 13)
OBS_FOREARM = slice(13, 26)
OBS_GOAL = slice(26, 29)
OBS_HAND = slice(29, 32)
OBS_GOAL_SPEED = 32
#: Slices inside a link's 13 values.
LINK_POSITION, LINK_QUATERNION = slice(0, 3), slice(3, 7)
LINK_ANGULAR_VELOCITY, LINK_VELOCITY = slice(7, 10), slice(10, 13)
OBS_SIZE = 33

JOINT_NAMES = ("shoulder_x", "shoulder_y", "elbow_x", "elbow_y")
#: The hand's position in the sensor data (after the two links' 26 values).
_SD_HAND = slice(26, 29)

_XML = """
<mujoco model="unity_reacher">
  <compiler angle="radian" autolimits="true"/>
  <!-- Unity's 0.02 s physics step. The arm does not collide with itself or the goal (the goal is
       a trigger, the hand-goal test is done in Python), so contacts are off. "implicit" (not
       "implicitfast") and the joints' armature keep the step stable at the hinges' gimbal pole
       (module docstring, "numerics"). -->
  <option timestep="{timestep}" gravity="0 0 {gravity}" integrator="implicit">
    <flag contact="disable"/>
  </option>
  <visual>
    <global offwidth="{width}" offheight="{height}"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.5 0.5 0.5"/>
  </visual>
  <default>
    <joint type="hinge" damping="{damping}" armature="{armature}"/>
    <motor gear="{gear}" ctrlrange="-1 1"/>
    <geom contype="0" conaffinity="0"/>
  </default>
  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.25 0.27 0.3" rgb2="0.18 0.2 0.22"
             width="256" height="256"/>
    <material name="grid" texture="grid" texrepeat="6 6"/>
  </asset>
  <worldbody>
    <light pos="0 -10 30" dir="0 0.3 -1" directional="true" diffuse="0.6 0.6 0.6"/>
    <geom name="floor" type="plane" pos="0 0 -15" size="16 16 0.1" material="grid"/>
    <geom name="base" type="sphere" size="0.5" rgba="0.6 0.6 0.6 1"/>
    <!-- Body frames sit at the link centres (Unity's transforms), the joints at the pivots. -->
    <body name="upper_arm" pos="0 0 -4">
      <joint name="shoulder_x" axis="1 0 0" pos="0 0 4"/>
      <joint name="shoulder_y" axis="0 1 0" pos="0 0 4"/>
      <geom name="upper_arm" type="capsule" fromto="0 0 2.5 0 0 -2.5" size="0.5" mass="1"
            rgba="0.85 0.55 0.2 1"/>
      <body name="forearm" pos="0 0 -6">
        <joint name="elbow_x" axis="1 0 0" pos="0 0 3"/>
        <joint name="elbow_y" axis="0 1 0" pos="0 0 3"/>
        <geom name="forearm" type="capsule" fromto="0 0 2.5 0 0 -2.5" size="0.5" mass="1"
              rgba="0.85 0.55 0.2 1"/>
        <geom name="hand" type="sphere" pos="0 0 -3" size="{hand_size}" mass="0"
              rgba="0.2 0.3 0.9 1"/>
        <site name="hand" pos="0 0 -3"/>
      </body>
    </body>
    <body name="goal" mocap="true" pos="0 {orbit} 0">
      <geom name="goal" type="sphere" size="{goal_radius}" mass="0" rgba="0.1 0.8 0.2 0.55"/>
    </body>
  </worldbody>
  <actuator>
    <motor name="shoulder_x" joint="shoulder_x"/>
    <motor name="shoulder_y" joint="shoulder_y"/>
    <motor name="elbow_x" joint="elbow_x"/>
    <motor name="elbow_y" joint="elbow_y"/>
  </actuator>
  <!-- The observation in one read: per link its centre, orientation, angular and linear
       velocity (world frame), then the hand's position. -->
  <sensor>
    <framepos objtype="xbody" objname="upper_arm"/>
    <framequat objtype="xbody" objname="upper_arm"/>
    <frameangvel objtype="xbody" objname="upper_arm"/>
    <framelinvel objtype="xbody" objname="upper_arm"/>
    <framepos objtype="xbody" objname="forearm"/>
    <framequat objtype="xbody" objname="forearm"/>
    <frameangvel objtype="xbody" objname="forearm"/>
    <framelinvel objtype="xbody" objname="forearm"/>
    <framepos objtype="site" objname="hand"/>
  </sensor>
</mujoco>
"""

#: Where the free camera looks: the middle of the hanging arm.
_LOOKAT = np.array([0.0, 0.0, -4.0])
_GOAL_RGBA = np.array([0.1, 0.8, 0.2, 0.55], dtype=np.float32)
#: Brighter and opaque while the hand is in the goal, like Unity's ``GoalOn`` sphere.
_GOAL_ON_RGBA = np.array([0.3, 1.0, 0.4, 0.85], dtype=np.float32)
_RESET_OPTIONS = ("goal_angle", "goal_speed", "goal_orbit_radius", "goal_height", "qpos", "qvel")


class UnityReacherEnv(MujocoRendering, gym.Env):
    """A double-jointed arm must keep its hand in a goal sphere that circles it (Unity Reacher).

    The Unity ML-Agents Reacher (see the module docstring for the Unity facts it follows) in
    MuJoCo, in Unity's units and dimensions. MuJoCo's frame is kept: **z is up** (Unity's y), so
    Unity's horizontal axes x, z are x, y here; positions are relative to the shoulder pivot,
    which is the world origin. An upper arm hangs from a fixed base and a forearm from the upper
    arm, each joint two hinges about horizontal axes (a universal joint: no twist about the
    link); the hand is the forearm's end. A goal sphere circles the vertical axis through the
    pivot at a speed drawn per episode; the hand must stay inside it.

    ## Action space

    ``Box(-1, 1, (4,), float32)``: torques ``150 * a`` (:data:`TORQUE_SCALE`) on the joints
    ``shoulder_x``, ``shoulder_y`` (upper arm about the base's x, then y axis), ``elbow_x``,
    ``elbow_y`` (forearm about the upper arm's x, then y axis). Values outside ``[-1, 1]`` are
    clipped (as Unity's ``Mathf.Clamp``); NaN, infinite or wrongly shaped actions raise
    ``ValueError``. Unity pushes each link with a world-frame torque; here the torques act in
    the joints (MuJoCo motors), the usual robot-arm model, and every joint has a viscous damping
    (``joint_damping``) that stands in for Unity's default 7 rad/s cap on a body's spin, and a
    small rotor inertia (``joint_armature``) that keeps the integration stable where the two
    hinges of a joint line up (the module docstring says why).

    ## Observation space

    ``Box(-inf, inf, (33,), float32)``, Unity's order (``ReacherAgent.CollectObservations``):

    ==========  ===========================================================  ========
    index       observation                                                  unit
    ==========  ===========================================================  ========
    ``0:3``     upper arm: position of its centre                            length
    ``3:7``     upper arm: orientation quaternion ``(w, x, y, z)``           -
    ``7:10``    upper arm: angular velocity (world frame)                    rad/s
    ``10:13``   upper arm: velocity of its centre                            length/s
    ``13:26``   forearm: the same 13 values                                  -
    ``26:29``   goal centre position                                         length
    ``29:32``   hand position (the forearm's end)                            length
    ``32``      goal speed, signed angular speed about the vertical axis     rad/s
    ==========  ===========================================================  ========

    Positions are relative to the shoulder pivot, vectors in the world frame (z up); the
    quaternion is MuJoCo's ``(w, x, y, z)`` (Unity writes ``(x, y, z, w)``) and is
    ``(1, 0, 0, 0)`` for the arm hanging straight down. The slices are module constants
    (:data:`OBS_UPPER_ARM`, :data:`OBS_GOAL`, ...). Unity's goal speed is in degrees per physics
    step; here it is in rad/s.

    ## Rewards

    ``reward_in_goal`` (0.1) for every step that ends with the hand touching the goal: the
    distance between the hand's centre and the goal's centre below ``goal_radius + hand_radius``
    (Unity's trigger test between the hand's and the goal's spheres), else 0.
    ``info["in_goal"]`` and ``info["distance"]`` say how the step ended. A 1000-step episode
    scores at most 100 with the defaults; "solved" is a 100-episode mean of 30
    (:data:`SOLVED_SCORE`). Unity checks the overlap on every physics step; here it is checked
    once, at the end of the env step. (The current ML-Agents ``ReacherGoal.cs`` pays 0.01 per
    0.02 s physics step, up to 0.04 per decision, so a perfect episode there scores 40;
    ``reward_in_goal=0.04`` gives that scale.)

    ## Episode end

    Never terminates; the registered ``UnityReacher-v0`` truncates after 1000 steps (80 s),
    Unity's episode. The goal moves first in a step (``angle += goal_speed * dt``), then the
    torques act for ``frame_skip`` physics steps, then the reward is checked, as in Unity.

    ## Starting state

    The arm hangs straight down at rest (Unity's reset), plus uniform noise of
    ``reset_noise_scale`` on the joint angles and speeds (0 by default). The goal starts at a
    uniform angle in ``[0, 2 pi)``, with a speed, orbit radius and height drawn uniformly from
    their ranges; it sits at ``(r cos a, r sin a, h + goal_deviation * cos(goal_deviation_freq
    * a))``.

    ## Arguments

    - ``goal_speed_range`` (``(-0.873, 0.873)`` rad/s, :data:`MAX_GOAL_SPEED`): Unity's
      ``Random.Range(-1, 1) * goal_speed`` with ``goal_speed`` 1 (1 degree per 0.02 s). The
      Unity docs recommend ``goal_speed`` 0.2 to 4, i.e. up to ``4 * MAX_GOAL_SPEED``.
    - ``goal_orbit_radius_range`` (``(8, 8)``): radius of the goal's circle (Unity: fixed 8). The
      hand reaches from 1 to 13 from the pivot.
    - ``goal_height_range`` (``(0, 0)``): height of the circle above the pivot (Unity: 0).
    - ``goal_deviation`` (0), ``goal_deviation_freq`` (0): Unity's ``deviation`` and
      ``deviation_freq``, a vertical ``cos`` wobble of the goal along its circle.
    - ``goal_radius`` (2.5, :data:`GOAL_RADIUS`): radius of the goal sphere (Unity's
      ``goal_size`` 5 is its diameter; the docs recommend sizes 1 to 10).
    - ``hand_radius`` (1.0): radius of the hand sphere; 0 rewards only a hand centre inside
      the goal sphere.
    - ``reward_in_goal`` (0.1): reward of a step that ends with the hand in the goal.
    - ``gravity`` (9.81): Unity's ``gravity`` parameter (docs: 4 to 20).
    - ``joint_damping`` (20.0): viscous damping of every joint (torque per rad/s), at least
      15 (:data:`MIN_JOINT_DAMPING`); a joint driven at full torque settles near 150 / 20 =
      7.5 rad/s, about Unity's spin cap. Less lets the faster arm make the simulation unstable
      (see the module docstring), so it raises ``ValueError``.
    - ``joint_armature`` (1.0, :data:`JOINT_ARMATURE`): rotor inertia added to every hinge, at
      least 1 (:data:`MIN_JOINT_ARMATURE`); less lets the joint speeds spike at the hinges'
      gimbal pole (see the module docstring), so it raises ``ValueError``.
    - ``frame_skip`` (4): 0.02 s physics steps per env step (Unity's decision period).
    - ``reset_noise_scale`` (0.0): uniform noise on the initial joint angles (rad) and speeds.
    - ``render_mode`` (``None``): ``None``, ``"rgb_array"`` (``height x width x 3`` uint8,
      offscreen, no display needed) or ``"human"`` (a MuJoCo viewer window). ``close()`` frees
      the renderer; an env nobody closes frees it when garbage collected or at interpreter exit.
    - ``width``, ``height`` (480): size of the rendered image.

    ``reset(options=...)`` accepts ``"goal_angle"`` (rad), ``"goal_speed"`` (rad/s),
    ``"goal_orbit_radius"``, ``"goal_height"`` to fix those instead of drawing them, and
    ``"qpos"`` / ``"qvel"`` (4 joint angles / speeds, order :data:`JOINT_NAMES`) for the arm
    (exactly: the noise only perturbs a part not given).
    :meth:`set_arm_state` places the arm at any time. Properties ``hand_position``,
    ``goal_position``, ``goal_angle``, ``goal_speed``, ``qpos`` and ``qvel`` read the state.
    """

    metadata = {"render_modes": list(RENDER_MODES), "render_fps": 12.5}

    def __init__(
        self,
        goal_speed_range: Sequence[float] = (-MAX_GOAL_SPEED, MAX_GOAL_SPEED),
        goal_orbit_radius_range: Sequence[float] = (GOAL_ORBIT_RADIUS, GOAL_ORBIT_RADIUS),
        goal_height_range: Sequence[float] = (0.0, 0.0),
        goal_deviation: float = 0.0,
        goal_deviation_freq: float = 0.0,
        goal_radius: float = GOAL_RADIUS,
        hand_radius: float = HAND_RADIUS,
        reward_in_goal: float = REWARD_IN_GOAL,
        gravity: float = 9.81,
        joint_damping: float = 20.0,
        joint_armature: float = JOINT_ARMATURE,
        frame_skip: int = FRAME_SKIP,
        reset_noise_scale: float = 0.0,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 480,
    ) -> None:
        self.goal_speed_range = check_range("goal_speed_range", goal_speed_range)
        self.goal_orbit_radius_range = check_range(
            "goal_orbit_radius_range", goal_orbit_radius_range, low=0.0
        )
        self.goal_height_range = check_range("goal_height_range", goal_height_range)
        self.goal_deviation = check_number("goal_deviation", goal_deviation)
        self.goal_deviation_freq = check_number("goal_deviation_freq", goal_deviation_freq)
        self.goal_radius = check_number("goal_radius", goal_radius, low=0.0, strict=True)
        self.hand_radius = check_number("hand_radius", hand_radius, low=0.0)
        self.reward_in_goal = check_number("reward_in_goal", reward_in_goal)
        self.gravity = check_number("gravity", gravity, low=0.0)
        self.joint_damping = check_number("joint_damping", joint_damping, low=MIN_JOINT_DAMPING)
        self.joint_armature = check_number("joint_armature", joint_armature, low=MIN_JOINT_ARMATURE)
        self.frame_skip = check_int("frame_skip", frame_skip)
        self.reset_noise_scale = check_number("reset_noise_scale", reset_noise_scale, low=0.0)
        self.render_mode = check_render_mode(render_mode)
        self.width = check_int("width", width)
        self.height = check_int("height", height)

        xml = _XML.format(
            timestep=PHYSICS_TIMESTEP,
            gravity=-self.gravity,
            width=self.width,
            height=self.height,
            damping=self.joint_damping,
            armature=self.joint_armature,
            gear=TORQUE_SCALE,
            # A hand of radius 0 still gets a small ball to be seen.
            hand_size=max(self.hand_radius, 0.3),
            orbit=GOAL_ORBIT_RADIUS,
            goal_radius=self.goal_radius,
        )
        self.model = mujoco.MjModel.from_xml_string(xml)
        self.data = mujoco.MjData(self.model)
        self.dt = PHYSICS_TIMESTEP * self.frame_skip
        # Per instance, so that a frame_skip other than 4 plays videos at the right speed.
        self.metadata = {**type(self).metadata, "render_fps": 1.0 / self.dt}
        self._goal_geom = self.model.geom("goal").id
        self._touch_distance = self.goal_radius + self.hand_radius

        self.action_space = spaces.Box(-1.0, 1.0, (4,), dtype=np.float32)
        self.observation_space = spaces.Box(-np.inf, np.inf, (OBS_SIZE,), dtype=np.float32)

        self._goal_angle = 0.0
        self._goal_speed = 0.0
        self._goal_orbit = GOAL_ORBIT_RADIUS
        self._goal_height = 0.0
        self._goal = [0.0, GOAL_ORBIT_RADIUS, 0.0]
        self._distance = math.inf
        self._in_goal = False

    # --- state --------------------------------------------------------------------------------

    @property
    def hand_position(self) -> np.ndarray:
        """``(3,)`` position of the hand (the forearm's end) relative to the shoulder pivot."""
        return self.data.sensordata[_SD_HAND].copy()

    @property
    def goal_position(self) -> np.ndarray:
        """``(3,)`` position of the goal's centre relative to the shoulder pivot."""
        return np.array(self._goal)

    @property
    def goal_angle(self) -> float:
        """Angle of the goal on its circle (rad, from +x towards +y), not wrapped."""
        return self._goal_angle

    @property
    def goal_speed(self) -> float:
        """Signed angular speed of the goal about the vertical axis this episode (rad/s)."""
        return self._goal_speed

    @property
    def qpos(self) -> np.ndarray:
        """``(4,)`` joint angles (rad) in the order of :data:`JOINT_NAMES`."""
        return self.data.qpos.copy()

    @property
    def qvel(self) -> np.ndarray:
        """``(4,)`` joint speeds (rad/s) in the order of :data:`JOINT_NAMES`."""
        return self.data.qvel.copy()

    def set_arm_state(self, qpos: Any, qvel: Any = None) -> np.ndarray:
        """Place the arm at joint angles ``qpos`` with joint speeds ``qvel`` (zero if ``None``),
        both ``(4,)`` in the order of :data:`JOINT_NAMES`; the goal stays. Returns the new
        observation. For tests and scripted start states."""
        self._set_arm(self._check_joints("qpos", qpos), self._check_joints("qvel", qvel))
        self._update_touch()
        return self._get_obs()

    # --- gymnasium API ------------------------------------------------------------------------

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        options = dict(options or {})
        unknown = sorted(set(options) - set(_RESET_OPTIONS))
        if unknown:
            raise ValueError(f"unknown reset options {unknown}; allowed: {list(_RESET_OPTIONS)}")
        rng = self.np_random
        # Draw everything in a fixed order, whatever the options, so that a seed gives the same
        # goal whichever of its parts an option overrides.
        angle = float(rng.uniform(0.0, 2.0 * math.pi))
        speed = float(rng.uniform(*self.goal_speed_range))
        orbit = float(rng.uniform(*self.goal_orbit_radius_range))
        height = float(rng.uniform(*self.goal_height_range))
        noise = rng.uniform(-1.0, 1.0, size=(2, 4)) * self.reset_noise_scale
        self._goal_angle = self._option(options, "goal_angle", angle)
        self._goal_speed = self._option(options, "goal_speed", speed)
        self._goal_orbit = self._option(options, "goal_orbit_radius", orbit, low=0.0)
        self._goal_height = self._option(options, "goal_height", height)

        mujoco.mj_resetData(self.model, self.data)
        # The noise perturbs the rest state, not a state the options ask for.
        qpos = self._check_joints("options['qpos']", options.get("qpos"), noise[0])
        qvel = self._check_joints("options['qvel']", options.get("qvel"), noise[1])
        self._place_goal()
        self._set_arm(qpos, qvel)
        self._update_touch()
        if self.render_mode == "human":
            self.render()
        return self._get_obs(), self._get_info()

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        values = check_action(action, (4,))
        data = self.data
        # MuJoCo clamps ctrl to ctrlrange [-1, 1] itself (autolimits), as Unity's Mathf.Clamp.
        data.ctrl[:] = values
        self._goal_angle += self._goal_speed * self.dt  # the goal moves first, as in Unity
        self._place_goal()
        mujoco.mj_step(self.model, data, nstep=self.frame_skip)
        # mj_step leaves positions and sensors at the start of its last substep: bring them to
        # the state the step ends in, which the observation and the reward describe.
        mujoco.mj_forward(self.model, data)
        self._update_touch()
        reward = self.reward_in_goal if self._in_goal else 0.0
        if self.render_mode == "human":
            self.render()
        return self._get_obs(), reward, False, False, self._get_info()

    # --- internals ----------------------------------------------------------------------------

    @staticmethod
    def _option(
        options: dict[str, Any], key: str, default: float, low: float | None = None
    ) -> float:
        if key not in options:
            return default
        return check_number(f"options[{key!r}]", options[key], low=low)

    @staticmethod
    def _check_joints(name: str, values: Any, default: np.ndarray | None = None) -> np.ndarray:
        if values is None:
            return np.zeros(4) if default is None else default
        try:
            arr = np.asarray(values, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise ValueError(
                f"{name} must be 4 finite numbers {JOINT_NAMES}, got {values!r}"
            ) from exc
        if arr.shape != (4,) or not np.all(np.isfinite(arr)):
            raise ValueError(f"{name} must be 4 finite numbers {JOINT_NAMES}, got {values!r}")
        return arr

    def _set_arm(self, qpos: np.ndarray, qvel: np.ndarray) -> None:
        self.data.qpos[:] = qpos
        self.data.qvel[:] = qvel
        mujoco.mj_forward(self.model, self.data)

    def _place_goal(self) -> None:
        a = self._goal_angle
        z = self._goal_height
        if self.goal_deviation:
            z += self.goal_deviation * math.cos(self.goal_deviation_freq * a)
        r = self._goal_orbit
        self._goal = [r * math.cos(a), r * math.sin(a), z]
        self.data.mocap_pos[0] = self._goal

    def _update_touch(self) -> None:
        hx, hy, hz = self.data.sensordata[_SD_HAND].tolist()
        gx, gy, gz = self._goal
        self._distance = math.sqrt((hx - gx) ** 2 + (hy - gy) ** 2 + (hz - gz) ** 2)
        self._in_goal = self._distance < self._touch_distance

    def _get_obs(self) -> np.ndarray:
        sd = self.data.sensordata
        obs = np.empty(OBS_SIZE, dtype=np.float32)
        obs[:26] = sd[:26]
        obs[OBS_GOAL] = self._goal
        obs[OBS_HAND] = sd[_SD_HAND]
        obs[OBS_GOAL_SPEED] = self._goal_speed
        return obs

    def _get_info(self) -> dict[str, Any]:
        return {"in_goal": self._in_goal, "distance": self._distance}

    def info_placeholders(self) -> dict[str, Any]:
        """No entry: every ``info``, from ``reset`` on, holds both of its entries, ``in_goal``
        and ``distance``. Declared so that :class:`~coachgan_envs.wrappers.FixedInfoKeys`
        takes this env as it takes every env of this package."""
        return {}

    # --- rendering ----------------------------------------------------------------------------

    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            warn_no_render_mode()
            return None
        self.model.geom_rgba[self._goal_geom] = _GOAL_ON_RGBA if self._in_goal else _GOAL_RGBA
        camera = {"distance": 42.0, "elevation": -20.0, "azimuth": 90.0, "lookat": _LOOKAT}
        return self._render(camera)


# --- scoring ----------------------------------------------------------------------------------


class UnityScore(NamedTuple):
    """Unity/Udacity scoring of a run, from :func:`unity_score`."""

    episode_scores: np.ndarray  #: ``(n_episodes,)`` mean over the arms of each episode's score
    moving_average: np.ndarray  #: ``(n_episodes,)`` mean of the last ``window`` episode scores
    solved: bool  #: some full window of ``window`` episodes averages ``>= solved_score``
    solved_episode: int | None  #: 1-based episode that completes the first such window


def unity_score(
    arm_scores: Any, window: int = SOLVED_WINDOW, solved_score: float = SOLVED_SCORE
) -> UnityScore:
    """Score a run as Unity/Udacity do.

    Args:
        arm_scores: ``(n_episodes, n_arms)`` (or ``(n_episodes,)`` for one arm): each arm's
            score (undiscounted sum of its rewards) in each episode.
        window: consecutive episodes averaged (100).
        solved_score: the average that counts as solved (30).

    The score of an episode is the mean of its arm scores; the moving average at episode ``i``
    is the mean of episodes ``max(0, i - window + 1) .. i``; the run is solved from the first
    episode ``i >= window`` (1-based) whose moving average is ``>= solved_score``.
    """
    window = check_int("window", window)
    solved_score = check_number("solved_score", solved_score)
    try:
        scores = np.asarray(arm_scores, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"arm_scores must be an array of numbers, got {arm_scores!r}") from exc
    if scores.ndim == 1:
        scores = scores[:, None]
    if scores.ndim != 2 or scores.shape[1] == 0:
        raise ValueError(f"arm_scores must have shape (n_episodes, n_arms), got {scores.shape}")
    if not np.all(np.isfinite(scores)):
        raise ValueError("arm_scores must be finite (no NaN or inf)")
    episode = scores.mean(axis=1)
    csum = np.concatenate(([0.0], np.cumsum(episode)))
    idx = np.arange(1, episode.size + 1)
    start = np.maximum(0, idx - window)
    moving = (csum[idx] - csum[start]) / (idx - start)
    hits = np.flatnonzero((idx >= window) & (moving >= solved_score))
    solved_episode = int(hits[0]) + 1 if hits.size else None
    return UnityScore(episode, moving, solved_episode is not None, solved_episode)


class UnityScoreTracker:
    """Unity/Udacity scoring fed from a vectorised env's step loop.

    Call :meth:`update` after every step of an ``n_arms``-env VecEnv with its rewards and dones
    (SB3: ``dones``; Gymnasium vector envs: ``terminations | truncations``). Each arm's rewards
    add up to its episode score; once every arm has finished an episode, the k-th episodes of
    all arms form group episode k, scored by the mean over the arms (for ``UnityReacher-v0``
    all arms end together, every 1000 steps, as in Unity's 20-arm build). The zero reward of
    Gymnasium's next-step autoreset step adds nothing.

    Example::

        envs = make_vec_env("UnityReacher-v0", n_envs=20)
        tracker = UnityScoreTracker(20)
        obs = envs.reset()
        while not tracker.solved:
            obs, rewards, dones, infos = envs.step(policy(obs))
            for score in tracker.update(rewards, dones):
                print(len(tracker.episode_scores), score, tracker.moving_average)
    """

    def __init__(
        self, n_arms: int, window: int = SOLVED_WINDOW, solved_score: float = SOLVED_SCORE
    ) -> None:
        self.n_arms = check_int("n_arms", n_arms)
        self.window = check_int("window", window)
        self.solved_score = check_number("solved_score", solved_score)
        self._running = np.zeros(self.n_arms)
        self._pending: list[deque[float]] = [deque() for _ in range(self.n_arms)]
        #: ``(n_arms,)`` scores of every completed group episode.
        self.arm_scores: list[np.ndarray] = []
        #: Mean over the arms of every completed group episode.
        self.episode_scores: list[float] = []
        self._solved_episode: int | None = None

    def update(self, rewards: Any, dones: Any) -> list[float]:
        """Add one step's ``(n_arms,)`` rewards and dones; return the scores of the group
        episodes this step completed (usually none, at most a few)."""
        r = np.asarray(rewards, dtype=np.float64).reshape(-1)
        d = np.asarray(dones, dtype=bool).reshape(-1)
        if r.shape != (self.n_arms,):
            raise ValueError(f"rewards must hold {self.n_arms} values (one per arm), got {r.size}")
        if d.shape != (self.n_arms,):
            raise ValueError(f"dones must hold {self.n_arms} values (one per arm), got {d.size}")
        if not np.all(np.isfinite(r)):
            raise ValueError(f"rewards must be finite (no NaN or inf), got {r.tolist()}")
        self._running += r
        if not d.any():
            return []
        for i in np.flatnonzero(d).tolist():
            self._pending[i].append(float(self._running[i]))
            self._running[i] = 0.0
        completed = []
        while all(self._pending):
            scores = np.array([p.popleft() for p in self._pending])
            self.arm_scores.append(scores)
            self.episode_scores.append(float(scores.mean()))
            completed.append(self.episode_scores[-1])
            n = len(self.episode_scores)
            if self._solved_episode is None and n >= self.window:
                if self.moving_average >= self.solved_score:
                    self._solved_episode = n
        return completed

    @property
    def moving_average(self) -> float:
        """Mean of the last ``window`` episode scores (NaN before the first episode)."""
        if not self.episode_scores:
            return math.nan
        return float(np.mean(self.episode_scores[-self.window :]))

    def result(self) -> UnityScore:
        """The whole run scored by :func:`unity_score`."""
        scores = np.array(self.arm_scores).reshape(-1, self.n_arms)
        return unity_score(scores, self.window, self.solved_score)

    @property
    def solved(self) -> bool:
        """Some ``window`` consecutive episodes averaged at least ``solved_score``."""
        return self._solved_episode is not None

    @property
    def solved_episode(self) -> int | None:
        """1-based episode completing the first solving window, ``None`` if not solved."""
        return self._solved_episode
