"""A policy trained in racing-sim, driven in racecar_gym (PyBullet) through lidar_racing.Policy.

    python experiments/fidelity/policy_transfer.py \
        --policy proposed-columbia=runs/learn-check/checkpoints --tracks columbia \
        --episodes 3 --out experiments/fidelity/data/transfer.json

Each policy runs three ways, 40 s from the grid, stopping at the first wall contact (a crash,
as racing-sim's evaluation ends it):

- `racing_sim`: racing-sim's evaluation protocol (its own grid slot, the run's parameters);
- `racing_sim_rg_start`: the same from racecar_gym's grid pose (icra22's
  `AutomaticGridStrategy`), so that the two simulators start alike;
- `racecar_gym`: PyBullet from that pose. The scan goes to the policy in the run's layout (a
  ROS-order run gets racecar_gym's scan reversed; a `racecar_gym`-layout run gets it as it is),
  the steering is negated (racecar_gym's +1 turns right), and each action is held for the run's
  `action_repeat` steps of 0.01 s (`--action-repeat` overrides it; racing_dreamer's agents used 4).

Progress is unwrapped in racecar_gym as in `ftg_compare.py` and the figure is its maximum.
Run from the racecar_gym checkout (for `scenarios/`) inside the fidelity venv.
"""

import argparse
import json

import numpy as np

EPISODE_S = 40.0


def racecar_gym_episodes(policy, track, episodes, action_repeat):
    import racecar_gym  # noqa: F401
    import pybullet
    from racecar_gym.envs.scenarios import SingleAgentScenario
    from racecar_gym.envs.single_agent_race import SingleAgentRaceEnv

    reverse = policy.env_params["lidar"]["layout"] == "ros"
    env = SingleAgentRaceEnv(SingleAgentScenario.from_spec(f"scenarios/{track}.yml", rendering=False))
    out = []
    for ep in range(episodes):
        np.random.seed(ep)
        obs = env.reset(mode="grid")
        (x, y, _), (_, _, yaw) = env.scenario.world.get_starting_position(env.scenario.agent, "grid")
        policy.reset()
        progress, best, last, crash, speeds = 0.0, 0.0, None, None, []
        action = np.zeros(2, dtype=np.float32)
        for k in range(int(round(EPISODE_S / 0.01))):
            if k % action_repeat == 0:
                scan = obs["lidar"][::-1] if reverse else obs["lidar"]
                action = policy.act(np.asarray(scan, dtype=np.float32))
            obs, _, _, info = env.step({"motor": np.array([action[0]]), "steering": np.array([-action[1]])})
            if last is not None:
                delta = info["progress"] - last
                progress += delta - round(delta)  # a jump of about one is the finish line
            last = info["progress"]
            best = max(best, progress)
            speeds.append(float(np.linalg.norm(info["velocity"][:2])))
            if info["wall_collision"]:
                crash = round((k + 1) * 0.01, 2)
                break
        out.append({"seed": ep, "progress": round(best, 4), "collision": crash is not None,
                    "crash_time": crash, "mean_speed": round(float(np.mean(speeds)), 3),
                    "start": [round(x, 3), round(y, 3), round(yaw, 3)]})
    pybullet.disconnect()
    return out


def racing_sim_episodes(policy, track, episodes, start=None, action_repeat=None):
    import lidar_racing

    params = policy.env_params
    if action_repeat is not None:
        params["action_repeat"] = action_repeat
    env = lidar_racing.LidarRacingEnv(track, mode="eval", params=params)
    out = []
    for ep in range(episodes):
        options = None if start is None else {"start_pose": tuple(start)}
        obs, info = env.reset(seed=ep, options=options)
        policy.reset()
        speeds = []
        while True:
            obs, _, terminated, truncated, info = env.step(policy.act(obs))
            speeds.append(info["speed"])
            if terminated or truncated:
                break
        collision = bool(terminated and info["collision"])
        out.append({"seed": ep, "progress": round(info["best_lap_progress"], 4), "collision": collision,
                    "crash_time": round(info["time"], 2) if collision else None,
                    "mean_speed": round(float(np.mean(speeds)), 3)})
    return out


def summary(episodes):
    p = [e["progress"] for e in episodes]
    return {"progress": round(float(np.mean(p)), 4), "min": min(p), "max": max(p),
            "crashes": sum(e["collision"] for e in episodes), "episodes": len(episodes)}


def main():
    import lidar_racing

    ap = argparse.ArgumentParser()
    ap.add_argument("--policy", action="append", required=True, metavar="NAME=PATH",
                    help="a label and a run directory, checkpoint or policy/ folder (repeatable)")
    ap.add_argument("--tracks", default="austria,columbia")
    ap.add_argument("--episodes", type=int, default=3)
    ap.add_argument("--action-repeat", type=int, default=None)
    ap.add_argument("--action", default="mean", choices=["mean", "best_of_100"])
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    result = {"protocol": "grid start, 40 s, stop at the first wall contact", "policies": {}}
    for spec in args.policy:
        name, _, path = spec.partition("=")
        if not path:
            raise SystemExit(f"--policy {spec!r}: expected NAME=PATH")
        policy = lidar_racing.Policy.load(path, action=args.action)
        repeat = args.action_repeat or policy.env_params["action_repeat"]
        row = {"path": path, "action": args.action, "action_repeat": repeat, "tracks": {}}
        for track in args.tracks.split(","):
            rg = racecar_gym_episodes(policy, track, args.episodes, repeat)
            runs = {
                "racing_sim": racing_sim_episodes(policy, track, args.episodes, action_repeat=repeat),
                "racing_sim_rg_start": racing_sim_episodes(policy, track, args.episodes, rg[0]["start"], repeat),
                "racecar_gym": rg,
            }
            row["tracks"][track] = {k: {"episodes": v, "summary": summary(v)} for k, v in runs.items()}
            for sim, r in row["tracks"][track].items():
                s = r["summary"]
                print(f"{name:24s} {track:14s} {sim:20s} progress {s['progress']:.3f} "
                      f"(min {s['min']:.3f}, max {s['max']:.3f}) crashes {s['crashes']}/{s['episodes']}")
        result["policies"][name] = row
    with open(args.out, "w") as f:
        json.dump(result, f, indent=1)


if __name__ == "__main__":
    main()
