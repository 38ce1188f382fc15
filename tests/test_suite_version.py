"""Episodes are a versioned contract: reference episodes (a scenario of every kind the suite has, the
zero policy and the bearing PD law, their first 300 control steps) hash to the values stored for
SUITE_VERSION in tests/data/episodes.json. An edit that changes an episode fails here until
SUITE_VERSION is bumped and the new hashes stored (``python tests/test_suite_version.py --store``,
which refuses to overwrite the hashes of a version already stored)."""

import hashlib
import json
import sys
from pathlib import Path

import numpy as np

STORE = Path(__file__).resolve().parent / "data" / "episodes.json"
REFERENCE = (
    "case2_8khz",
    "case2",
    "noise_3deg",
    "control_20hz",
    "saturation",
    "payload_friction",
    "gen2d@1000000",
    "gen3d@1000000",
    "adapt3d@1000001",
    "shift2d@1000002",
)
POLICIES = ("zero", "pd")
STEPS = 300


def episode_hashes() -> dict[str, str]:
    from baselines import make_baseline
    from bearing_env import VectorBearingEnv
    from bearing_env.registry import TEST_SEEDS, make_scenario
    from bearing_env.rollout import rollout

    out = {}
    for name in REFERENCE:
        seed = int(name.partition("@")[2] or TEST_SEEDS[0])
        env = VectorBearingEnv(make_scenario(name), num_worlds=1)
        for policy in POLICIES:
            r = rollout(make_baseline(policy), env, seed=[seed], max_steps=STEPS)
            h = hashlib.sha256()
            for a in (r.t, r.p, r.target, r.u):
                h.update(np.ascontiguousarray(a, dtype=np.float64).tobytes())
            h.update(repr(r.reason.tolist()).encode())
            out[f"{name}|{policy}"] = h.hexdigest()[:32]
    return out


def test_the_reference_episodes_are_the_ones_of_this_suite_version():
    from bearing_env.version import SUITE_VERSION

    stored = json.loads(STORE.read_text())
    assert str(SUITE_VERSION) in stored, (
        f"no episode hashes stored for SUITE_VERSION {SUITE_VERSION}: run python tests/test_suite_version.py --store"
    )
    now, then = episode_hashes(), stored[str(SUITE_VERSION)]
    changed = sorted(k for k in then if now.get(k) != then[k])
    assert not changed and set(now) == set(then), (
        f"episodes changed under SUITE_VERSION {SUITE_VERSION} ({', '.join(changed) or 'the reference set'}): "
        "bump bearing_env.version.SUITE_VERSION, add its line to the history, then "
        "python tests/test_suite_version.py --store"
    )


if __name__ == "__main__" and "--store" in sys.argv:
    from bearing_env.version import SUITE_VERSION

    stored = json.loads(STORE.read_text()) if STORE.exists() else {}
    if str(SUITE_VERSION) in stored:
        raise SystemExit(f"hashes for SUITE_VERSION {SUITE_VERSION} are stored already; bump it first")
    stored[str(SUITE_VERSION)] = episode_hashes()
    STORE.write_text(json.dumps(stored, indent=2) + "\n")
    print(f"stored {len(stored[str(SUITE_VERSION)])} episode hashes for SUITE_VERSION {SUITE_VERSION} in {STORE}")
