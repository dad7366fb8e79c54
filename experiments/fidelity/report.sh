#!/usr/bin/env bash
# The fidelity report: racecar_gym's responses, scans and follow-the-gap runs recorded in PyBullet
# (experiments/fidelity/data/), then racing-sim measured against them, into one Markdown file.
#
#   bash experiments/fidelity/install.sh       # once
#   bash experiments/fidelity/report.sh        # records anew (~10 min), writes target/fidelity/report.md
#   bash experiments/fidelity/report.sh --reuse   # the committed recordings, racing-sim's side only
#
#   FIDELITY_POLICY=runs/learn-check bash experiments/fidelity/report.sh   # with a policy's commands
#
# The recordings are deterministic up to PyBullet's build; `git diff experiments/fidelity/data`
# shows whether a new recording moved.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
work="${FIDELITY_DIR:-$root/target/fidelity}"
python="$work/venv/bin/python"
data="$here/data"
report="$work/report.md"
reuse=false
[ "${1:-}" = "--reuse" ] && reuse=true

if ! $reuse; then
    [ -x "$python" ] || { echo "report.sh: run experiments/fidelity/install.sh first" >&2; exit 1; }
    cd "$work/racecar_gym"
    export PYTHONPATH=.
    "$python" "$here/probe_racecar_gym.py" --out "$data/racecar_gym_responses.json"
    for track in austria columbia treitlstrasse treitlstrasse_v2; do
        "$python" "$here/probe_scans.py" --track "$track" --out "$data/scans_$track"
    done
    "$python" "$here/ftg_compare.py" --episodes 2 --out "$data/ftg.json"
    # FIDELITY_POLICY (a run directory, checkpoint or policy/ folder) adds a trained policy's
    # commands to follow-the-gap's.
    closed_args=()
    [ -n "${FIDELITY_POLICY:-}" ] && closed_args=(--policy "$FIDELITY_POLICY")
    "$python" "$here/probe_closed_loop.py" "${closed_args[@]}" --out "$data/racecar_gym_closed_loop.json"
    cd "$root"
fi

mkdir -p "$work"
{
    echo "# racing-sim against racecar_gym"
    echo
    echo "Made by \`experiments/fidelity/report.sh\` at $(git -C "$root" rev-parse --short HEAD) on $(date -u +%F)."
    echo "See docs/fidelity.md for what each figure means and the targets."
    echo
    echo "## Step responses"
    cargo run --quiet --release -p xtask -- fidelity responses
    echo
    echo "## Closed-loop commands, replayed open-loop"
    cargo run --quiet --release -p xtask -- fidelity closed-loop
    echo
    echo "## Scans at racecar_gym's poses"
    echo
    cargo run --quiet --release -p xtask -- fidelity scans
    echo
    echo "## Follow-the-gap in both simulators"
    echo
    python3 - "$data/ftg.json" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
print(f"Protocol: {d['protocol']}.\n")
print("| track | simulator | laps per episode | contacts | first contact (s, progress) |")
print("|---|---|---|---|---|")
for track, sims in d["tracks"].items():
    for sim, eps in sims.items():
        laps = " / ".join(f"{e['laps']:.3f}" for e in eps)
        contacts = " / ".join(str(e["contacts"]) for e in eps)
        first = " / ".join("none" if e["first_contact"] is None else f"{e['first_contact'][0]:.2f}, {e['first_contact'][1]:.3f}" for e in eps)
        print(f"| {track} | {sim} | {laps} | {contacts} | {first} |")
PY
    echo
    echo "## Learned policies in both simulators"
    echo
    python3 - "$data" <<'PY'
import glob, json, os, sys
print("Made by `policy_transfer.py`; share = racecar_gym's progress over racing-sim's own evaluation.\n")
print("| file | policy | track | repeat | racing-sim | racing-sim, racecar_gym's start | racecar_gym | share |")
print("|---|---|---|---|---|---|---|---|")
for path in sorted(glob.glob(os.path.join(sys.argv[1], "transfer_*.json"))):
    d = json.load(open(path))
    for name, p in d["policies"].items():
        for track, sims in p["tracks"].items():
            cell = lambda s: f"{s['progress']:.3f} ({s['crashes']}/{s['episodes']})"
            rs, rg = sims["racing_sim"]["summary"], sims["racecar_gym"]["summary"]
            share = f"{100 * rg['progress'] / rs['progress']:.0f} %" if rs["progress"] > 0 else "–"
            print(f"| {os.path.basename(path)} | {name} | {track} | {p['action_repeat']} | {cell(rs)} | "
                  f"{cell(sims['racing_sim_rg_start']['summary'])} | {cell(rg)} | {share} |")
PY
} > "$report"
echo "wrote $report"
