"""`import bearing_env` stays light: no torch, no SB3, no matplotlib until rendering."""
import subprocess
import sys


def test_import_bearing_env_is_light():
    code = ("import sys, bearing_env, baselines; "
            "print(sorted(m for m in ('torch', 'stable_baselines3', 'matplotlib') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test_numba_cache_is_keyed_by_the_kernel_sources(tmp_path):
    """Any source edit moves the cache folder (numba alone would keep stale callees)."""
    code = "import numba, bearing_env; print(numba.config.CACHE_DIR)"
    run = lambda env: subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,  # noqa: E731
                                     check=True, env=env).stdout.strip()
    import os

    from bearing_env._numba_cache import _source_hash

    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    assert run(env).endswith(_source_hash())
    assert run(dict(env, NUMBA_CACHE_DIR=str(tmp_path))) == str(tmp_path)
