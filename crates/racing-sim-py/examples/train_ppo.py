"""Stable-Baselines3 PPO on lidar_racing's native vector env (not run in CI).

    pip install stable-baselines3==2.9.2   # brings torch
    python crates/racing-sim-py/examples/train_ppo.py --track columbia --steps 200000 --envs 8

SB3 has its own vector-env interface (auto-reset within the step, the last observation in
``infos[i]["terminal_observation"]``), which is Gymnasium's SAME_STEP mode: `SameStepVecEnv`
below adapts `LidarRacingVectorEnv(autoreset_mode="SameStep")` to it, so the simulation of all
environments runs in Rust threads instead of SB3's DummyVecEnv loop or subprocesses. The scan is
normalised by VecNormalize; evaluation runs one "eval" episode (pole position, 40 s) and prints
the paper's metric, laps + progress.
"""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np
from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import VecEnv, VecMonitor, VecNormalize

import lidar_racing


class SameStepVecEnv(VecEnv):
    """SB3's VecEnv over a LidarRacingVectorEnv in SAME_STEP autoreset mode."""

    def __init__(self, envs: lidar_racing.LidarRacingVectorEnv) -> None:
        if envs.autoreset_mode.name != "SAME_STEP":
            raise ValueError("SB3 needs autoreset_mode='SameStep'")
        self.envs = envs
        super().__init__(envs.num_envs, envs.single_observation_space, envs.single_action_space)
        self._actions: np.ndarray | None = None

    def reset(self) -> np.ndarray:
        seeds = None if self._seeds[0] is None else list(self._seeds)
        obs, _ = self.envs.reset(seed=seeds)
        self._reset_seeds()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self):
        obs, rewards, terminated, truncated, info = self.envs.step(self._actions)
        dones = terminated | truncated
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        for i in np.flatnonzero(dones):
            infos[i]["terminal_observation"] = info["final_obs"][i]
            infos[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
            infos[i]["best_lap_progress"] = float(info["final_info"]["best_lap_progress"][i])
        return obs, rewards.astype(np.float32), dones, infos

    def close(self) -> None:
        self.envs.close()

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        return [getattr(self.envs, attr_name) for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        raise AttributeError("the environments share one native object; set attributes on it")

    def env_method(self, method_name: str, *args, indices=None, **kwargs) -> list[Any]:
        raise AttributeError(f"{method_name}: the native vector env has no per-environment methods")

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]


def evaluate(model: PPO, norm: VecNormalize, track: str) -> float:
    env = lidar_racing.LidarRacingEnv(track, mode="eval")
    obs, info = env.reset(seed=0)
    done = False
    while not done:
        action, _ = model.predict(norm.normalize_obs(obs[None]), deterministic=True)
        obs, _, terminated, truncated, info = env.step(action[0])
        done = terminated or truncated
    return info["best_lap_progress"]


def main() -> None:
    parser = argparse.ArgumentParser(description="PPO on lidar_racing")
    parser.add_argument("--track", default="columbia")
    parser.add_argument("--envs", type=int, default=8)
    parser.add_argument("--steps", type=int, default=200_000)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    native = lidar_racing.LidarRacingVectorEnv(args.envs, args.track, autoreset_mode="SameStep")
    venv = SameStepVecEnv(native)
    venv.seed(args.seed)
    venv = VecNormalize(VecMonitor(venv), norm_obs=True, norm_reward=True)
    model = PPO("MlpPolicy", venv, n_steps=256, batch_size=256, seed=args.seed, verbose=1)
    model.learn(total_timesteps=args.steps)
    venv.training = False
    print(f"eval on {args.track}: laps + progress = {evaluate(model, venv, args.track):.3f}")


if __name__ == "__main__":
    main()
