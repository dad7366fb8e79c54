"""Records racecar_gym's LiDAR scans at fixed poses, for the scan comparison.

Runs inside the fidelity venv (`experiments/fidelity/install.sh`), from the racecar_gym checkout:

    python experiments/fidelity/probe_scans.py --track austria --poses 200 --seed 0 \
        --out experiments/fidelity/data/scans_austria

Poses come from racecar_gym's own random start sampler (`mode='random'`: a drivable pixel with a
normalised distance to the walls above 0.5, heading up the progress map), plus as many again
placed towards a wall (a random heading, a drivable pixel 0.15-0.5 m from it). For each pose the
car is teleported and its `Lidar` sensor (the wrapped one, without its 25 Hz hold and with its
±3 % noise off) casts one scan. Writes `<out>.json` (the laser link's world pose per scan, the
sensor's settings, the branch) and `<out>.u16` (ranges in millimetres, little-endian, one row of
1080 per pose).
"""

import argparse
import json
import math

import numpy as np
import pybullet as p

from racecar_gym.envs.scenarios import SingleAgentScenario
from racecar_gym.envs.single_agent_race import SingleAgentRaceEnv

LASER_LINK = 4


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--track", required=True)
    ap.add_argument("--poses", type=int, default=200)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    np.random.seed(args.seed)
    env = SingleAgentRaceEnv(SingleAgentScenario.from_spec(f"scenarios/{args.track}.yml", rendering=False))
    env.reset(mode="grid")
    world = env.scenario.world
    vehicle = env.scenario.agent._vehicle
    car = vehicle.id
    lidar = next(s for s in vehicle.sensors if s.type == "lidar")._sensor
    lidar._config.accuracy = 0.0
    obstacle = world._maps["obstacle"]
    occupancy = world._maps["occupancy"]
    near_wall = np.argwhere(occupancy.map & (obstacle.map > 0.0) & (obstacle.map < 0.25))
    poses, rows = [], []
    for k in range(args.poses):
        if k % 2 == 0:
            (x, y, _), (_, _, yaw) = world.get_starting_position(env.scenario.agent, "random")
        else:
            row, col = near_wall[np.random.randint(len(near_wall))]
            x, y = obstacle.to_meter(row, col)
            yaw = np.random.uniform(-math.pi, math.pi)
        p.resetBasePositionAndOrientation(car, (x, y, 0.05), p.getQuaternionFromEuler((0, 0, yaw)))
        p.resetBaseVelocity(car, (0, 0, 0), (0, 0, 0))
        p.stepSimulation()  # contact-free teleport: one step puts the links where the base is
        p.resetBasePositionAndOrientation(car, (x, y, 0.05), p.getQuaternionFromEuler((0, 0, yaw)))
        pos, orn = p.getLinkState(car, LASER_LINK, computeForwardKinematics=True)[4:6]
        laser_yaw = p.getEulerFromQuaternion(orn)[2]
        scan = np.asarray(lidar.observe(), dtype=np.float64)
        poses.append([round(pos[0], 5), round(pos[1], 5), round(laser_yaw, 6), round(pos[2], 4)])
        rows.append(np.clip(np.round(scan * 1000.0), 0, 65535).astype("<u2"))
    cfg = lidar._config
    meta = {
        "source": "racecar_gym icra22 Lidar, noise off",
        "track": args.track,
        "rays": cfg.rays, "angle_start": cfg.angle_start, "angle": cfg.angle,
        "min_range": cfg.min_range, "range": cfg.range,
        "poses": poses,
        "columns": "laser x, y (m), yaw (rad), z (m)",
    }
    with open(args.out + ".json", "w") as f:
        json.dump(meta, f)
    np.stack(rows).tofile(args.out + ".u16")
    print(f"{args.track}: {len(poses)} scans, median range {np.median(np.stack(rows)) / 1000:.2f} m")


if __name__ == "__main__":
    main()
