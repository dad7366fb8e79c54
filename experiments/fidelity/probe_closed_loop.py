"""Closed-loop commands as open-loop probes: what drivers really send, replayed on the floor.

    python experiments/fidelity/probe_closed_loop.py --policy runs/learn-check/checkpoints \
        --out experiments/fidelity/data/racecar_gym_closed_loop.json

The step and sine probes of `probe_racecar_gym.py` excite the car one input at a time. A driver
in closed loop sends something else: a motor that dips in the corners and a steering that
changes sign every few steps. This records, in racecar_gym on Columbia, 20 s of the commands of
follow-the-gap (`ftg_compare.py`'s) and, with `--policy`, of a trained policy
(`lidar_racing.Policy`, at its own action repeat), both at 0.01 s in racecar_gym's convention.
Then it plays each command sequence open-loop on Austria's floor without walls, from rest, and
logs the car as `probe_racecar_gym.py` does, into a file of the same format. `cargo xtask fidelity
responses --closed-loop` replays the same commands in racing-sim.
"""

import argparse
import json

import numpy as np
import pybullet as p

from ftg_compare import ACTION_REPEAT, follow_the_gap
from probe_racecar_gym import DT, make_env, run_probe

SECONDS = 20.0


def record_commands(track, act, action_repeat):
    """The (motor, steering) racecar_gym receives at each 0.01 s step while `act(scan)` drives
    from the grid; `act` sees the scan in ROS order and returns `[motor, steering left]`."""
    env = make_env(track)
    obs = env.reset(mode="grid")
    commands = []
    action = (0.0, 0.0)
    for k in range(int(round(SECONDS / DT))):
        if k % action_repeat == 0:
            a = act(np.asarray(obs["lidar"][::-1], dtype=np.float32))
            action = (float(a[0]), -float(a[1]))
        commands.append(action)
        obs, _, _, info = env.step({"motor": np.array([action[0]]), "steering": np.array([action[1]])})
        if info["wall_collision"]:
            break
    p.disconnect()
    return commands


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--policy", default=None, help="a run directory, checkpoint or policy/ folder")
    ap.add_argument("--track", default="columbia")
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    drivers = {"closed_ftg": (lambda scan: follow_the_gap(scan), ACTION_REPEAT)}
    if args.policy:
        import lidar_racing

        policy = lidar_racing.Policy.load(args.policy)
        if policy.env_params["lidar"]["layout"] != "ros":
            raise SystemExit("--policy: a ROS-layout run is expected (the scan is reversed for it)")
        policy.reset()
        drivers["closed_policy"] = (policy.act, policy.env_params["action_repeat"])
    sequences = {name: record_commands(args.track, act, repeat) for name, (act, repeat) in drivers.items()}
    env = make_env("austria")
    p.removeBody(env.scenario.world._objects["walls"])
    result = {"source": f"racecar_gym icra22 (PyBullet {p.getAPIVersion()}): commands recorded in closed "
                        f"loop on {args.track}, replayed on Austria's floor without walls",
              "dt": DT, "probes": {}}
    for name, commands in sequences.items():
        command = lambda t, c=commands: c[min(int(round(t / DT)), len(c) - 1)]
        log = run_probe(env, (len(commands) - 1) * DT, command, (0.0, 0.0, 0.0))
        result["probes"][name] = log
        speed = np.hypot(log["vx"], log["vy"])
        print(f"{name:16s} {len(commands) * DT:5.2f} s of commands, mean speed {speed.mean():.3f} m/s")
    with open(args.out, "w") as f:
        json.dump(result, f)


if __name__ == "__main__":
    main()
