"""PlanarReacherGoal: the planar N-link reacher as a goal-conditioned env (for HER)."""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces, utils
from gymnasium_robotics.core import GoalEnv

from coachgan_envs.reacher.planar import PlanarReacherEnv

_REWARD_TYPES = ("sparse", "dense")


class PlanarReacherGoalEnv(PlanarReacherEnv, GoalEnv):
    """:class:`PlanarReacherEnv` with a goal-conditioned ``Dict`` observation and reward.

    The same arm, physics, actions, starting state and arguments as :class:`PlanarReacherEnv`
    (see there), for goal-conditioned RL such as Stable-Baselines3's ``HerReplayBuffer``: the
    target is the desired goal, the fingertip the achieved goal, and the reward depends on
    these two alone, so that hindsight relabelling recomputes it with :meth:`compute_reward`.

    ## Observation space

    ``Dict`` of three float64 ``Box`` es:

    - ``observation`` (``3 * n_links``): cos, sin of the joint angles, joint speeds (rad/s).
      The target is left out, so that a relabelled goal never contradicts it.
    - ``achieved_goal`` (2): fingertip ``(x, y)`` in metres (MuJoCo's body position after the
      step, as in :class:`PlanarReacherEnv`).
    - ``desired_goal`` (2): target ``(x, y)`` in metres.

    ## Rewards

    With ``d = ||achieved_goal - desired_goal||``: ``reward_type="sparse"`` (default) gives
    ``-(d > distance_threshold)`` (``-1`` or ``0``), ``"dense"`` gives
    ``-reward_dist_weight * d``. :meth:`compute_reward` computes it for one transition or a
    batch (goal arrays of shape ``B + (2,)``). The control penalty is not part of the reward
    (a goal-only reward is what HER can relabel); ``info["reward_ctrl"]`` still reports it.

    ``info`` holds what :class:`PlanarReacherEnv`'s holds (see there: ``is_success``, 1.0 when
    ``d <= distance_threshold``, else 0.0, ``distance`` ``d``, the state, ``goal_reached``,
    ``goal_step``, then ``fingertip_at_goal`` and ``goal_joint_angles``; ``reward_ctrl`` at
    every step) but ``reward_dist``.
    Never terminates; ``PlanarReacherGoal-v0`` is truncated after 50 steps.

    ``condition_space`` bounds the desired goals as in :class:`PlanarReacherEnv`;
    ``condition_slice`` is ``None``, a ``Dict`` observation having no flat index of its goal.

    ## Arguments

    Those of :class:`PlanarReacherEnv` (``distance_threshold``, 0.02 m by default, is also the
    sparse reward's radius), and:

    - ``reward_type`` (``"sparse"``): ``"sparse"`` or ``"dense"``.
    """

    def __init__(
        self,
        distance_threshold: float | None = None,
        reward_type: str = "sparse",
        **kwargs: Any,
    ) -> None:
        super().__init__(distance_threshold=distance_threshold, **kwargs)
        utils.EzPickle.__init__(
            self, distance_threshold=distance_threshold, reward_type=reward_type, **kwargs
        )
        if reward_type not in _REWARD_TYPES:
            raise ValueError(f"reward_type must be one of {_REWARD_TYPES}, got {reward_type!r}")
        self.reward_type = reward_type
        self.condition_slice = None
        n = self.n_links
        high = np.concatenate([np.ones(2 * n), np.full(n, np.inf)])
        goal = spaces.Box(-np.inf, np.inf, shape=(2,), dtype=np.float64)
        self.observation_space = spaces.Dict(
            {
                "observation": spaces.Box(-high, high, dtype=np.float64),
                "achieved_goal": goal,
                "desired_goal": goal,
            }
        )

    # --- GoalEnv API ----------------------------------------------------------------------------

    def compute_reward(
        self, achieved_goal: np.ndarray, desired_goal: np.ndarray, info: Any
    ) -> np.ndarray | float:
        """Reward for goals of shape ``B + (2,)``: an array of shape ``B`` (a float for one
        transition). ``info`` is not used."""
        diff = np.asarray(achieved_goal, dtype=np.float64) - desired_goal
        d = np.hypot(diff[..., 0], diff[..., 1])  # the same ufunc as step(): the same bits
        if self.reward_type == "sparse":
            reward = np.where(d > self.distance_threshold, -1.0, 0.0)
        else:
            reward = -self.reward_dist_weight * d
        return float(reward) if reward.ndim == 0 else reward

    def compute_terminated(self, achieved_goal: Any, desired_goal: Any, info: Any) -> bool:
        return False

    def compute_truncated(self, achieved_goal: Any, desired_goal: Any, info: Any) -> bool:
        return False

    # --- gymnasium API --------------------------------------------------------------------------

    def step(self, action: Any) -> tuple[dict[str, np.ndarray], float, bool, bool, dict]:
        reward_ctrl = self._simulate(action)
        obs = self._get_obs()
        achieved, desired = obs["achieved_goal"], obs["desired_goal"]
        # compute_reward's formula on scalars: cheaper for one transition, and bit for bit equal.
        d = float(np.hypot(achieved[0] - desired[0], achieved[1] - desired[1]))
        if self.reward_type == "sparse":
            reward = -1.0 if d > self.distance_threshold else 0.0
        else:
            reward = -self.reward_dist_weight * d
        if self.render_mode == "human":
            self.render()
        info = {"reward_ctrl": reward_ctrl, **self._goal_info(d)}
        return obs, reward, False, False, info

    # --- internals ------------------------------------------------------------------------------

    def _get_obs(self) -> dict[str, np.ndarray]:
        n = self.n_links
        obs = np.empty(3 * n)
        np.cos(self._q, out=obs[:n])
        np.sin(self._q, out=obs[n : 2 * n])
        obs[2 * n :] = self._qvel
        return {
            "observation": obs,
            "achieved_goal": self._tip_xy.copy(),
            "desired_goal": self._target_qpos.copy(),
        }

    def info_placeholders(self) -> dict[str, Any]:
        """Those of :meth:`PlanarReacherEnv.info_placeholders` but ``reward_dist``, which this
        env's ``info`` never holds."""
        placeholders = super().info_placeholders()
        del placeholders["reward_dist"]
        return placeholders
