#!/usr/bin/env python3
"""Evaluation curves of `dreamer train` run directories, side by side, as a Markdown table.

    python3 experiments/results/dreamer/curves.py RUN_DIR [RUN_DIR ...] [--sim-steps-per-step 3]

For each run and evaluation: agent steps (simulator steps of 0.01 s in brackets: three per agent
step at our action repeat 3), wall minutes since the run started (the metrics line at or before
the evaluation), the best-of-100 progress / mean-action progress with their crash counts, and
the mean speed of the best-of-100 episodes. Then per run: peak, its step and wall time, the last
evaluation, and the fraction of evaluations after the peak that keep half of it.
"""
import json
import sys
from pathlib import Path


def load_jsonl(path):
    if not path.exists():
        return []
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def summary(evals):
    """progress, crashes, mean speed of one evaluation line."""
    eps = evals.get("episodes", [])
    crashes = sum(1 for e in eps if e.get("collision"))
    speed = sum(e["mean_speed"] for e in eps) / len(eps) if eps else float("nan")
    return evals["progress"], crashes, len(eps), speed


def wall_at(metrics, step):
    """Wall seconds of the last metrics line at or before `step` (None before the first)."""
    best = None
    for m in metrics:
        if m["step"] <= step:
            best = m["wall_s"]
    return best


def main(argv):
    sim = 3
    dirs = []
    it = iter(argv)
    for a in it:
        if a == "--sim-steps-per-step":
            sim = int(next(it))
        else:
            dirs.append(Path(a))
    if not dirs:
        sys.exit(__doc__)
    for d in dirs:
        evals = load_jsonl(d / "eval.jsonl")
        means = {e["step"]: e for e in load_jsonl(d / "eval_mean.jsonl")}
        metrics = load_jsonl(d / "metrics.jsonl")
        if not evals:
            print(f"{d}: no evaluations yet\n")
            continue
        print(f"### {d.name}\n")
        print("| agent steps (sim steps) | wall | best-of-100 / mean action (crashes) | mean speed |")
        print("|---|---|---|---|")
        rows = []
        for e in evals:
            p, c, n, v = summary(e)
            m = means.get(e["step"])
            mtxt = ""
            if m is not None:
                mp, mc, mn, _ = summary(m)
                mtxt = f" / {mp:.3f}"
                crash = f"{c}/{n}" if c == mc else f"{c}/{n}, {mc}/{mn}"
            else:
                crash = f"{c}/{n}"
            w = wall_at(metrics, e["step"])
            wtxt = f"{w / 60:.0f} min" if w is not None else "–"
            print(f"| {e['step']:,} ({e['step'] * sim:,}) | {wtxt} | {p:.3f}{mtxt} ({crash}) | {v:.2f} m/s |")
            rows.append((e["step"], p, w))
        peak = max(rows, key=lambda r: r[1])
        after = [r for r in rows if r[0] > peak[0]]
        kept = sum(1 for r in after if r[1] >= 0.5 * peak[1])
        wtxt = f"{peak[2] / 60:.0f} min" if peak[2] is not None else "–"
        print(
            f"\npeak {peak[1]:.3f} at {peak[0]:,} agent steps ({peak[0] * sim:,} sim steps, {wtxt}); "
            f"last {rows[-1][1]:.3f} at {rows[-1][0]:,}; "
            f"{kept} of {len(after)} later evaluations keep half the peak; "
            f"{metrics[-1]['train_steps'] if metrics else 0:,} updates, {metrics[-1]['step'] if metrics else 0:,} agent steps logged\n"
        )


if __name__ == "__main__":
    main(sys.argv[1:])
