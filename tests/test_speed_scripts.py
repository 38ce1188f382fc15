"""The speed scripts run (their numbers are measured by `make bench`, never asserted here)."""
import runpy
from pathlib import Path

import pytest

pytest.importorskip("stable_baselines3")

SPEED = Path(__file__).resolve().parent.parent / "speed"


def test_bench_train_times_the_env_and_the_update_inside_a_real_training_run():
    """The wrappers must see the VecEnv's steps and PPO's updates (a share of 0 would mean the timing
    missed the method SB3 calls), and the two must leave time for inference."""
    once = runpy.run_path(str(SPEED / "bench_train.py"))["once"]
    r = once("deepsets", 24, 3072)
    assert r["steps_per_s"] > 0
    assert r["env"] > 0.01 and r["update"] > 0.01 and r["env"] + r["update"] < 1
