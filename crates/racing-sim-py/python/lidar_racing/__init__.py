"""LiDAR racing on the racing-sim simulator, as Gymnasium environments.

Importing the package registers ``LidarRacing-v0``::

    import gymnasium as gym
    import lidar_racing  # noqa: F401  (registers the environments)

    env = gym.make("LidarRacing-v0", track="austria")
    envs = gym.make_vec("LidarRacing-v0", num_envs=8, track="columbia")  # native vector env

``gym.make("lidar_racing:LidarRacing-v0")`` imports the package itself. A trained agent acts
through :class:`lidar_racing.Policy` (``Policy.load(path).act(scan)``).
"""

from __future__ import annotations

import gymnasium as gym

from lidar_racing._common import OBS_KEYS, load_track, track_names
from lidar_racing._native import Sim, Track
from lidar_racing.env import LidarRacingEnv
from lidar_racing.policy import Policy
from lidar_racing.vector import LidarRacingVectorEnv

__all__ = [
    "OBS_KEYS",
    "ENV_ID",
    "LidarRacingEnv",
    "LidarRacingVectorEnv",
    "Policy",
    "Sim",
    "Track",
    "load_track",
    "register_envs",
    "track_names",
]
__version__ = "0.1.0"

ENV_ID = "LidarRacing-v0"


def register_envs() -> None:
    """Registers ``LidarRacing-v0`` with Gymnasium (done on import; calling it again is harmless)."""
    if ENV_ID in gym.registry:
        return
    gym.register(
        id=ENV_ID,
        entry_point="lidar_racing.env:LidarRacingEnv",
        vector_entry_point="lidar_racing.vector:LidarRacingVectorEnv",
        # The simulator truncates episodes at its own time limit (mode "train": 20 s, "eval": 40 s).
        max_episode_steps=None,
        kwargs={"track": "austria"},
    )


register_envs()
