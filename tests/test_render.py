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
    assert frames[-1].std() > 10  # not a blank canvas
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
    from bearing_env.video import rollout_video

    vec = bearing_env.VectorBearingEnv("paper_case2", horizon=1.0)
    path = rollout_video(make_baseline("pd"), vec, tmp_path / f"run{suffix}", fps=20)
    frames = iio.imread(path, index=None)
    from bearing_env.video import OUTCOME_SECONDS

    # 21 records at 20 fps over 1 s, the last one (titled with the outcome) held OUTCOME_SECONDS: an MP4 repeats
    # it, a GIF stores it once with that duration
    held = int(OUTCOME_SECONDS * 20) if suffix == ".mp4" else 1
    assert len(frames) == 20 + held and frames.shape[1:3] == (480, 480)


def test_a_fixed_view_holds_while_the_formation_runs_off():
    from bearing_env.render import Renderer

    s = bearing_env.make_scenario("paper_case2")
    view = Renderer(s)
    p = np.asarray(s.p_star_array, float)
    view.fix_view(p)
    limits = view.ax.get_xlim(), view.ax.get_ylim()
    for k in range(5):  # one follower flies away
        q = p.copy()
        q[-1] += 10.0**k
        view.draw(q, p, 0.1 * k, note="diverged at t = 0.40 s" if k == 4 else "")
        assert (view.ax.get_xlim(), view.ax.get_ylim()) == limits
    assert view._title.get_text().endswith("diverged at t = 0.40 s")


def test_the_outcome_in_words():
    from bearing_env.rollout import Rollout

    t = np.array([0.0, 1.0, 2.0])
    err = np.array([[[1.0, 1.0], [1.0, 0.5]], [[1.0, 0.01], [1.0, 0.5]], [[1.0, 0.001], [1.0, 0.5]]])
    r = Rollout(
        t=t,
        p=None,
        target=None,
        position_error=err,
        velocity_error=err,
        bearing_error=err,
        u=None,
        min_distance=None,
        effort=None,
        chattering=None,
        steps=np.array([200, 100]),
        reason=np.array(["horizon", "diverged"]),
    )
    assert r.outcome(0) == "did not converge (final error 1 m)"
    assert r.outcome(1) == "diverged at t = 1.00 s"
    err[-1, 0] = 0.001
    assert r.outcome(0) == "converged (final error 0.001 m)"


def test_the_rollout_figures_say_what_happened_on_log_error_axes(tmp_path, monkeypatch):
    import matplotlib.pyplot as plt

    from benchmark import figures
    from benchmark.episode import prepare, run_episode

    titles, scales = [], []
    save = figures.save_figure

    def spy(fig, path, **kw):
        ax = fig.axes[0]
        titles.append(ax.get_title())
        scales.append(ax.get_yscale())
        save(fig, path, **kw)

    monkeypatch.setattr(figures, "save_figure", spy)
    result = run_episode(prepare("paper_case2", "paper", horizon=3.0), tmp_path, progress=False)
    assert result["ended"] == "diverged" and len(result["figures"]) == 4  # the paper's law at 100 Hz (docs/spec.md)
    assert all("diverged at t = " in t for t in titles) and scales == ["linear", "log", "log", "log"]
    plt.close("all")
