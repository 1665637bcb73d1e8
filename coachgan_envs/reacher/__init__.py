"""MuJoCo reachers: the planar N-link reacher (``PlanarReacher-v0``), its goal-conditioned
variant (``PlanarReacherGoal-v0``) and the Unity-style double-jointed arm (``UnityReacher-v0``).

``render_mode="rgb_array"`` works with no display: the envs then choose MuJoCo's OSMesa backend
unless ``MUJOCO_GL`` is set (see :func:`coachgan_envs.reacher.common.make_renderer`).
"""
