"""Steps per second of lidar_racing from Python: one env (as gym.make returns it, and bare) and
the native vector env, with a 1080-ray scan every step.

    python crates/racing-sim-py/examples/bench.py [--track columbia] [--start X Y YAW]
        [--action-repeat 3] [--single-only] [--rounds 5] [--steps 4000]

A smoothed farthest-ray driver (numpy; on Columbia it drives whole 40 s episodes without a
crash, as follow-the-gap does in `cargo xtask bench sim --track columbia`) chooses the actions;
only `step` is timed (the driver's time is printed apart), as the xtask times only
`RacingEnv::step`. Episodes run in mode "eval" (pole position, 40 s) and restart when they end;
figures are medians over the rounds.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time

import gymnasium as gym
import numpy as np

import lidar_racing


def farthest_ray(scan: np.ndarray, fov: float = np.radians(270.0), width: int = 80) -> np.ndarray:
    """Steer towards the middle of the farthest `width`-ray window within ±90° (ranges capped
    at 6 m), at half throttle."""
    n = scan.shape[-1]
    c = np.cumsum(np.minimum(scan, 6.0), axis=-1)
    mean = (c[..., width:] - c[..., :-width]) / width
    lo, hi = n // 6, n - n // 6 - width
    i = np.argmax(mean[..., lo:hi], axis=-1) + lo + width // 2
    angle = -fov / 2 + i * fov / (n - 1)
    steer = np.clip(angle / 0.4189, -1.0, 1.0)
    return np.stack([np.full_like(steer, 0.5), steer], axis=-1).astype(np.float32)


def single(env: gym.Env, rounds: int, steps: int) -> dict:
    """Wall-clock and CPU-time rates of `env.step`: on a loaded machine the CPU time (this
    thread's only) is the steadier figure."""
    obs, _ = env.reset(seed=0)
    rates, cpu_rates, policy_s, episodes = [], [], 0.0, 0
    for _ in range(rounds):
        timed = cpu = 0.0
        for _ in range(steps):
            t0 = time.perf_counter()
            action = farthest_ray(obs)
            t1, c1 = time.perf_counter(), time.thread_time()
            obs, _, terminated, truncated, _ = env.step(action)
            cpu += time.thread_time() - c1
            timed += time.perf_counter() - t1
            policy_s += t1 - t0
            if terminated or truncated:
                episodes += 1
                obs, _ = env.reset()
        rates.append(steps / timed)
        cpu_rates.append(steps / cpu)
    return {
        "steps_per_s": statistics.median(rates),
        "steps_per_cpu_s": statistics.median(cpu_rates),
        "policy_us": 1e6 * policy_s / (rounds * steps),
        "episodes": episodes,
    }


def vector(n: int, threads: int, kwargs: dict, rounds: int, steps: int) -> dict:
    envs = lidar_racing.LidarRacingVectorEnv(n, mode="eval", num_threads=threads, **kwargs)
    obs, _ = envs.reset(seed=0)
    rates, cpu_rates, ends = [], [], 0
    per_round = max(1, steps // n)
    for _ in range(rounds):
        timed = cpu = 0.0
        for _ in range(per_round):
            action = farthest_ray(obs)
            t, c = time.perf_counter(), time.process_time()
            obs, _, terminated, truncated, _ = envs.step(action)
            cpu += time.process_time() - c
            timed += time.perf_counter() - t
            ends += int(terminated.sum() + truncated.sum())
        rates.append(n * per_round / timed)
        cpu_rates.append(n * per_round / cpu)
    envs.close()
    return {
        "envs": n,
        "threads": threads,
        "steps_per_s": statistics.median(rates),
        # All threads' CPU time: steps per core-second.
        "steps_per_cpu_s": statistics.median(cpu_rates),
        "episodes": ends,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--track", default="columbia")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--steps", type=int, default=4000)
    parser.add_argument("--start", type=float, nargs=3, help="start line of a ROS map track")
    parser.add_argument("--action-repeat", type=int, default=3, help="physics steps per agent step")
    parser.add_argument("--single-only", action="store_true", help="skip the vector env")
    args = parser.parse_args()
    kwargs = {"track": args.track, "params": {"action_repeat": args.action_repeat}}
    if args.start:
        kwargs["track"] = lidar_racing.load_track(args.track, start=args.start)
    result = {"load_average": os.getloadavg(), "cores": os.cpu_count(), "args": vars(args)}
    made = gym.make("LidarRacing-v0", mode="eval", **kwargs)
    result["gym.make"] = single(made, args.rounds, args.steps)
    bare = lidar_racing.LidarRacingEnv(mode="eval", **kwargs)
    result["LidarRacingEnv"] = single(bare, args.rounds, args.steps)
    if not args.single_only:
        result["vector"] = [
            vector(n, threads, kwargs, args.rounds, args.steps)
            for n in (8, 32)
            for threads in (1, 2)
        ]
    result["load_average_after"] = os.getloadavg()
    print(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
