"""Gymnasium environments of the Big Foot biped (registered in `bigfoot_gym`)."""

from bigfoot_gym.envs.base import BigFootEnv
from bigfoot_gym.envs.maze import MazeEnv
from bigfoot_gym.envs.paths import PathEnv
from bigfoot_gym.envs.tasks import SpeedEnv, UphillEnv

__all__ = ["BigFootEnv", "MazeEnv", "PathEnv", "SpeedEnv", "UphillEnv"]
