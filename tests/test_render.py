"""Rendering: frames of the right shape and content, 2-D and 3-D, per world, as RLlib and
Gymnasium call it; video export; human mode under a headless backend says so."""
import numpy as np
import pytest

import bearing_env


def _stepped(name, steps=5, **kw):
    env = bearing_env.parallel_env(name, render_mode="rgb_array", **kw)
    env.reset(seed=0)
    frames = [env.render()]
    for _ in range(steps):
        env.step({a: np.full(env.scenario.d, 5.0) for a in env.agents})
        frames.append(env.render())
    return env, frames


@pytest.mark.parametrize("name", ["paper_case1", "gravity3d_f4"])
def test_frames_are_images_that_follow_the_motion(name):
    env, frames = _stepped(name)
    assert all(f.shape == (480, 480, 3) and f.dtype == np.uint8 for f in frames)
    assert not np.array_equal(frames[0], frames[-1])  # agents moved
    assert frames[-1].std() > 10                     # not a blank canvas
    assert env.render(mode="rgb_array").shape == (480, 480, 3)  # RLlib's call


def test_the_3d_view_is_not_the_xy_projection():
    env = bearing_env.parallel_env("gravity3d_f4", render_mode="rgb_array")
    assert env.scenario.d == 3
    env.reset(seed=0)
    env.render()
    assert env._renderer.ax.name == "3d"


def test_vector_env_renders_the_chosen_world():
    vec = bearing_env.VectorBearingEnv("case1_random_start", num_worlds=2)
    vec.reset(seed=[0, 1])
    a, b = vec.render(0), vec.render(1)
    assert a.shape == b.shape == (480, 480, 3) and not np.array_equal(a, b)


def test_human_mode_under_a_headless_backend_warns():
    env = bearing_env.parallel_env(render_mode="human")
    env.reset(seed=0)
    with pytest.warns(RuntimeWarning, match="interactive matplotlib backend"):
        env.render()
    env.close()


@pytest.mark.parametrize("suffix", [".gif", ".mp4"])
def test_video_round_trip(tmp_path, suffix):
    iio = pytest.importorskip("imageio.v3")
    from baselines import make_baseline
    from bearing_env.render import rollout_video

    vec = bearing_env.VectorBearingEnv("paper_case2", horizon=1.0)
    path = rollout_video(make_baseline("pd"), vec, tmp_path / f"run{suffix}", fps=20)
    frames = iio.imread(path, index=None)
    assert len(frames) == 21 and frames.shape[1:3] == (480, 480)
