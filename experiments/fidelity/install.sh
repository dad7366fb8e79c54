#!/usr/bin/env bash
# The fidelity harness: racecar_gym (PyBullet) from its repository source and the registry, in a
# venv beside this simulator's own Python package, so that one Python process drives both.
#
#   bash experiments/fidelity/install.sh            # then: bash experiments/fidelity/report.sh
#
# Not part of CI: PyBullet runs racecar_gym at ~100 agent steps/s, and the report takes minutes.
#
# Environment:
#   FIDELITY_DIR      where the venv and the racecar_gym checkout go (default target/fidelity)
#   RACECAR_GYM_SRC   a clone of github.com/axelbr/racecar_gym (default: cloned from GitHub), or a
#                     plain folder holding its icra22 tree (copied as it is)
#   TRACK_ZIPS        a folder holding <track>/racecar_gym/<track>.zip, the track packages
#                     (default ../shared/tracks if it exists; otherwise racecar_gym downloads
#                     them from its tracks-v1.0.0 release on first use)
#   PYTHON            the interpreter (CPython 3.11 tested; default python3)
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
work="${FIDELITY_DIR:-$root/target/fidelity}"
python="${PYTHON:-python3}"
venv="$work/venv"
src="$work/racecar_gym"
# racing_dreamer pins racecar_gym's `icra22` branch; this is its head.
commit=6197463

mkdir -p "$work"
[ -x "$venv/bin/python" ] || "$python" -m venv "$venv"
# racecar_gym's own pins (pybullet 3.1.7, numpy 1.18, gym 0.18) have no Python 3.11 wheels. These
# are the nearest that do; numpy stays below 1.24, where np.float/np.int/np.object (used by
# racecar_gym's sensors) still exist.
"$venv/bin/pip" install --quiet --disable-pip-version-check \
    pybullet==3.2.7 numpy==1.23.5 gym==0.26.2 nptyping==1.4.4 yamldataclassconfig==1.5.0 \
    scipy==1.15.3 matplotlib==3.7.5 pyyaml maturin==1.16.0 gymnasium

origin="${RACECAR_GYM_SRC:-https://github.com/axelbr/racecar_gym}"
if [ -d "$origin" ] && [ ! -e "$origin/.git" ] && [ ! -e "$origin/HEAD" ]; then
    rm -rf "$src" && cp -r "$origin" "$src"
else
    [ -d "$src/.git" ] || git clone --quiet "$origin" "$src"
    git -C "$src" checkout --quiet --force "$commit"
fi

# The patches, applied to the checkout (`git -C target/fidelity/racecar_gym diff` shows them):
# 1. Python 3.11 refuses a dataclass instance as a field default.
sed -i 's/vehicle: VehicleSpec = VehicleSpec()/vehicle: VehicleSpec = field(default_factory=VehicleSpec)/;
        s/task: TaskSpec = TaskSpec()/task: TaskSpec = field(default_factory=TaskSpec)/' \
    "$src/racecar_gym/envs/specs.py"
# 2. `import racecar_gym` registers every scenario and so downloads every track; keep the
#    scenarios of the tracks that are installed below.
mkdir -p "$src/models/scenes"
zips="${TRACK_ZIPS:-$root/../shared/tracks}"
for track in austria columbia treitlstrasse treitlstrasse_v2; do
    zip="$zips/$track/racecar_gym/$track.zip"
    if [ -f "$zip" ] && [ ! -d "$src/models/scenes/$track" ]; then
        "$venv/bin/python" -c "import zipfile,sys; zipfile.ZipFile(sys.argv[1]).extractall(sys.argv[2])" \
            "$zip" "$src/models/scenes"
    fi
done
for scenario in "$src"/scenarios/*.yml; do
    track="$(basename "$scenario" .yml)"
    case "$track" in
        austria|columbia|treitlstrasse|treitlstrasse_v2) ;;
        *) rm -f "$scenario" ;;
    esac
done

# This simulator's Python package, from this checkout.
"$venv/bin/maturin" build --quiet --release --manifest-path "$root/crates/racing-sim-py/Cargo.toml" \
    --out "$work/wheels" --interpreter "$venv/bin/python"
"$venv/bin/pip" install --quiet --disable-pip-version-check --no-deps --force-reinstall \
    "$work"/wheels/lidar_racing-*.whl

if [ -d "$src/.git" ]; then
    version="$(git -C "$src" rev-parse --short HEAD)"
else
    version="copied from $origin"
fi
echo "installed: $venv (racecar_gym $version at $src, lidar_racing)"
