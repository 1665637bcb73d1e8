"""A replay buffer whose samples carry one-step transitions (for the models) and, from the same
states, n-step returns (for ModelBasedDDPG's critic)."""

from typing import NamedTuple

import numpy as np
import torch
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.vec_env import VecNormalize


class ValueReplaySamples(NamedTuple):
    """SB3's ``ReplayBufferSamples`` fields (s, a, s', done, r: one-step transitions, which G, r
    and the termination model fit) and, from the same s, the n-step return:

    - ``value_rewards``: the discounted sum of the rewards up to the n-th step, the episode's
      end (termination or time limit) or the newest transition, whichever comes first;
    - ``value_next_observations``: the observation after the last reward summed;
    - ``value_dones``: 1 where that last transition truly ended the episode (no bootstrap);
    - ``value_discounts``: gamma to the number of rewards summed (the bootstrap's discount);
    - ``value_observations``, ``value_actions``: shape ``(batch, n - 1, dim)``, the states and
      replayed actions of the return's later steps, k = 1, ..., n - 1 (the critic's policy
      correction prices each);
    - ``value_weights``: shape ``(batch, n - 1)``, gamma^k where step k's reward is summed, else 0
      (the return ended before it; its state and action there are meaningless).
    """

    observations: torch.Tensor
    actions: torch.Tensor
    next_observations: torch.Tensor
    dones: torch.Tensor
    rewards: torch.Tensor
    value_rewards: torch.Tensor
    value_next_observations: torch.Tensor
    value_dones: torch.Tensor
    value_discounts: torch.Tensor
    value_observations: torch.Tensor
    value_actions: torch.Tensor
    value_weights: torch.Tensor


class ValueNStepReplayBuffer(ReplayBuffer):
    """SB3's ``ReplayBuffer`` sampling :class:`ValueReplaySamples`: the one-step transitions it
    would sample and n-step returns from the same states, summed as SB3's ``NStepReplayBuffer``
    sums them (which gives the n-step transitions alone).

    Args:
        args: SB3's ``ReplayBuffer`` arguments (buffer size, spaces, ...).
        n_steps: the most rewards a return sums, an int >= 1.
        gamma: their discount.
        kwargs: SB3's ``ReplayBuffer`` keyword arguments (``optimize_memory_usage`` must be
            False).
    """

    def __init__(self, *args, n_steps: int = 3, gamma: float = 0.99, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        if self.optimize_memory_usage:
            raise ValueError("optimize_memory_usage must be False for n-step returns")
        self.n_steps, self.gamma = n_steps, gamma

    def _get_samples(
        self, batch_inds: np.ndarray, env: VecNormalize | None = None
    ) -> ValueReplaySamples:
        # NumPy's global generator, as SB3's buffers (seeded by the algorithm's set_random_seed)
        env_indices = np.random.randint(0, high=self.n_envs, size=(len(batch_inds),))  # noqa: NPY002
        steps = (batch_inds[:, None] + np.arange(self.n_steps)) % self.buffer_size
        in_env = env_indices[:, None]
        ended = np.logical_or(self.dones[steps, in_env], self.timeouts[steps, in_env])
        # The newest transition's successor is not written yet (or is the oldest, when full)
        ended |= steps == (self.pos - 1) % self.buffer_size
        last = np.where(ended.any(axis=1), ended.argmax(axis=1), self.n_steps - 1)
        summed = np.arange(self.n_steps) <= last[:, None]
        discounts = self.gamma ** np.arange(self.n_steps, dtype=np.float32)
        rewards = self._normalize_reward(self.rewards[steps, in_env], env)
        final = (batch_inds + last) % self.buffer_size

        def true_dones(inds: np.ndarray) -> np.ndarray:
            # Time-limit truncations are not terminations (handle_timeout_termination)
            return (self.dones[inds, env_indices] * (1 - self.timeouts[inds, env_indices]))[:, None]

        data = (
            self._normalize_obs(self.observations[batch_inds, env_indices], env),
            self.actions[batch_inds, env_indices],
            self._normalize_obs(self.next_observations[batch_inds, env_indices], env),
            true_dones(batch_inds),
            rewards[:, :1],
            (rewards * discounts * summed).sum(axis=1, keepdims=True),
            self._normalize_obs(self.next_observations[final, env_indices], env),
            true_dones(final),
            (self.gamma ** (last[:, None] + 1.0)).astype(np.float32),
            # The later steps' states, replayed actions and discounts (0 past the return's end)
            self._normalize_obs(self.observations[steps[:, 1:], in_env], env),
            self.actions[steps[:, 1:], in_env],
            (discounts * summed)[:, 1:].astype(np.float32),
        )
        return ValueReplaySamples(*map(self.to_torch, data))
