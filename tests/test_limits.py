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
