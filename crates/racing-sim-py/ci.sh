#!/usr/bin/env bash
# The Python package's CI: a venv with the pinned tools (tests/requirements.txt), the package
# built in release mode and installed from its wheel, then its pytest suite.
#
# Needs only the Rust toolchain and CPython >= 3.10 with venv and pip (PYTHON picks the
# interpreter, default python3). Everything it writes goes under the workspace's target/
# (target/racing-sim-py-ci/: the venv and the wheel); the cargo build shares target/release
# with `cargo build --release`/`cargo xtask`, so after those only this crate compiles.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
work="$root/target/racing-sim-py-ci"
venv="$work/venv"
python="${PYTHON:-python3}"

"$python" -c 'import sys; sys.exit(sys.version_info < (3, 10))' ||
    { echo "ci.sh: $python is older than Python 3.10" >&2; exit 1; }
if [ ! -x "$venv/bin/python" ]; then
    "$python" -m venv "$venv"
fi
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check -r "$here/tests/requirements.txt"

rm -rf "$work/wheels"
"$venv/bin/maturin" build --quiet --release --manifest-path "$here/Cargo.toml" --out "$work/wheels" \
    --interpreter "$venv/bin/python"
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check --no-deps --force-reinstall \
    "$work"/wheels/lidar_racing-*.whl

cd "$here"
"$venv/bin/python" -m pytest -q tests
