"""The ship gate (agents.ship.gate): a checkpoint that learned nothing on validation, or that is another
checkpoint's weights, is refused by name before anything is copied."""

import json
import shutil

import pytest

from agents.ship import CHECKPOINTS, gate, ship
from agents.ship import DOCS as DOCS_RL


def _run(root, name, sources, steps):
    """A `bearing train --seeds` folder ROOT/NAME with seed_k/best.zip copied from ``sources``."""
    for k, (src, step) in enumerate(zip(sources, steps)):
        seed = root / name / f"seed_{k}"
        seed.mkdir(parents=True)
        shutil.copyfile(src, seed / "best.zip")
        config = json.loads(src.with_suffix(".json").read_text()) | {"timesteps": step}
        (seed / "best.json").write_text(json.dumps(config))
    (root / name / "seeds.json").write_text("{}")


def test_a_checkpoint_selected_at_step_0_or_equal_to_another_is_refused_by_name(tmp_path):
    a, b = (CHECKPOINTS / "ppo-deepsets" / f"d2_seed{k}.zip" for k in (0, 1))
    _run(tmp_path, "good-d2", [a, b], [200_000, 400_000])
    shipped = ship(tmp_path, ["good-d2"], checkpoints=tmp_path / "ck", docs=tmp_path / "docs")
    assert [p.name for p in shipped["good"]] == ["d2_seed0.zip", "d2_seed1.zip"]
    _run(tmp_path, "lazy-d2", [b], [0])
    _run(tmp_path, "twin-d2", [a, a], [200_000, 200_000])
    with pytest.raises(ValueError) as e:
        ship(tmp_path, ["lazy-d2", "twin-d2"], checkpoints=tmp_path / "ck", docs=tmp_path / "docs")
    msg = str(e.value)
    assert "lazy-d2/seed_0/best.zip: selected at step 0" in msg
    assert "lazy-d2/seed_0/best.zip: the same weights as" in msg and "good/d2_seed1.zip" in msg
    assert "twin-d2/seed_1/best.zip: the same weights as" in msg and "twin-d2/seed_0/best.zip" in msg
    assert not (tmp_path / "ck" / "lazy").exists() and not (tmp_path / "ck" / "twin").exists()  # nothing copied
    ship(tmp_path, ["good-d2"], checkpoints=tmp_path / "ck", docs=tmp_path / "docs")  # its own copies: replaced


def test_the_gate_finds_what_the_reviewer_found_in_the_shipped_actors():
    """The committed MARL actors predate the gate: four were selected at frame 0, and ippo's seed 2 is
    mappo's seed 2 byte for byte (issue 43); the gate names each."""
    files = [
        (a, json.loads(a.with_suffix(".json").read_text())["training"]["frames_selected"])
        for d in ("mappo", "ippo")
        for a in sorted((CHECKPOINTS / d).glob("*.pt"))
    ]
    with pytest.raises(ValueError) as e:
        gate(files, CHECKPOINTS, replacing=("mappo", "ippo"))
    lines = str(e.value).splitlines()[1:]
    assert sum("selected at step 0" in line for line in lines) == 4
    assert any("ippo/d2_seed2.pt: the same weights as" in line and "mappo/d2_seed2.pt" in line for line in lines)
    sb3 = [
        (z, json.loads(z.with_suffix(".json").read_text())["timesteps"]) for z in sorted(CHECKPOINTS.glob("*/*.zip"))
    ]
    gate(sb3, CHECKPOINTS, replacing=tuple({z.parent.name for z, _ in sb3}))  # every shipped SB3 run passes
    # docs/rl.md: residual-prior, retrained on its retuned base, is not shipped: its 3-D seed 2 is selected at step 0
    refused = json.loads((DOCS_RL / "residual-prior-d3_seeds.json").read_text())["seeds"]
    assert [r["seed"] for r in refused if r["timesteps"] == 0] == [2] and not (CHECKPOINTS / "residual-prior").exists()


def test_a_residual_is_reported_against_its_base_and_says_which_runs_are_its_base():
    """The leaderboard gives a residual entry its base, its paired ratio against it on every track, and
    the training runs selected at step 0 (its base's law, bit for bit)."""
    from benchmark.aggregate import aggregate
    from benchmark.entries import Entry, rl_entries
    from benchmark.execute import run_jobs
    from benchmark.jobs import jobs_for
    from benchmark.report import _residual_note

    (res,) = [e for e in rl_entries() if e.name == "rl:residual-sampled"]
    entries = [Entry("zero", "analytic", "zero"), Entry("sampled-tuned", "analytic", "sampled-tuned"), res]
    results = run_jobs(jobs_for(entries, "smoke", seeds_per_scenario=2, check_seeds=0), workers=1, progress=False)
    agg = aggregate(results)
    r = agg["residuals"]["rl:residual-sampled"]
    assert r["base"] == "sampled-tuned" and r["base_law_runs"] == []  # no 2-D run is its base's law
    assert set(r["versus_base"]) == {"nominal", "stress"}
    ratio, lo, hi = r["versus_base"]["nominal"]["ratio"]
    assert 0 < lo <= ratio <= hi and r["versus_base"]["nominal"]["next"] == "sampled-tuned"
    assert _residual_note(r | {"base_law_runs": [1, 2]}, "nominal").startswith(" (residual on sampled-tuned: ×")
    assert "training runs 1, 2 are its base's law" in _residual_note(r | {"base_law_runs": [1, 2]}, "nominal")


def test_a_residual_acts_on_the_base_gains_it_was_trained_on():
    """A residual's sidecar records its base's gains per dimension (base_gains): the loaded policy's
    base has those, whatever baselines/tuned/ holds now (a retuned base would be another law)."""
    from agents.checkpoint import RLPolicy
    from bearing_env import VectorBearingEnv
    from bearing_env.policy import spec_of

    path = CHECKPOINTS / "residual-pd" / "d2_seed0.zip"
    recorded = json.loads(path.with_suffix(".json").read_text())["base_gains"]["2"]
    policy = RLPolicy.load(path)
    policy.reset(spec_of(VectorBearingEnv("rand2d_f10")), 1)
    base = policy._map.base
    assert (base.gains.k_p, base.gains.k_v, base.k_w) == (recorded["k_p"], recorded["k_v"], recorded["k_w"])
    tuned = json.loads((CHECKPOINTS.parent.parent / "baselines" / "tuned" / "pd.json").read_text())
    assert recorded == tuned["dimensions"]["2"]["gains"]  # docs/rl.md: retrained on the gains the board ranks
