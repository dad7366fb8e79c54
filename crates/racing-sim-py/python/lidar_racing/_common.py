"""What the single and the vector environment share: argument checks, tracks, spaces."""

from __future__ import annotations

import functools
import json
import os
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from gymnasium import spaces

from lidar_racing import _native

OBS_KEYS = ("scan", "polar_bar_chart", "occupancy")
SEED_LIMIT = 2**64


def track_names() -> list[str]:
    """The names of the shipped tracks."""
    return _native.Track.names()


@functools.lru_cache(maxsize=16)
def _shipped(name: str) -> _native.Track:
    # Shipped tracks never change on disk, so every environment can share one copy.
    return _native.Track(name)


def load_track(
    track: str | os.PathLike | _native.Track,
    start: Sequence[float] | None = None,
    resolution: float | None = None,
) -> _native.Track:
    """Loads a track: a shipped name (``"austria"``), a racecar_gym track folder, a ROS map
    ``.yaml`` (needs ``start=(x, y, yaw)`` or a ``start_pose`` key in the YAML) or a centreline ``.csv`` (``resolution`` in m/px,
    default 0.05). A loaded track is returned as it is."""
    if isinstance(track, _native.Track):
        if start is not None or resolution is not None:
            raise ValueError("start= and resolution= apply to a track that is loaded, not to a Track")
        return track
    if not isinstance(track, (str, os.PathLike)):
        raise ValueError(f"track must be a shipped track name or a path, got {track!r}")
    spec = os.fspath(track)
    if start is not None:
        start = _pose(start, "start")
    if resolution is not None and not _is_number(resolution):
        raise ValueError(f"resolution must be a number of metres per pixel, got {resolution!r}")
    if start is None and resolution is None and spec in track_names():
        return _shipped(spec)
    return _native.Track(spec, start, None if resolution is None else float(resolution))


def _is_number(x: Any) -> bool:
    return isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(x, bool)


def _pose(value: Any, what: str) -> tuple[float, float, float]:
    try:
        x, y, yaw = value
    except (TypeError, ValueError):
        raise ValueError(f"{what} must be (x, y, yaw) in metres and radians, got {value!r}") from None
    if not all(_is_number(v) and np.isfinite(v) for v in (x, y, yaw)):
        raise ValueError(f"{what} must be three finite numbers (x, y, yaw), got {value!r}")
    return float(x), float(y), float(yaw)


def obs_keys(obs: str | Sequence[str]) -> list[str]:
    """The observation keys as a list (a single name gives a Box space, several a Dict)."""
    keys = [obs] if isinstance(obs, str) else obs
    if not isinstance(keys, Sequence) or not all(isinstance(k, str) for k in keys):
        raise ValueError(f"obs must be one of {OBS_KEYS} or a list of them, got {obs!r}")
    return list(keys)


def params_json(params: Mapping[str, Any] | None) -> str | None:
    """The simulator parameters (nested like racing-sim's EnvParams) as JSON."""
    if params is None:
        return None
    if not isinstance(params, Mapping):
        raise ValueError(
            "params must be a dict of simulator parameters, e.g. "
            f"{{'action_repeat': 4, 'lidar': {{'noise': 0.0}}}}, got {params!r}"
        )
    try:
        return json.dumps(params, allow_nan=False)
    except ValueError:
        raise ValueError(f"params: every value must be finite (NaN or infinity in {params!r})") from None
    except TypeError as e:
        raise ValueError(f"params: {e}") from None


def positive_int(value: Any, what: str) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ValueError(f"{what} must be a positive integer, got {value!r}")
    return int(value)


def check_seed(seed: Any) -> int | None:
    if seed is None:
        return None
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= seed < SEED_LIMIT:
        raise ValueError(f"seed must be None or an integer in [0, 2**64), got {seed!r}")
    return int(seed)


def single_observation_space(sim: _native.Sim, keys: list[str]) -> spaces.Space:
    """The space of one environment's observation (see ``docs/python.md``)."""
    low, high = sim.range
    size = sim.image_size
    parts = {
        "scan": spaces.Box(low=low, high=high, shape=(sim.n_rays,), dtype=np.float32),
        "polar_bar_chart": spaces.Box(0, 255, shape=(size, size, 1), dtype=np.uint8),
        "occupancy": spaces.Box(0, 255, shape=(size, size, 1), dtype=np.uint8),
    }
    if len(keys) == 1:
        return parts[keys[0]]
    return spaces.Dict({k: parts[k] for k in OBS_KEYS if k in keys})


def action_space() -> spaces.Box:
    """``[motor, steering]``, each in [-1, 1]: motor > 0 accelerates, < 0 brakes; steering > 0
    turns left."""
    return spaces.Box(low=-1.0, high=1.0, shape=(2,), dtype=np.float32)


def check_render_mode(render_mode: str | None) -> None:
    if render_mode not in (None, "rgb_array"):
        raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")


def check_env_args(render_mode: str | None, obs: str | Sequence[str], mode: Any) -> list[str]:
    """Checks the arguments both environments check first (the render mode, the observation
    keys, the mode) and returns the observation keys as a list."""
    check_render_mode(render_mode)
    keys = obs_keys(obs)
    if not isinstance(mode, str):
        raise ValueError(f'mode must be "train" or "eval", got {mode!r}')
    return keys


def make_sim(
    track: str | os.PathLike | _native.Track,
    start: Sequence[float] | None,
    resolution: float | None,
    num_envs: int,
    params: Mapping[str, Any] | None,
    mode: str,
    keys: list[str],
    image_size: Any,
    threads: int,
    autoreset_mode: str,
) -> tuple[_native.Track, _native.Sim]:
    """Loads the track and builds the native simulator of ``num_envs`` environments on it."""
    track = load_track(track, start, resolution)
    sim = _native.Sim(
        track,
        num_envs,
        params_json(params),
        mode,
        keys,
        positive_int(image_size, "image_size"),
        threads,
        autoreset_mode,
    )
    return track, sim
