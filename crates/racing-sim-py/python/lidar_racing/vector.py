"""Many cars, each on its own copy of one track, stepped together on Rust threads."""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from lidar_racing import _common, _native


class LidarRacingVectorEnv(VectorEnv):
    """``num_envs`` independent environments (see :class:`lidar_racing.LidarRacingEnv` for the
    common arguments) whose steps run in Rust on ``num_threads`` threads (default: one per
    core, at most ``num_envs``) with the interpreter released.

    ``autoreset_mode`` is Gymnasium's: ``NEXT_STEP`` (the default, as in Gymnasium >= 1.0: the
    step after an episode's end resets that environment, ignores its action and returns reward 0),
    ``SAME_STEP`` (the ending step returns the next episode's first observation and puts the
    last one in ``info["final_obs"]`` / ``info["final_info"]``) or ``DISABLED`` (reset ended
    environments yourself with ``reset(options={"reset_mask": mask})``).
    """

    metadata = {"render_modes": ["rgb_array"], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        num_envs: int = 1,
        track: str | os.PathLike | _native.Track = "austria",
        *,
        mode: str = "train",
        obs: str | Sequence[str] = "scan",
        image_size: int = 64,
        params: Mapping[str, Any] | None = None,
        start: Sequence[float] | None = None,
        resolution: float | None = None,
        render_mode: str | None = None,
        autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP,
        num_threads: int | None = None,
    ) -> None:
        keys = _common.check_env_args(render_mode, obs, mode)
        try:
            self.autoreset_mode = AutoresetMode(autoreset_mode)
        except ValueError:
            raise ValueError(
                f"autoreset_mode must be one of {[m.name for m in AutoresetMode]}, got {autoreset_mode!r}"
            ) from None
        self.num_envs = _common.positive_int(num_envs, "num_envs")
        threads = 0 if num_threads is None else _common.positive_int(num_threads, "num_threads")
        self._track, self._sim = _common.make_sim(
            track,
            start,
            resolution,
            self.num_envs,
            params,
            mode,
            keys,
            image_size,
            threads,
            self.autoreset_mode.value,
        )
        self.single_observation_space = _common.single_observation_space(self._sim, keys)
        self.single_action_space = _common.action_space()
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.render_mode = render_mode
        self.metadata = {
            **type(self).metadata,
            "autoreset_mode": self.autoreset_mode,
            "render_fps": 1.0 / self._sim.control_period,
        }
        self._seeded = np.zeros(self.num_envs, dtype=bool)
        self._obs: Any = None

    @property
    def num_threads(self) -> int:
        """Threads a step runs on."""
        return self._sim.threads

    @property
    def track(self) -> _native.Track:
        """The track."""
        return self._track

    def reset(
        self, *, seed: int | Sequence[int | None] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        """Resets every environment, or those in ``options["reset_mask"]``. ``seed``: ``None``
        (continue each environment's stream; the first time, seeds come from ``np_random``),
        an int (environment ``i`` gets ``seed + i``) or one seed per environment."""
        n = self.num_envs
        if seed is None or isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
            first = _common.check_seed(seed)
            seeds = [None if first is None else first + i for i in range(n)]
            if first is not None:
                _common.check_seed(first + n - 1)
        elif isinstance(seed, Sequence) and len(seed) == n:
            seeds = [_common.check_seed(s) for s in seed]
        else:
            raise ValueError(f"seed must be None, an int or a list of {n} seeds, got {seed!r}")
        mask = None
        if options is not None:
            if not isinstance(options, Mapping):
                raise ValueError(f"options must be a dict, got {options!r}")
            unknown = sorted(set(options) - {"reset_mask"})
            if unknown:
                raise ValueError(f"reset options {unknown} are unknown; known: ['reset_mask']")
            if options.get("reset_mask") is not None:
                mask = np.asarray(options["reset_mask"])
                if mask.dtype != np.bool_ or mask.shape != (n,) or not mask.any():
                    raise ValueError(
                        f"options['reset_mask'] must be a bool array of shape ({n},) with at least "
                        f"one True, got {options['reset_mask']!r}"
                    )
                if self._obs is None and not mask.all():
                    raise ValueError("the first reset must reset every environment (no reset_mask)")
        if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
            super().reset(seed=int(seed))
        selected = np.ones(n, dtype=bool) if mask is None else mask
        for i in np.flatnonzero(selected & ~self._seeded):
            if seeds[i] is None:
                seeds[i] = int(self.np_random.integers(0, 2**63))
        self._seeded |= selected
        obs, info = self._sim.reset(seeds, None if mask is None else mask.tolist())
        if mask is not None and not mask.all():
            keep = ~mask
            if isinstance(obs, dict):
                for k in obs:
                    obs[k][keep] = self._obs[k][keep]
            else:
                obs[keep] = self._obs[keep]
        self._obs = obs
        return obs, info

    def step(self, actions: Any) -> tuple[Any, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Steps every environment with its ``[motor, steering]`` row of ``actions``."""
        if self._obs is None:
            raise RuntimeError("step() before reset(): call reset() first")
        actions = np.ascontiguousarray(actions, dtype=np.float32)
        if actions.shape != (self.num_envs, 2):
            raise ValueError(
                f"actions must have shape ({self.num_envs}, 2), one [motor, steering] per "
                f"environment, got {actions.shape}"
            )
        obs, rewards, terminated, truncated, info, _was_reset, finals = self._sim.step(actions)
        for i, final_obs, final_info in finals:
            info = self._add_info(info, {"final_obs": final_obs, "final_info": final_info}, i)
        self._obs = obs
        return obs, rewards, terminated, truncated, info

    def render(self) -> tuple[np.ndarray, ...] | None:
        """One ``(H, W, 3)`` uint8 top view per environment when ``render_mode="rgb_array"``."""
        if self.render_mode == "rgb_array":
            return tuple(self._sim.render(i) for i in range(self.num_envs))
        return None
