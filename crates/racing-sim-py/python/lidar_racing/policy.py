"""Trained policies acting on LiDAR scans, from Python."""

from __future__ import annotations

import json
import os
from typing import Any

import numpy as np

from lidar_racing import _native


class Policy:
    """A trained Dreamer or model-free policy, run by the same Rust code as ``dreamer eval``
    and ``model-free eval``.

    Load it from an exported ``policy/`` folder, a checkpoint or a run directory::

        policy = lidar_racing.Policy.load("experiments/results/dreamer/proposed-columbia-s0/policy")
        env = lidar_racing.LidarRacingEnv("columbia", mode="eval", params=policy.env_params)
        obs, info = env.reset(seed=0)
        policy.reset()
        done = False
        while not done:
            obs, reward, terminated, truncated, info = env.step(policy.act(obs))
            done = terminated or truncated

    A Dreamer keeps its recurrent state between :meth:`act` calls: call :meth:`reset` at the
    start of every episode. The scan is in metres, in the LiDAR layout of the run
    (``env_params["lidar"]``: ROS order by default, or racecar_gym's); ``inf`` (no return)
    reads as the LiDAR's range. The action is ``[motor, steering]`` in ``[-1, 1]``, the
    simulator's action.
    """

    def __init__(self, native: _native.Policy) -> None:
        self._native = native
        self._env_params: dict[str, Any] = json.loads(native.env_params_json)

    @classmethod
    def load(cls, path: str | os.PathLike, action: str = "mean") -> Policy:
        """Loads the policy at ``path``. ``action``: ``"mean"`` (the mode of the action
        distribution; ``dreamer eval --action mean``) or, for a Dreamer, ``"best_of_100"``
        (DreamerV1's evaluation action, which draws from the policy's own generator)."""
        if not isinstance(path, (str, os.PathLike)):
            raise ValueError(f"path must be a folder path, got {path!r}")
        return cls(_native.Policy.load(os.fspath(path), action))

    def reset(self) -> None:
        """Clears the recurrent state: call it when an episode starts."""
        self._native.reset()

    def act(self, scan: Any) -> np.ndarray:
        """The action ``[motor, steering]`` (float32) for one scan (1-D, metres)."""
        array = np.asarray(scan)
        if array.ndim != 1 or not np.issubdtype(array.dtype, np.number):
            raise ValueError(
                f"scan must be a 1-D array of ranges in metres, got shape {array.shape} "
                f"and dtype {array.dtype}"
            )
        return self._native.act(np.ascontiguousarray(array, dtype=np.float32))

    @property
    def kind(self) -> str:
        """``"dreamer"`` or the model-free algorithm (``"ppo"``, ``"sac"``, ``"d4pg"``, ``"mpo"``)."""
        return self._native.kind

    @property
    def action(self) -> str:
        """How the action is chosen: ``"mean"`` or ``"best_of_100"``."""
        return self._native.action

    @property
    def path(self) -> str:
        """The folder the weights were read from."""
        return os.fspath(self._native.path)

    @property
    def env_params(self) -> dict[str, Any]:
        """The simulator parameters of the run's evaluation environment (car, walls, LiDAR,
        action repeat, time limit): pass them as ``params=`` to drive the policy in the
        simulator it was trained in."""
        return json.loads(json.dumps(self._env_params))

    def __repr__(self) -> str:
        return f"Policy(kind={self.kind!r}, action={self.action!r}, path={self.path!r})"
