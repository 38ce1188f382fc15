"""`import bearing_env` stays light: no torch, no SB3, no matplotlib until rendering."""
import subprocess
import sys


def test_import_bearing_env_is_light():
    code = ("import sys, bearing_env, baselines; "
            "print(sorted(m for m in ('torch', 'stable_baselines3', 'matplotlib') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
