"""One follow-the-gap function drives racecar_gym (PyBullet) and racing-sim (lidar_racing).

    python experiments/fidelity/ftg_compare.py --tracks austria,columbia,treitlstrasse \
        --episodes 3 --out experiments/fidelity/data/ftg.json

Both run racing_dreamer's protocol: racecar_gym's grid start, 40 s, action repeat 4 (25 Hz), no
termination on wall contact (racecar_gym's scenario files), so that contacts are counted and the
lap goes on. On `icra22` a single car's grid start is not `starts.npz`'s pole position but
`AutomaticGridStrategy`'s pose (0.5 m ahead of the widest point near the line, 0.4 m left of it);
racing-sim starts from that same pose. Progress is unwrapped in both (racecar_gym's own
`lap + progress` reads 1.0 when the car backs over the line), and the figure is its maximum. The driver sees a scan in ROS order (right to left) and returns `[motor, steering]`
with steering positive to the left; the racecar_gym adapter reverses its scan (its rays run from
the left, clockwise) and negates the steering (its +1 turns right). Run from the racecar_gym
checkout (for `scenarios/`) inside the fidelity venv, which has both simulators.
"""

import argparse
import json
import math

import numpy as np

FOV = 4.71
ACTION_REPEAT = 4
EPISODE_S = 40.0


def follow_the_gap(scan, max_steer=1.0):
    """Classic follow-the-gap: clear a bubble round the nearest return, steer at the middle of the
    widest gap deeper than 1.5 m, slow down as the steering grows."""
    r = np.clip(np.asarray(scan, dtype=np.float64), 0.0, 10.0)
    n = len(r)
    angles = -FOV / 2 + np.arange(n) * FOV / (n - 1)
    # Only the front 180 degrees.
    front = np.abs(angles) <= math.pi / 2
    r = np.where(front, r, 0.0)
    nearest = np.argmin(np.where(front, r, np.inf))
    bubble = int(0.35 / max(r[nearest], 0.1) / (FOV / (n - 1)))
    r[max(0, nearest - bubble): nearest + bubble + 1] = 0.0
    free = r > 1.5
    best, best_len, start = None, 0, None
    for i, f in enumerate(np.append(free, False)):
        if f and start is None:
            start = i
        elif not f and start is not None:
            if i - start > best_len:
                best, best_len = (start, i - 1), i - start
            start = None
    if best is None:
        return [0.2, 0.0]
    target = angles[(best[0] + best[1]) // 2]
    steering = float(np.clip(target / 0.4, -1.0, 1.0))
    motor = float(np.clip(1.0 - 0.7 * abs(steering), 0.2, 1.0))
    return [motor, steering * max_steer]


def run_racecar_gym(track, episodes):
    import racecar_gym  # noqa: F401  (registers nothing we use; keeps its import side effects)
    from racecar_gym.envs.scenarios import SingleAgentScenario
    from racecar_gym.envs.single_agent_race import SingleAgentRaceEnv

    import pybullet

    env = SingleAgentRaceEnv(SingleAgentScenario.from_spec(f"scenarios/{track}.yml", rendering=False))
    out = []
    for ep in range(episodes):
        np.random.seed(ep)
        obs = env.reset(mode="grid")
        (x, y, _), (_, _, yaw) = env.scenario.world.get_starting_position(env.scenario.agent, "grid")
        best, contacts, first_contact, touching, t = 0.0, 0, None, False, 0.0
        progress, last = 0.0, None
        action = [0.0, 0.0]
        steps = int(round(EPISODE_S / 0.01))
        for k in range(steps):
            if k % ACTION_REPEAT == 0:
                action = follow_the_gap(obs["lidar"][::-1])
            obs, _, _, info = env.step({"motor": np.array([action[0]]), "steering": np.array([-action[1]])})
            t = (k + 1) * 0.01
            if last is not None:
                delta = info["progress"] - last
                progress += delta - round(delta)  # a jump of about one is the finish line
            last = info["progress"]
            best = max(best, progress)
            if info["wall_collision"] and not touching:
                contacts += 1
                if first_contact is None:
                    first_contact = (round(t, 2), round(progress, 4))
            touching = info["wall_collision"]
        out.append({"laps": round(best, 4), "contacts": contacts, "first_contact": first_contact,
                     "start": [round(x, 3), round(y, 3), round(yaw, 3)]})
    # racecar_gym's world talks to PyBullet's default client: the next track needs a fresh one.
    pybullet.disconnect()
    return out


def run_racing_sim(track, episodes, start):
    import lidar_racing

    env = lidar_racing.LidarRacingEnv(track, mode="eval", params={
        "action_repeat": ACTION_REPEAT,
        "reward": {"terminate_on_collision": False},
    })
    out = []
    for ep in range(episodes):
        obs, info = env.reset(seed=ep, options={"start_pose": tuple(start)})
        contacts, first_contact, touching = 0, None, False
        while True:
            obs, _, terminated, truncated, info = env.step(follow_the_gap(obs))
            if info["collision"] and not touching:
                contacts += 1
                if first_contact is None:
                    first_contact = (round(info["time"], 2), round(info["lap_progress"], 4))
            touching = info["collision"]
            if terminated or truncated:
                break
        out.append({"laps": round(info["best_lap_progress"], 4), "contacts": contacts,
                    "first_contact": first_contact})
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--tracks", default="austria,columbia,treitlstrasse")
    ap.add_argument("--episodes", type=int, default=3)
    ap.add_argument("--out", required=True)
    ap.add_argument("--racecar-gym-only", action="store_true")
    args = ap.parse_args()
    result = {"protocol": "grid start, 40 s, action repeat 4, no termination on contact", "tracks": {}}
    for track in args.tracks.split(","):
        row = {}
        row["racecar_gym"] = run_racecar_gym(track, args.episodes)
        if not args.racecar_gym_only:
            row["racing_sim"] = run_racing_sim(track, args.episodes, row["racecar_gym"][0]["start"])
        result["tracks"][track] = row
        for sim, eps in row.items():
            laps = [e["laps"] for e in eps]
            print(f"{track:14s} {sim:12s} laps {np.mean(laps):.3f} (min {min(laps):.3f}) contacts "
                  f"{[e['contacts'] for e in eps]} first {[e['first_contact'] for e in eps]}")
    with open(args.out, "w") as f:
        json.dump(result, f, indent=1)


if __name__ == "__main__":
    main()
