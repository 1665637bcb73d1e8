"""Test helpers shared by several test files."""

import gymnasium as gym


class StepCounter(gym.Wrapper):
    """Counts the steps taken through it."""

    def __init__(self, env):
        super().__init__(env)
        self.steps = 0

    def step(self, action):
        self.steps += 1
        return self.env.step(action)
