import numpy as np
import pytest
import torch
from gymnasium import spaces
from stable_baselines3.common.buffers import ReplayBuffer

from coachgan_sb3.mbddpg.buffers import ValueNStepReplayBuffer

SPACES = spaces.Box(-np.inf, np.inf, (1,)), spaces.Box(-1.0, 1.0, (1,))


def fill(buffer: ReplayBuffer, steps: int, ends: dict[int, str] | None = None) -> None:
    """Transitions t = 0, 1, ...: observation t, next observation t + 0.5, action t / 8, reward
    t + 1 (env e adds 100 e to the observations and rewards); ``ends[t]`` is ``"terminated"`` or
    ``"truncated"``."""
    ends = ends or {}
    offsets = 100.0 * np.arange(buffer.n_envs)
    for t in range(steps):
        end = ends.get(t)
        buffer.add(
            (t + offsets)[:, None],
            (t + 0.5 + offsets)[:, None],
            np.full((buffer.n_envs, 1), t / 8),
            t + 1.0 + offsets,
            np.full(buffer.n_envs, end is not None),
            [{"TimeLimit.truncated": end == "truncated"}] * buffer.n_envs,
        )


def columns(samples) -> dict[str, list[float]]:
    """The one-step fields from ``dones`` on and the return's, by row."""
    return {name: getattr(samples, name).flatten().tolist() for name in samples._fields[3:9]}


def test_returns_stop_at_terminations_truncations_and_the_newest_transition():
    buffer = ValueNStepReplayBuffer(10, *SPACES, n_steps=3, gamma=0.5)
    # Episode 0-2 terminated at 2, episode 3-4 truncated at 4, 5-6 still going
    fill(buffer, 7, {2: "terminated", 4: "truncated"})
    samples = buffer._get_samples(np.arange(7))
    assert columns(samples) == {
        "dones": [0, 0, 1, 0, 0, 0, 0],
        "rewards": [1, 2, 3, 4, 5, 6, 7],
        # 1 + 2/2 + 3/4; 2 + 3/2; 3; then the truncated episode's; then up to the newest
        "value_rewards": [2.75, 3.5, 3, 6.5, 5, 9.5, 7],
        "value_next_observations": [2.5, 2.5, 2.5, 4.5, 4.5, 6.5, 6.5],
        # A truncation bootstraps, a termination does not
        "value_dones": [1, 1, 1, 0, 0, 0, 0],
        "value_discounts": [0.125, 0.25, 0.5, 0.25, 0.5, 0.25, 0.5],
    }
    # The later steps the returns sum, t + 1 and t + 2, each with its discount and replayed action
    weights = samples.value_weights
    assert weights.tolist() == [[0.5, 0.25], [0.5, 0], [0, 0], [0.5, 0], [0, 0], [0.5, 0], [0, 0]]
    later = torch.arange(7.0)[:, None] + torch.tensor([1.0, 2.0])
    summed = weights > 0
    assert samples.value_observations.shape == samples.value_actions.shape == (7, 2, 1)
    assert samples.value_observations[..., 0][summed].tolist() == later[summed].tolist()
    assert samples.value_actions[..., 0][summed].tolist() == (later[summed] / 8).tolist()


def test_returns_never_run_from_the_newest_into_the_oldest_transitions():
    buffer = ValueNStepReplayBuffer(4, *SPACES, n_steps=3, gamma=0.5)
    fill(buffer, 6)  # full: slots 0-3 hold t = 4, 5, 2, 3 and t = 5 is the newest
    samples = buffer._get_samples(np.arange(4))
    assert samples.observations.flatten().tolist() == [4, 5, 2, 3]
    assert samples.value_rewards.flatten().tolist() == [
        5 + 6 / 2,
        6,
        3 + 4 / 2 + 5 / 4,
        4 + 5 / 2 + 6 / 4,
    ]
    assert samples.value_next_observations.flatten().tolist() == [5.5, 5.5, 4.5, 5.5]
    assert samples.value_weights.tolist() == [[0.5, 0], [0, 0], [0.5, 0.25], [0.5, 0.25]]


def test_one_step_fields_are_the_replay_buffers_and_one_env_gives_each_row():
    plain = ReplayBuffer(20, *SPACES, n_envs=2)  # 10 per env
    n_step = ValueNStepReplayBuffer(20, *SPACES, n_envs=2, n_steps=2, gamma=1.0)
    for buffer in (plain, n_step):
        fill(buffer, 8)
    inds = np.arange(7)
    np.random.seed(3)  # noqa: NPY002  (SB3 buffers draw from the global generator)
    expected = plain._get_samples(inds)
    np.random.seed(3)  # noqa: NPY002  (SB3 buffers draw from the global generator)
    samples = n_step._get_samples(inds)
    for name in expected._fields[:5]:
        torch.testing.assert_close(getattr(samples, name), getattr(expected, name), msg=name)
    env = samples.observations // 100
    assert set(env.flatten().tolist()) == {0.0, 1.0}  # both envs were drawn
    t = samples.observations - 100 * env
    # Two rewards of the same env: (t + 1) + (t + 2), plus 100 each
    torch.testing.assert_close(samples.value_rewards, 2 * t + 3 + 200 * env)
    torch.testing.assert_close(samples.value_next_observations, t + 1.5 + 100 * env)
    # The second step's state and action, of the same env
    torch.testing.assert_close(samples.value_observations[..., 0], t + 1 + 100 * env)
    torch.testing.assert_close(samples.value_actions[..., 0], (t + 1) / 8)


def test_memory_optimised_storage_is_refused():
    with pytest.raises(ValueError, match="optimize_memory_usage must be False"):
        ValueNStepReplayBuffer(
            10, *SPACES, optimize_memory_usage=True, handle_timeout_termination=False
        )
