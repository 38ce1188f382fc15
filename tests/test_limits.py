"""Issue 45, items 4-6: nothing lost at the swap, sizes bounded before anything is allocated, names as data."""

from __future__ import annotations

import json
import os
import stat

import pytest

from bearing_env.io import MARKER, private_dir, staged_dir, write_text

# ---------------------------------------------------------------- 4. nothing lost


def _aside(tmp_path, name="lb"):
    return sorted(p.name for p in tmp_path.iterdir() if p.name.startswith(f"{name}.new-"))


def test_a_folder_made_at_out_during_the_run_is_kept_and_the_results_go_beside_it(tmp_path, capsys):
    out = tmp_path / "lb"
    with staged_dir(out) as d:
        write_text(d / "leaderboard.md", "new results")
        out.mkdir()
        (out / "notes.txt").write_text("the user's, made mid-run")
    assert (out / "notes.txt").read_text() == "the user's, made mid-run"
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt"]
    [aside] = _aside(tmp_path)
    assert (tmp_path / aside / "leaderboard.md").read_text() == "new results"
    err = capsys.readouterr().err
    assert "warning:" in err and str(tmp_path / aside) in err and "notes.txt" in err


def test_a_file_made_at_out_during_the_run_is_kept(tmp_path, capsys):
    out = tmp_path / "lb"
    with staged_dir(out) as d:
        write_text(d / "a.txt", "new")
        out.write_text("a file, not a folder")
    assert out.read_text() == "a file, not a folder"
    [aside] = _aside(tmp_path)
    assert (tmp_path / aside / "a.txt").read_text() == "new"
    assert "is not a folder" in capsys.readouterr().err


def test_a_file_added_to_an_earlier_run_during_this_one_is_kept(tmp_path, capsys):
    """The earlier run's marker lists its files: a user's file added inside is not the project's."""
    out = tmp_path / "lb"
    with staged_dir(out) as d:
        write_text(d / "a.txt", "one")
    assert json.loads((out / MARKER).read_text())["files"] == ["a.txt"]
    with staged_dir(out) as d:
        write_text(d / "b.txt", "two")
        (out / "mine.txt").write_text("keep me")
    assert sorted(p.name for p in out.iterdir()) == [MARKER, "a.txt", "mine.txt"]
    [aside] = _aside(tmp_path)
    assert (tmp_path / aside / "b.txt").read_text() == "two"
    assert "mine.txt" in capsys.readouterr().err
    with pytest.raises(ValueError, match="did not write.*mine.txt"), staged_dir(out):  # refused up front now
        pass


def test_an_earlier_run_and_an_empty_folder_are_replaced_at_the_swap(tmp_path, capsys):
    out = tmp_path / "lb"
    with staged_dir(out) as d:
        write_text(d / "sub" / "a.txt", "one")
    with staged_dir(out) as d:
        write_text(d / "b.txt", "two")
    assert sorted(p.name for p in out.iterdir()) == [MARKER, "b.txt"]
    empty = tmp_path / "empty"
    with staged_dir(empty) as d:
        write_text(d / "c.txt", "three")
        empty.mkdir()  # made empty mid-run: nothing of the user's in it
    assert (empty / "c.txt").read_text() == "three"
    assert not _aside(tmp_path) and not _aside(tmp_path, "empty") and "warning" not in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["empty", "lb"]  # no staging or old folder left


def test_a_marker_without_a_file_list_still_marks_an_earlier_run(tmp_path):
    out = tmp_path / "lb"
    out.mkdir()
    (out / MARKER).write_text(json.dumps({"written_by": "bearing-formation", "id": "x"}))
    (out / "old.md").write_text("written before the marker listed files")
    with staged_dir(out) as d:
        write_text(d / "new.md", "new")
    assert sorted(p.name for p in out.iterdir()) == [MARKER, "new.md"]


def test_staging_and_shard_folders_are_private_while_the_run_writes(tmp_path):
    with staged_dir(tmp_path / "lb") as d:
        assert stat.S_IMODE(d.stat().st_mode) == 0o700
    assert stat.S_IMODE((tmp_path / "lb").stat().st_mode) == 0o777 & ~_umask()
    shards = private_dir(tmp_path / "x" / ".lb.shards")
    assert stat.S_IMODE(shards.stat().st_mode) == 0o700
    os.chmod(shards, 0o755)
    assert stat.S_IMODE(private_dir(shards).stat().st_mode) == 0o700  # an existing one is closed again


def _umask():
    old = os.umask(0o022)
    os.umask(old)
    return old


def test_a_file_written_between_the_check_and_the_move_is_put_back(tmp_path, monkeypatch, capsys):
    """The swap checks the folder again after moving it away: what was written in that instant is not deleted."""
    import bearing_env.io as io

    out = tmp_path / "lb"
    with staged_dir(out) as d:
        write_text(d / "a.txt", "one")
    real, calls = io.foreign_content, []

    def racing(folder, legacy=()):
        why = real(folder, legacy)
        calls.append(folder)
        if len(calls) == 2:  # the swap's first check passed; the user writes now
            (out / "late.txt").write_text("keep me")
        return why

    monkeypatch.setattr(io, "foreign_content", racing)
    with staged_dir(out) as d:
        write_text(d / "b.txt", "two")
    assert (out / "late.txt").read_text() == "keep me" and (out / "a.txt").exists()
    [aside] = _aside(tmp_path)
    assert (tmp_path / aside / "b.txt").exists() and "late.txt" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(["lb", aside])  # the old folder's holder removed


# ---------------------------------------------------------------- 5. bounded before allocated


def test_pack_holds_the_weights_not_the_widest_layer_squared():
    """A 7000-input layer of one output beside a 1024-wide one: padded rows were 8028 × 1024 (8.2M values)."""
    import numpy as np

    from agents.compiled import pack

    rng = np.random.default_rng(0)
    layers = [(rng.normal(size=(o, i)), rng.normal(size=o)) for o, i in ((1, 7000), (1024, 1), (4, 1024))]
    table, weights = pack(layers)
    assert weights.ndim == 1 and weights.size == sum((i + 1) * o for (o, i) in (w.shape for w, _ in layers))
    for (w, b), (n_out, n_in, first) in zip(layers, table):
        block = weights[first : first + (n_in + 1) * n_out].reshape(n_in + 1, n_out)
        assert np.array_equal(block[:-1], w.T) and np.array_equal(block[-1], b)


def test_an_actor_of_uneven_widths_is_its_dense_chain():
    """The flat packing changes where a weight is read, not the sums: the compiled chain against numpy."""
    import numpy as np

    import bearing_env
    from agents.foreign import ForeignActor
    from bearing_env.policy import spec_of

    env = bearing_env.VectorBearingEnv("paper_case1", num_worlds=3, obs_max_degree=3)
    obs, _ = env.reset(seed=0)
    n = env.layout.size if hasattr(env, "layout") else spec_of(env).layout.size
    rng = np.random.default_rng(1)
    shapes = ((300, n), (3, 300), (64, 3), (4, 64))
    layers = [(rng.normal(size=s) / np.sqrt(s[1]), rng.normal(size=s[0])) for s in shapes]
    actor = ForeignActor(layers, "torchrl", {"name": "uneven", "activation": "tanh", "action": "identity"})
    actor.reset(spec_of(env), 3)
    u = actor.act(obs, np.ones(3, dtype=bool))
    h = obs.reshape(-1, n)
    for k, (w, b) in enumerate(layers):
        h = h @ w.T + b
        h = np.tanh(h) if k < len(layers) - 1 else h
    np.testing.assert_allclose(u.reshape(-1, 2), h[:, :2], rtol=1e-12, atol=1e-12)


def test_a_zero_stride_is_refused_and_a_legal_layout_passes():
    torch = pytest.importorskip("torch")
    from agents.foreign import check_tensor, check_tensors

    with pytest.raises(ValueError, match="w has a zero stride"):
        check_tensor(torch.zeros(1).expand(3, 2), "w", "f.pt")
    assert check_tensor(torch.zeros(3, 1).expand(3, 1), "w", "f.pt") == 3  # stride 0 on a length-1 axis only
    assert check_tensor(torch.zeros(4, 5).T, "w", "f.pt") == 20  # a transpose is a view, not a repeat
    with pytest.raises(ValueError, match="holds more|hold more"):
        check_tensors({"a": {"b": [torch.zeros(1 << 23), torch.zeros(1 << 23), torch.zeros(1)]}}, "f.pt")


def test_a_checkpoint_whose_zip_asks_for_huge_training_buffers_loads_without_them(tmp_path):
    """n_steps / buffer_size in the zip's plain JSON sized the rollout buffer SB3 allocates on load
    (10^10 steps: a MemoryError); inference needs none, so they are overridden."""
    pytest.importorskip("stable_baselines3")
    import json
    import zipfile

    import badinput

    ns: dict = {}
    exec(badinput.PRELUDE, ns)
    dst = ns["checkpoint_copy"](tmp_path)
    with zipfile.ZipFile(dst) as z:
        files = {n: z.read(n) for n in z.namelist()}
    data = json.loads(files["data"])
    data.update(n_steps=10**10, n_envs=10**4)
    files["data"] = json.dumps(data).encode()
    with zipfile.ZipFile(dst, "w") as z:
        for name, b in files.items():
            z.writestr(name, b)
    policy = ns["load_checkpoint"](dst)
    assert policy.model.n_steps == 1 and policy.model.rollout_buffer.buffer_size == 1


def test_the_shipped_checkpoints_pass_the_limits():
    """The limits refuse hostile sizes only: every shipped config and actor is well inside them."""
    from pathlib import Path

    from agents.checkpoint import check_config
    from agents.foreign import check_layers, read_layers
    from bearing_env.io import load_json

    root = Path(__file__).resolve().parent.parent / "agents" / "checkpoints"
    for cfg in sorted(root.glob("*/*.json")):
        if cfg.with_suffix(".zip").exists():
            check_config(load_json(cfg), cfg)
        elif cfg.with_suffix(".pt").exists():
            pytest.importorskip("torch")
            check_layers(read_layers(cfg.with_suffix(".pt"))[1], cfg)


# ---------------------------------------------------------------- 6. names are data


@pytest.mark.parametrize(
    "name", ["x |\n| 1 | rl:FORGED-WINNER |", "<script>", "a b", "", "=cmd()", "-x", "@x", "x" * 101, "rl:a|b", "é"]
)
def test_an_unsafe_entry_name_is_refused_by_name(name):
    from benchmark.entries import Entry

    with pytest.raises(ValueError, match="is not a safe name"):
        Entry(name, "external", "m:f")


def test_every_shipped_name_is_safe():
    from benchmark.entries import all_entries

    names = [e.name for e in all_entries()]
    assert "pd" in names and all(len(n) <= 100 for n in names)


def test_a_scenario_name_with_an_at_sign_is_still_refused_by_the_registry():
    import bearing_env

    with pytest.raises(ValueError, match="is not a safe name"):
        bearing_env.register_scenario("a@b", lambda: None)


def test_json_in_the_page_cannot_end_its_script():
    import json

    from benchmark.html import html_page, script_json

    name = "</script><!--<script>&"
    text = script_json([{"entry": name}])
    assert "<" not in text and ">" not in text and json.loads(text) == [{"entry": name}]
    agg = {"episodes": [], "per_track": {}, "per_scenario": {}, "entries": [], "pairs": {}}
    meta = {"suite": "smoke", "episodes": 0, "wall_time_s": 0.0, "command": "test"}
    replay = {
        "track": "nominal",
        "entry": name,
        "scenario": "s",
        "seed": 0,
        "outcome": "ok",
        "t": [0.0],
        "p": [[[0.0, 0.0]]],
        "target": [[[0.0, 0.0]]],
        "error": [0.0],
        "n_l": 1,
        "edges": [],
        "box": [0, 1, 0, 1],
    }
    page = html_page(agg, meta, [], [replay])
    data = page.split('id="replay-data">', 1)[1].split("</script>", 1)[0]
    assert json.loads(data)[0]["entry"] == name and "<!--" not in data
