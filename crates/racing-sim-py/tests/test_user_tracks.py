"""track= as a path: a ROS map (YAML + PGM) and a centreline CSV written by the test."""

import math

import numpy as np
import pytest

from lidar_racing import LidarRacingEnv

RESOLUTION = 0.05
R_IN, R_OUT = 5.0, 8.0


@pytest.fixture
def ros_ring(tmp_path):
    """A 3 m wide ring around the origin as a map_server map (white = free)."""
    size = int(2 * (R_OUT + 1) / RESOLUTION)
    origin = -size * RESOLUTION / 2
    centres = origin + (np.arange(size) + 0.5) * RESOLUTION
    x = centres[None, :]
    y = centres[::-1, None]  # row 0 is the top of the image
    r = np.hypot(x, y)
    image = np.where((r > R_IN) & (r < R_OUT), 254, 0).astype(np.uint8)
    (tmp_path / "ring.pgm").write_bytes(f"P5\n{size} {size}\n255\n".encode() + image.tobytes())
    (tmp_path / "ring.yaml").write_text(
        f"image: ring.pgm\nresolution: {RESOLUTION}\norigin: [{origin}, {origin}, 0.0]\n"
        "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n"
    )
    return tmp_path / "ring.yaml"


def test_a_ros_map_with_a_start_pose_drives(ros_ring):
    start = (6.5, 0.0, math.pi / 2)  # on the ring, counter-clockwise
    env = LidarRacingEnv(ros_ring, start=start, mode="eval")
    obs, info = env.reset(seed=0)
    assert env.track.name == "ring"
    assert env.track.length == pytest.approx(2 * math.pi * 6.5, rel=0.05)
    # Walls 1.5 m either side: the rays straight to the right (180) and left (899) see them
    # (the ring's curvature and the 3 % noise stay within 0.1 m).
    assert obs[180] == pytest.approx(1.5, abs=0.1) and obs[899] == pytest.approx(1.5, abs=0.1)
    assert info["pose"] == pytest.approx(start, abs=1e-3)
    _, _, terminated, _, info = env.step([0.5, 0.0])
    assert not terminated and info["progress"] > 0.0


def test_a_ros_map_without_start_is_refused_by_name(ros_ring):
    with pytest.raises(ValueError, match=r"ring.yaml.*pass start=\(x, y, yaw\)"):
        LidarRacingEnv(ros_ring)


def test_a_centreline_csv_loads_at_the_given_resolution(tmp_path):
    k = np.arange(200)
    a = 2 * np.pi * k / 200
    rows = [f"{6.5 * math.cos(t):.4f},{6.5 * math.sin(t):.4f},1.5,1.5" for t in a]
    path = tmp_path / "circle.csv"
    path.write_text("# x_m,y_m,w_tr_right_m,w_tr_left_m\n" + "\n".join(rows) + "\n")
    env = LidarRacingEnv(str(path), resolution=0.1, mode="eval")
    obs, info = env.reset(seed=0)
    assert env.track.length == pytest.approx(2 * math.pi * 6.5, rel=0.05)
    assert obs.min() > 1.0  # 1.5 m to either wall, the nearest returns at least 1.25 m
    bad = tmp_path / "bad.csv"
    bad.write_text("1,2,3\n")
    with pytest.raises(ValueError, match=r"bad.csv: line 1: expected 4 fields"):
        LidarRacingEnv(bad)
