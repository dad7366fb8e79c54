"""One car on one track as a Gymnasium environment."""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np

from lidar_racing import _common, _native

RESET_OPTIONS = ("start_pose",)


class LidarRacingEnv(gym.Env):
    """An F1TENTH car racing on a track, observed through its 1080-ray LiDAR.

    Args:
        track: a shipped track name (``"austria"``, ``"columbia"``, ``"treitlstrasse"``,
            ``"treitlstrasse_v2"``), a path (racecar_gym track folder, ROS map ``.yaml``,
            centreline ``.csv``) or a loaded :class:`lidar_racing.Track`.
        mode: ``"train"`` (random start, 20 s episodes) or ``"eval"`` (pole position, 40 s).
        obs: ``"scan"`` (ranges in metres), ``"polar_bar_chart"``, ``"occupancy"`` (64 x 64
            uint8 images), or a list of them for a ``Dict`` observation.
        image_size: pixels a side of the images.
        params: simulator parameters, nested like racing-sim's ``EnvParams`` (for example
            ``{"action_repeat": 4, "lidar": {"noise": 0.0}}``); absent ones keep their defaults,
            unknown ones are an error.
        start: ``(x, y, yaw)`` start line of a ROS map.
        resolution: raster resolution of a centreline CSV (m/px).
        render_mode: ``None`` or ``"rgb_array"`` (a top view of the track, the car and its scan).

    ``reset(options={"start_pose": (x, y, yaw)})`` starts the episode from that pose.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 100.0 / 3.0}

    def __init__(
        self,
        track: str | os.PathLike | _native.Track = "austria",
        *,
        mode: str = "train",
        obs: str | Sequence[str] = "scan",
        image_size: int = 64,
        params: Mapping[str, Any] | None = None,
        start: Sequence[float] | None = None,
        resolution: float | None = None,
        render_mode: str | None = None,
    ) -> None:
        keys = _common.check_env_args(render_mode, obs, mode)
        self._track, self._sim = _common.make_sim(
            track, start, resolution, 1, params, mode, keys, image_size, 1, "Disabled"
        )
        self.observation_space = _common.single_observation_space(self._sim, keys)
        self.action_space = _common.action_space()
        self.render_mode = render_mode
        # One frame per agent step.
        self.metadata = {**type(self).metadata, "render_fps": 1.0 / self._sim.control_period}
        self._seeded = False

    @property
    def track(self) -> _native.Track:
        """The track."""
        return self._track

    @property
    def params(self) -> dict[str, Any]:
        """The simulator parameters in effect, every field included."""
        import json

        return json.loads(self._sim.params_json)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        """Starts an episode. ``seed`` reseeds the simulator's random stream (LiDAR noise,
        random starts); ``None`` continues it (the first unseeded reset draws a seed from
        ``np_random``)."""
        seed = _common.check_seed(seed)
        start = None
        if options is not None:
            if not isinstance(options, Mapping):
                raise ValueError(f"options must be a dict, got {options!r}")
            unknown = sorted(set(options) - set(RESET_OPTIONS))
            if unknown:
                raise ValueError(f"reset options {unknown} are unknown; known: {list(RESET_OPTIONS)}")
            if options.get("start_pose") is not None:
                start = _common._pose(options["start_pose"], "options['start_pose']")
        super().reset(seed=seed)
        if seed is None and not self._seeded:
            seed = int(self.np_random.integers(0, 2**63))
        self._seeded = True
        return self._sim.reset_one(seed, start)

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        """Applies ``[motor, steering]`` for one control period (30 ms by default)."""
        return self._sim.step_one(action)

    def render(self) -> np.ndarray | None:
        """A ``(H, W, 3)`` uint8 top view when ``render_mode="rgb_array"``, else ``None``."""
        if self.render_mode == "rgb_array":
            return self._sim.render(0)
        return None

    def close(self) -> None:
        """Nothing to release beyond what garbage collection frees; safe to call twice."""
        super().close()
