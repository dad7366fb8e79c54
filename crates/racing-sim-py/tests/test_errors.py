"""Bad arguments raise ValueError with a message that names the problem."""

import numpy as np
import pytest

from lidar_racing import LidarRacingEnv, LidarRacingVectorEnv, load_track


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"track": "austira"}, r'unknown track "austira".*available: austria, columbia'),
        ({"track": "/no/such/dir/map.png"}, "/no/such/dir/map.png: file not found"),
        ({"track": "/no/such/map.yaml"}, "/no/such/map.yaml: file not found"),
        ({"track": "/no/such/map.yaml", "start": (0, 0, 0)}, "/no/such/map.yaml: file not found"),
        ({"track": "austria", "start": (0, 0, 0)}, "start= applies only to ROS map"),
        ({"track": "austria", "start": (0, 0)}, r"start must be \(x, y, yaw\)"),
        ({"track": 7}, "track must be a shipped track name or a path"),
        ({"params": {"actoin_repeat": 4}}, "params.actoin_repeat: unknown field `actoin_repeat`, expected one of"),
        ({"params": {"lidar": {"n_rays": "many"}}}, 'params.lidar.n_rays: invalid type: string "many"'),
        ({"params": {"lidar": {"noise": 2.0}}}, r"params: invalid parameter lidar.noise: must be in \[0, 1\)"),
        ({"params": {"physics_dt": float("nan")}}, "params: every value must be finite"),
        ({"params": [("action_repeat", 4)]}, "params must be a dict"),
        ({"obs": "lidar"}, r'obs: unknown key "lidar"; expected some of \["scan"'),
        ({"obs": ["scan", "scan"]}, "named twice"),
        ({"obs": []}, "name at least one of"),
        ({"mode": "training"}, r'mode: expected "train" or "eval", got "training"'),
        ({"image_size": 0}, "image_size must be a positive integer"),
        ({"image_size": "64"}, "image_size must be a positive integer"),
        ({"render_mode": "human"}, "render_mode must be None or 'rgb_array'"),
    ],
)
def test_bad_environment_arguments(kwargs, message):
    with pytest.raises(ValueError, match=message):
        LidarRacingEnv(**kwargs)


def test_bad_actions_seeds_and_options():
    env = LidarRacingEnv("austria")
    with pytest.raises(ValueError, match="seed must be None or an integer"):
        env.reset(seed=-1)
    with pytest.raises(ValueError, match="seed must be None or an integer"):
        env.reset(seed=2**64)
    with pytest.raises(ValueError, match=r"reset options \['pose'\] are unknown"):
        env.reset(options={"pose": (0, 0, 0)})
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"expected two numbers \[motor, steering\], got 3"):
        env.step([0.1, 0.2, 0.3])
    with pytest.raises(ValueError, match="expected two numbers"):
        env.step("fast")
    with pytest.raises(ValueError, match="non-finite component NaN"):
        env.step(np.array([np.nan, 0.0]))
    # The refused calls changed nothing: the next step is the episode's first.
    assert env.step(np.zeros(2, np.float32))[4]["steps"] == 1


def test_bad_vector_arguments():
    with pytest.raises(ValueError, match="num_envs must be a positive integer"):
        LidarRacingVectorEnv(0)
    with pytest.raises(ValueError, match="num_threads must be a positive integer"):
        LidarRacingVectorEnv(2, num_threads=0)
    with pytest.raises(ValueError, match="autoreset_mode must be one of"):
        LidarRacingVectorEnv(2, autoreset_mode="Sometimes")
    envs = LidarRacingVectorEnv(2)
    with pytest.raises(RuntimeError, match="before reset"):
        envs.step(np.zeros((2, 2)))
    with pytest.raises(ValueError, match="a list of 2 seeds"):
        envs.reset(seed=[1, 2, 3])
    with pytest.raises(ValueError, match="first reset must reset every environment"):
        envs.reset(options={"reset_mask": np.array([True, False])})
    envs.reset(seed=0)
    with pytest.raises(ValueError, match=r"actions must have shape \(2, 2\)"):
        envs.step(np.zeros((3, 2)))
    with pytest.raises(ValueError, match="action of environment 1"):
        envs.step(np.array([[0.0, 0.0], [np.inf, 0.0]]))
    with pytest.raises(ValueError, match="reset_mask"):
        envs.reset(options={"reset_mask": np.array([1, 0])})


def test_a_loaded_track_is_shared_and_cannot_take_load_arguments():
    track = load_track("columbia")
    assert load_track("columbia") is track
    assert LidarRacingEnv(track).track is track
    with pytest.raises(ValueError, match="apply to a track that is loaded"):
        load_track(track, resolution=0.1)
