"""Records racecar_gym's (PyBullet) vehicle responses for system identification.

Runs inside the fidelity venv (`experiments/fidelity/install.sh`), from the racecar_gym checkout:

    python experiments/fidelity/probe_racecar_gym.py --out experiments/fidelity/data/racecar_gym_responses.json

Every probe starts from rest on Austria's floor with the walls removed (the floor is a 50 m x 50 m
plane), drives an open-loop command sequence through racecar_gym's own actuators (`Motor`,
`SteeringWheel`) at its physics step of 0.01 s, and logs the base pose and velocity, the
steering-joint angles and the rear wheel speed at every step. The JSON holds one entry per probe:
its command schedule and the logged series, so that a fit can be rerun without PyBullet.
"""

import argparse
import json
import math

import numpy as np
import pybullet as p

from racecar_gym.envs.scenarios import SingleAgentScenario
from racecar_gym.envs.single_agent_race import SingleAgentRaceEnv

DT = 0.01


def make_env(track: str):
    env = SingleAgentRaceEnv(SingleAgentScenario.from_spec(f"scenarios/{track}.yml", rendering=False))
    env.reset(mode="grid")
    return env


def probes():
    """(name, duration s, command(t) -> (motor, steering), start (x, y, yaw))."""
    out = []
    centre = (0.0, 0.0, 0.0)
    # Straight-line probes are repeated from three places: the car bounces on its suspension and
    # the same command gives speeds a few per cent apart; the fit uses their mean.
    for rep in range(3):
        straight = (-22.0, -22.0 + 8.0 * rep, 0.0)
        for m in (0.005, 0.02, 0.05, 0.1, 0.25, 0.5, 0.75, 1.0):
            out.append((f"throttle_{m}_r{rep}", 5.0, lambda t, m=m: (m, 0.0), straight))
        for b in (-1.0, -0.5, -0.1):
            out.append((f"brake_{b}_r{rep}", 4.5, lambda t, b=b: (1.0 if t < 2.5 else b, 0.0), straight))
        out.append((f"coast_r{rep}", 5.5, lambda t: (1.0 if t < 2.5 else 0.0, 0.0), straight))
    for s in (1.0, -1.0, 0.5):
        out.append((f"lock_from_rest_{s}", 3.0, lambda t, s=s: (1.0, s), centre))
    # Full lock from rest at a crawl: does the car out-turn its geometry without hard traction?
    out.append(("lock_from_rest_m0.005", 3.0, lambda t: (0.005, 1.0), centre))
    for m in (0.005, 0.02, 0.25, 0.5, 1.0):
        for s in (0.25, 0.5, 1.0):
            out.append((f"steer_step_m{m}_s{s}", 5.0,
                        lambda t, m=m, s=s: (m, 0.0 if t < 2.5 else s), (-15.0, -15.0, 0.0)))
    for f in (0.5, 1.0, 2.0):
        out.append((f"sine_{f}hz", 4.5,
                    lambda t, f=f: (1.0, 0.0 if t < 1.5 else math.sin(2 * math.pi * f * (t - 1.5))),
                    (-22.0, -10.0, 0.0)))
    return out


def run_probe(env, duration, command, start):
    vehicle = env.scenario.agent._vehicle
    car = vehicle.id
    x0, y0, yaw0 = start
    p.resetBasePositionAndOrientation(car, (x0, y0, 0.05), p.getQuaternionFromEuler((0, 0, yaw0)))
    p.resetBaseVelocity(car, (0, 0, 0), (0, 0, 0))
    for j in range(p.getNumJoints(car)):
        p.resetJointState(car, j, 0.0, 0.0)
    # Let the suspension settle with zero commands, as the grid start does.
    for _ in range(50):
        vehicle.control({"motor": np.array([0.0]), "steering": np.array([0.0])})
        p.stepSimulation()
    log = {k: [] for k in ("t", "motor", "steering", "x", "y", "yaw", "vx", "vy", "yaw_rate", "steer_angle", "wheel_speed")}
    steps = int(round(duration / DT))
    for k in range(steps + 1):
        t = k * DT
        pos, orn = p.getBasePositionAndOrientation(car)
        lin, ang = p.getBaseVelocity(car)
        yaw = p.getEulerFromQuaternion(orn)[2]
        c, s = math.cos(yaw), math.sin(yaw)
        steer = 0.5 * (p.getJointState(car, 0)[0] + p.getJointState(car, 2)[0])
        wheel = p.getJointState(car, 8)[1]
        motor, steering = command(t)
        for key, v in (("t", t), ("motor", motor), ("steering", steering), ("x", pos[0]), ("y", pos[1]),
                       ("yaw", yaw), ("vx", c * lin[0] + s * lin[1]), ("vy", -s * lin[0] + c * lin[1]),
                       ("yaw_rate", ang[2]), ("steer_angle", steer), ("wheel_speed", wheel)):
            log[key].append(round(float(v), 6))
        vehicle.control({"motor": np.array([motor]), "steering": np.array([steering])})
        p.stepSimulation()
    return log


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    env = make_env("austria")
    p.removeBody(env.scenario.world._objects["walls"])
    result = {"source": "racecar_gym icra22 (PyBullet %s), Austria floor without walls" % p.getAPIVersion(),
              "dt": DT, "probes": {}}
    for name, duration, command, start in probes():
        result["probes"][name] = run_probe(env, duration, command, start)
        log = result["probes"][name]
        speed = [math.hypot(a, b) for a, b in zip(log["vx"], log["vy"])]
        print(f"{name:24s} speed at 0.5/1/2/3 s: " + " ".join(f"{speed[int(t / DT)]:.3f}" for t in (0.5, 1, 2, 3))
              + f"  yaw at 0.3 s {log['yaw'][30]:+.3f}")
    with open(args.out, "w") as f:
        json.dump(result, f)


if __name__ == "__main__":
    main()
