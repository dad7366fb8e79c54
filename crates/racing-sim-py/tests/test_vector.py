"""The native vector env against single environments driven by hand: autoreset modes, seeds,
masks, threads."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

from lidar_racing import LidarRacingEnv, LidarRacingVectorEnv

# Episodes of three steps (0.09 s at 30 ms), so that autoresets come quickly.
SHORT = {"train_time_limit": 0.09}
ACTION = np.array([0.6, 0.1], dtype=np.float32)


def singles(n, seed):
    envs = [LidarRacingEnv("austria", params=SHORT) for _ in range(n)]
    return envs, [env.reset(seed=seed + i)[0] for i, env in enumerate(envs)]


def test_make_vec_builds_the_native_vector_env():
    envs = gym.make_vec("LidarRacing-v0", num_envs=3, track="columbia", num_threads=2)
    assert isinstance(envs, LidarRacingVectorEnv)
    assert envs.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert envs.observation_space.shape == (3, 1080) and envs.action_space.shape == (3, 2)
    assert envs.num_threads == 2
    obs, info = envs.reset(seed=0)
    assert obs in envs.observation_space and info["_progress"].all()
    envs.close()


def test_next_step_autoreset_resets_on_the_following_step():
    envs = LidarRacingVectorEnv(2, "austria", params=SHORT)
    ref, ref_obs = singles(2, seed=10)
    obs, _ = envs.reset(seed=10)
    assert np.array_equal(obs, np.stack(ref_obs))
    for k in range(1, 4):
        obs, rewards, terminated, truncated, info = envs.step(np.stack([ACTION, ACTION]))
        steps = [env.step(ACTION) for env in ref]
        assert np.array_equal(obs, np.stack([s[0] for s in steps]))
        assert np.allclose(rewards, [s[1] for s in steps])
        assert list(truncated) == [k == 3] * 2 and not terminated.any()
        assert list(info["steps"]) == [k, k]
    # The step after the end resets: reward 0, not done, the next episode's first observation
    # (the environment's random stream continues), and the action is ignored.
    obs, rewards, terminated, truncated, info = envs.step(np.array([[np.nan, 0.0], ACTION]))
    firsts = [env.reset()[0] for env in ref]
    assert np.array_equal(obs, np.stack(firsts))
    assert list(rewards) == [0.0, 0.0] and not terminated.any() and not truncated.any()
    assert list(info["steps"]) == [0, 0]
    obs, *_ , info = envs.step(np.stack([ACTION, ACTION]))
    assert np.array_equal(obs[0], ref[0].step(ACTION)[0]) and list(info["steps"]) == [1, 1]


def test_same_step_autoreset_puts_the_final_observation_in_info():
    envs = LidarRacingVectorEnv(2, "austria", params=SHORT, autoreset_mode="SameStep")
    assert envs.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP
    ref, _ = singles(2, seed=20)
    envs.reset(seed=20)
    for _ in range(2):
        _, _, _, _, info = envs.step(np.stack([ACTION, ACTION]))
        [env.step(ACTION) for env in ref]
        assert "final_obs" not in info
    obs, rewards, terminated, truncated, info = envs.step(np.stack([ACTION, ACTION]))
    last = [env.step(ACTION) for env in ref]
    firsts = [env.reset()[0] for env in ref]
    assert truncated.all() and np.allclose(rewards, [s[1] for s in last])
    assert np.array_equal(obs, np.stack(firsts))
    assert info["_final_obs"].all() and info["_final_info"].all()
    for i in range(2):
        assert np.array_equal(info["final_obs"][i], last[i][0])
        assert info["final_info"]["steps"][i] == 3
    assert list(info["steps"]) == [0, 0]


def test_disabled_autoreset_needs_a_masked_reset():
    envs = LidarRacingVectorEnv(2, "austria", params=SHORT, autoreset_mode=AutoresetMode.DISABLED)
    obs0, _ = envs.reset(seed=30)
    for _ in range(3):
        obs, *_ = envs.step(np.stack([ACTION, ACTION]))
    with pytest.raises(RuntimeError, match="reset_mask"):
        envs.step(np.stack([ACTION, ACTION]))
    mask = np.array([True, False])
    new, info = envs.reset(options={"reset_mask": mask})
    # The environment not reset keeps its last observation and has no info.
    assert np.array_equal(new[1], obs[1]) and not np.array_equal(new[0], obs[0])
    assert list(info["_steps"]) == [True, False]
    with pytest.raises(RuntimeError, match=r"environments \[1\] need a reset"):
        envs.step(np.stack([ACTION, ACTION]))


def test_seeds_per_environment_and_thread_counts_give_the_same_runs():
    def run(threads, seed):
        envs = LidarRacingVectorEnv(4, "austria", params=SHORT, num_threads=threads)
        out = [envs.reset(seed=seed)[0]]
        rng = np.random.default_rng(1)
        for _ in range(7):
            out.append(envs.step(rng.uniform(-1, 1, (4, 2)))[0])
        return np.stack(out)

    one = run(1, 5)
    assert np.array_equal(one, run(2, 5))
    assert np.array_equal(one, run(2, [5, 6, 7, 8]))
    assert not np.array_equal(one, run(1, 6))


def test_dict_observations_are_batched():
    envs = LidarRacingVectorEnv(3, "austria", obs=["scan", "polar_bar_chart"], image_size=16)
    obs, _ = envs.reset(seed=0)
    assert obs["scan"].shape == (3, 1080) and obs["polar_bar_chart"].shape == (3, 16, 16, 1)
    assert obs in envs.observation_space
    obs, *_ = envs.step(envs.action_space.sample())
    assert obs in envs.observation_space
    frames = LidarRacingVectorEnv(2, "austria", render_mode="rgb_array")
    frames.reset(seed=0)
    assert len(frames.render()) == 2
