"""The leaderboard's static HTML page: self-contained (every link and figure a file of its folder, no
network), and in a real headless browser (Debian's chromium, which .ci/run installs) every table
sorts both ways, every figure loads and every replay draws (the page's own ``#selftest``, read
from the DOM chromium dumps), and it renders to a screenshot that is not blank."""

import json
import os
import re
import shutil
import subprocess
from html.parser import HTMLParser

import numpy as np
import pytest

from benchmark import entries
from benchmark.aggregate import ranked
from benchmark.entries import Entry
from benchmark.leaderboard import leaderboard

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


@pytest.fixture(scope="module")
def board(tmp_path_factory):
    out = tmp_path_factory.mktemp("board")
    keep = ("pd", "smooth", "zero")
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(entries, "analytic_entries", lambda imports=(): [Entry(n, "analytic", n) for n in keep])
        mp.setattr(entries, "rl_entries", lambda *a, **k: [])
        leaderboard("smoke", out, workers=1, progress=False)
    return out


class _Links(HTMLParser):
    def __init__(self):
        super().__init__()
        self.refs, self.ids = [], set()

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        self.refs += [a[k] for k in ("src", "href") if k in a]
        if "id" in a:
            self.ids.add(a["id"])


def test_the_page_is_self_contained_and_names_what_it_shows(board):
    page = (board / "leaderboard.html").read_text()
    links = _Links()
    links.feed(page)
    assert links.refs and not [r for r in links.refs if re.match(r"[a-z]+://", r)]  # nothing from the network
    for ref in links.refs:
        if ref.startswith("#"):
            assert ref[1:] in links.ids, ref
        else:
            assert (board / ref).is_file(), ref
    assert "<th>RMS error, geometric mean (m) [95 % CI]</th>" in page and 'id="track-nominal"' in page
    replays = json.loads(re.search(r'<script type="application/json" id="replay-data">(.*?)</script>', page, re.S)[1])
    assert {r["track"] for r in replays} == {"nominal", "stress"}
    assert all(len(r["t"]) == len(r["p"]) == len(r["error"]) > 10 and r["outcome"] for r in replays)
    assert "leaderboard.html" in json.loads((board / "manifest.json").read_text())["files"]


def test_a_replay_is_the_scored_episode_run_again_through_the_executor(board):
    """Each replay is an evaluate job of the executor (benchmark.html.replay_jobs): the track winner's
    episode, whose last frame's error is the scored row's final error on that seed."""
    page = (board / "leaderboard.html").read_text()
    replays = json.loads(re.search(r'<script type="application/json" id="replay-data">(.*?)</script>', page, re.S)[1])
    rows = json.loads((board / "episodes.json").read_text())
    board_json = json.loads((board / "leaderboard.json").read_text())
    for r in replays:
        assert r["entry"] == ranked({"per_track": board_json["per_track"]}, r["track"])[0]["entry"]
        row = next(x for x in rows if x["entry"] == r["entry"] and x["seed"] == r["seed"] and x["track"] == r["track"])
        assert r["error"][-1] == pytest.approx(row["final_position_error"], rel=1e-5, abs=1e-6)


def _chromium(*args, timeout=120):
    if CHROMIUM is None:
        if os.environ.get("CI"):
            pytest.fail("CI must test the page in chromium: .ci/run installs Debian's chromium")
        pytest.skip("no chromium on this machine (apt-get install chromium)")
    return subprocess.run(
        [
            CHROMIUM,
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-dev-shm-usage",
            "--no-first-run",
            "--allow-file-access-from-files",
            *args,
        ],
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def test_in_a_headless_browser_tables_sort_figures_load_and_replays_draw(board):
    url = (board / "leaderboard.html").as_uri() + "#selftest"
    p = _chromium("--virtual-time-budget=20000", "--dump-dom", url)
    found = re.search(r'<pre id="selftest">(.*?)</pre>', p.stdout, re.S)
    assert found and found[1], (p.stdout[-2000:], p.stderr[-2000:])
    result = json.loads(found[1].replace("&quot;", '"'))
    assert result["tables"] >= 3 and result["sorted"] == result["tables"], result
    assert result["images"] >= 3 and result["broken"] == [], result
    assert result["replays"] == 2 and result["replays_drawn"] == 2, result


def test_it_renders_to_a_screenshot_that_is_not_blank(board, tmp_path):
    shot = tmp_path / "page.png"
    _chromium(
        "--window-size=1280,1600",
        "--virtual-time-budget=5000",
        f"--screenshot={shot}",
        (board / "leaderboard.html").as_uri(),
    )
    import matplotlib.image

    pixels = matplotlib.image.imread(shot)
    assert pixels.shape[:2] == (1600, 1280) and float(np.std(pixels[..., :3])) > 0.05
