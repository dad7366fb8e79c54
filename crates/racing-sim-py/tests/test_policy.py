"""lidar_racing.Policy: shipped policies reproduce their Rust evaluations exactly, from Python.

The reference numbers are `dreamer eval --action mean --json` and `model-free eval --json` on
the same policies (tests/data/make_policy_evals.sh regenerates them).
"""

import json
from pathlib import Path

import numpy as np
import pytest

import lidar_racing
from lidar_racing import LidarRacingEnv, Policy

ROOT = Path(__file__).resolve().parents[3]
DATA = Path(__file__).resolve().parent / "data"
DREAMER = ROOT / "experiments/results/dreamer/proposed-columbia-s0/policy"
PPO = ROOT / "experiments/results/model-free/ppo-austria-s0/policy"


def evaluate(policy, track, episodes):
    """The evaluation protocol from Python: grid start, episode i reset with seed i, until the
    episode terminates or is truncated."""
    env = LidarRacingEnv(track, mode="eval", params=policy.env_params)
    results = []
    for seed in range(episodes):
        obs, info = env.reset(seed=seed)
        policy.reset()
        speeds = []
        while True:
            obs, reward, terminated, truncated, info = env.step(policy.act(obs))
            speeds.append(info["speed"])
            if terminated or truncated:
                break
        results.append(
            {
                "seed": seed,
                "progress": info["best_lap_progress"],
                "laps": info["laps"],
                "lap_times": info["lap_times"],
                "collision": bool(terminated and info["collision"]),
                "steps": info["steps"],
                "mean_speed": float(np.mean(speeds)),
            }
        )
    return results


def as_f32(value):
    """Floats as the f32 they were in Rust (JSON writers print f32 widened or shortest)."""
    if isinstance(value, list):
        return [as_f32(v) for v in value]
    return np.float32(value) if isinstance(value, float) else value


def check_against(results, reference):
    assert len(results) == len(reference)
    for got, want in zip(results, reference):
        # Every field the evaluation prints, to the bit: the same Rust acts on the same scans.
        for key in ("seed", "progress", "laps", "lap_times", "collision", "steps"):
            assert as_f32(got[key]) == as_f32(want[key]), (key, got, want)
        # The Rust sum is in f32, this one in f64.
        assert got["mean_speed"] == pytest.approx(want["mean_speed"], rel=1e-5)


def test_a_dreamer_reproduces_dreamer_eval_action_mean():
    reference = json.loads((DATA / "dreamer_eval_mean.json").read_text())["mean"]
    policy = Policy.load(DREAMER)
    assert policy.kind == "dreamer" and policy.action == "mean"
    check_against(evaluate(policy, "columbia", 2), reference["episodes"])
    # The mean over episodes, to the digits `dreamer eval` prints.
    progress = np.mean([e["progress"] for e in reference["episodes"]])
    assert f"{progress:.3f}" == f"{reference['aggregate']['progress']['mean']:.3f}"


def test_a_model_free_policy_reproduces_model_free_eval():
    reference = json.loads((DATA / "model_free_eval.json").read_text())
    policy = Policy.load(PPO)
    assert policy.kind == "ppo"
    check_against(evaluate(policy, "austria", 2), reference["episodes"])


def test_the_recurrent_state_matters_and_reset_clears_it():
    policy = Policy.load(DREAMER)
    env = LidarRacingEnv("columbia", mode="eval", params=policy.env_params)
    obs, _ = env.reset(seed=0)
    first = policy.act(obs)
    again = policy.act(obs)
    policy.reset()
    after_reset = policy.act(obs)
    assert first.dtype == np.float32 and first.shape == (2,)
    assert np.array_equal(first, after_reset)
    # The second call filters from the first's state: another action for the same scan.
    assert not np.array_equal(first, again)


def test_env_params_are_the_runs_evaluation_environment():
    policy = Policy.load(DREAMER)
    params = policy.env_params
    # A run from before the calibration reads back as the first simulator.
    assert params["vehicle"]["preset"] == "f1tenth_gym"
    assert params["walls"] == "raster"
    assert params["eval_time_limit"] == 40.0
    # A copy: changing it changes nothing in the policy.
    params["eval_time_limit"] = 1.0
    assert policy.env_params["eval_time_limit"] == 40.0


def test_an_infinite_range_reads_as_the_lidar_range():
    policy = Policy.load(PPO)
    env = LidarRacingEnv("austria", mode="eval", params=policy.env_params)
    obs, _ = env.reset(seed=0)
    range_max = policy.env_params["lidar"]["range_max"]
    far = obs.copy()
    far[:10] = range_max
    inf = obs.copy()
    inf[:10] = np.inf
    assert np.array_equal(policy.act(far), policy.act(inf))


def test_bad_input_is_refused_by_name():
    policy = Policy.load(PPO)
    n = policy.env_params["lidar"]["n_rays"]
    with pytest.raises(ValueError, match=rf"scan: 10 ranges, the policy's LiDAR has {n}"):
        policy.act(np.ones(10, dtype=np.float32))
    scan = np.ones(n, dtype=np.float32)
    scan[7] = np.nan
    with pytest.raises(ValueError, match=r"scan\[7\] = NaN"):
        policy.act(scan)
    scan[7] = -1.0
    with pytest.raises(ValueError, match=r"scan\[7\] = -1"):
        policy.act(scan)
    with pytest.raises(ValueError, match="1-D array"):
        policy.act(np.ones((2, n)))
    # A float64 scan is converted, not refused.
    assert policy.act(np.ones(n)).shape == (2,)
    with pytest.raises(ValueError, match="model-free policy acts with its mean"):
        Policy.load(PPO, action="best_of_100")
    with pytest.raises(ValueError, match="expected one of \"best_of_100\", \"mean\""):
        Policy.load(DREAMER, action="median")
    with pytest.raises(ValueError, match="no such file or directory"):
        Policy.load(ROOT / "no-such-policy")
    with pytest.raises(ValueError, match="no checkpoint at"):
        Policy.load(DATA)


def test_the_package_exports_policy():
    assert lidar_racing.Policy is Policy
    assert "Policy" in lidar_racing.__all__
