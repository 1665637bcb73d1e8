"""MuJoCo reachers: the planar N-link reacher (``PlanarReacher-v0``), its goal-conditioned
variant (``PlanarReacherGoal-v0``), the Unity-style double-jointed arm (``UnityReacher-v0``) and
any 3D arm reaching FetchReach's goals in pose control (``ArmReach3D-v0``,
:class:`~coachgan_envs.reacher.reach3d.ArmReach3DEnv`).

``render_mode="rgb_array"`` works with no display: the envs then choose MuJoCo's OSMesa backend
unless ``MUJOCO_GL`` is set (see :func:`coachgan_envs.reacher.common.make_renderer`).
"""
