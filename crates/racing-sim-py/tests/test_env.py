"""The single environment: Gymnasium's checker, determinism, info, observations, rendering."""

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import lidar_racing
from lidar_racing import LidarRacingEnv

ALL_KEYS = ["scan", "polar_bar_chart", "occupancy"]


@pytest.mark.parametrize("obs", ["scan", ALL_KEYS])
def test_check_env_passes_without_warnings(obs):
    env = gym.make("LidarRacing-v0", track="austria", obs=obs, render_mode="rgb_array")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    assert [str(w.message) for w in caught] == []


def test_make_registers_the_env_with_the_package_entry_points():
    spec = gym.spec(lidar_racing.ENV_ID)
    assert spec.entry_point == "lidar_racing.env:LidarRacingEnv"
    assert spec.vector_entry_point == "lidar_racing.vector:LidarRacingVectorEnv"
    env = gym.make("LidarRacing-v0", track="columbia")
    assert isinstance(env.unwrapped, LidarRacingEnv)
    assert env.unwrapped.track.name == "columbia"


def rollout(env, seed, steps=60):
    actions = np.random.default_rng(0).uniform(-1, 1, size=(steps, 2)).astype(np.float32)
    actions[:, 0] = np.abs(actions[:, 0])
    obs, info = env.reset(seed=seed)
    trace = [(obs, info)]
    for a in actions:
        obs, reward, terminated, truncated, info = env.step(a)
        trace.append((obs, reward, terminated, truncated, info))
        if terminated or truncated:
            obs, info = env.reset()
            trace.append((obs, info))
    return trace


def same(a, b):
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, (tuple, list)):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    if isinstance(a, np.ndarray):
        return a.dtype == b.dtype and np.array_equal(a, b)
    return a == b


def test_the_same_seed_gives_the_same_episode_and_another_seed_another():
    first = rollout(LidarRacingEnv("austria"), seed=42)
    again = rollout(LidarRacingEnv("austria"), seed=42)
    other = rollout(LidarRacingEnv("austria"), seed=43)
    assert same(first, again)
    assert not np.array_equal(first[0][0], other[0][0])


def test_an_unseeded_reset_continues_the_seeded_stream():
    a, b = LidarRacingEnv("austria"), LidarRacingEnv("austria")
    a.reset(seed=1)
    b.reset(seed=1)
    next_a, _ = a.reset()
    next_b, _ = b.reset()
    assert np.array_equal(next_a, next_b)
    first, _ = a.reset(seed=1)
    assert not np.array_equal(first, next_a)


def test_info_reports_laps_lap_times_and_collisions():
    env = LidarRacingEnv("austria", mode="eval")
    # Just behind the finish line at (0, 0), facing the driving direction.
    _, info = env.reset(seed=0, options={"start_pose": (-1.0, 0.1, 0.0)})
    assert info["laps"] == 0 and info["progress"] > 0.95 and info["lap_times"] == []
    for _ in range(100):
        _, _, terminated, truncated, info = env.step([1.0, 0.0])
        if info["laps"]:
            break
    assert info["laps"] == 1 and len(info["lap_times"]) == 1
    assert info["lap_times"][0] == pytest.approx(info["time"], abs=0.031)
    assert info["progress"] < 0.05 and info["lap_progress"] > 1.0
    # Full throttle straight ahead from the pole ends in the wall of the first corner.
    env.reset(seed=0)
    for _ in range(1000):
        _, reward, terminated, truncated, info = env.step([1.0, 0.0])
        if terminated or truncated:
            break
    assert terminated and not truncated and info["collision"]
    assert reward < 0
    with pytest.raises(RuntimeError, match="call reset"):
        env.step([0.0, 0.0])


def test_dict_observations_hold_the_scan_and_the_agents_images():
    env = LidarRacingEnv("austria", obs=ALL_KEYS, image_size=32)
    obs, _ = env.reset(seed=3)
    assert set(obs) == set(ALL_KEYS)
    assert obs in env.observation_space
    assert obs["polar_bar_chart"].shape == (32, 32, 1)
    # Every range is above the 0.47 m a row covers: the chart's bottom row is full.
    assert (obs["polar_bar_chart"][-1] == 255).all()
    # The car stands on the track: the middle of the crop is drivable, walls are in view.
    assert obs["occupancy"][16, 16, 0] == 255 and (obs["occupancy"] == 0).any()
    scan_only = LidarRacingEnv("austria")
    assert np.array_equal(scan_only.reset(seed=3)[0], obs["scan"])


def test_params_reach_the_simulator():
    env = LidarRacingEnv("austria", params={"lidar": {"n_rays": 540, "noise": 0.0}, "action_repeat": 4})
    assert env.observation_space.shape == (540,)
    assert env.params["action_repeat"] == 4 and env.metadata["render_fps"] == pytest.approx(25.0)
    # Without noise the scan from one pose does not depend on the seed; with it, it does.
    a, _ = env.reset(seed=1, options={"start_pose": (1.3, 0.1, 0.0)})
    b, _ = env.reset(seed=2, options={"start_pose": (1.3, 0.1, 0.0)})
    assert np.array_equal(a, b)
    noisy = LidarRacingEnv("austria")
    a, _ = noisy.reset(seed=1, options={"start_pose": (1.3, 0.1, 0.0)})
    b, _ = noisy.reset(seed=2, options={"start_pose": (1.3, 0.1, 0.0)})
    assert not np.array_equal(a, b)


def test_render_draws_the_car_where_it_is():
    env = LidarRacingEnv("austria", render_mode="rgb_array")
    env.reset(seed=0)
    first = env.render()
    assert first.dtype == np.uint8 and first.ndim == 3 and first.shape[2] == 3
    for _ in range(20):
        env.step([1.0, 0.0])
    assert first.shape == env.render().shape and not np.array_equal(first, env.render())
    assert LidarRacingEnv("austria").render() is None
    env.close()
    env.close()
