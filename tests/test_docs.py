"""Every Python block of README.md and docs/*.md runs as written (each file's blocks in a fresh process,
one after another, in an empty working folder), and every command of their bash blocks runs or parses."""

import json
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PAGES = [p for p in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))] if "```python" in p.read_text()]


def blocks(page: Path) -> list[str]:
    return re.findall(r"^```python\n(.*?)^```", page.read_text(), re.M | re.S)


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_every_python_block_runs(page, tmp_path):
    code = "\n".join(f"exec(compile({b!r}, '{page.name} block {k}', 'exec'), {{}})" for k, b in enumerate(blocks(page)))
    p = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr[-3000:]


def test_the_pages_with_code_are_found():
    assert {p.name for p in PAGES} >= {"README.md", "integrations.md"} and all(blocks(p) for p in PAGES)


# Every command of a ```bash block of README.md and docs/*.md: run for real where it takes seconds (in an
# empty folder, with what the text says it shows checked), or, where it takes minutes to hours (training,
# full leaderboards, installs), checked as far as can be without running it: its own argument parser takes
# the exact command line (make: `make -n` expands the target). A command with no rule here fails the test.
def _results(tmp):
    return tmp / "results"


RUN = {  # command (with the .venv/bin/ prefix dropped) -> what its text says it shows
    "bearing scenarios --tags test": lambda out, tmp: (
        "case2 " in out and "baselines: paper," in out and "the gated integral of the from-scratch RL policy" in out
    ),
    "bearing certify --scenario paper_case1 --mu 0.93": lambda out, tmp: "Theorem 1" in out,
    "bearing certify --scenario examples/my_formation.toml": lambda out, tmp: "Theorem 1" in out,
    "bearing tune --list": lambda out, tmp: "pd" in out and "k_p" in out,
    "bearing rollout --scenario paper_case2 --policy paper --out results/rollout --video results/case2.mp4": lambda out, tmp: (  # noqa: E501 (the README line, verbatim)
        json.loads((_results(tmp) / "rollout" / "paper_case2_paper.json").read_text())["ended"] == "diverged"
        and (_results(tmp) / "case2.mp4").stat().st_size > 0
    ),
    "python examples/torchrl_mappo.py --scenario case2 --iterations 2 --save results/mappo.pt": lambda out, tmp: (
        "iteration 2" in out and (_results(tmp) / "mappo.pt").exists()
    ),
    shlex.join(
        [
            "python",
            "-c",
            "import benchmark.results as r; print(r.tables('docs/leaderboard')['per_track']"
            ".objective_mean.unstack().round(2).to_string())",
        ]
    ): lambda out, tmp: "generalisation" in out and "pd-tuned" in out,
    "bearing leaderboard --suite smoke --out results/lb_mappo --policy results/mappo.pt": lambda out, tmp: (
        "rl:torchrl-mappo-case2" in (_results(tmp) / "lb_mappo" / "leaderboard.md").read_text()
    ),
}
PARSE_ONLY = """
import argparse, runpy, sys
_parse = argparse.ArgumentParser.parse_args
def parse(self, args=None, namespace=None):
    _parse(self, args, namespace)
    print("PARSED-OK")
    raise SystemExit(0)
argparse.ArgumentParser.parse_args = parse
sys.argv = sys.argv[1:]
if sys.argv[0] == "-m":
    sys.argv = sys.argv[1:]
    runpy.run_module(sys.argv[0], run_name="__main__", alter_sys=True)
else:
    runpy.run_path(sys.argv[0], run_name="__main__")
"""
SHELL_PAGES = [p for p in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))] if "```bash" in p.read_text()]


def shell_commands(page: Path) -> list[str]:
    """The commands of the page's bash blocks, comments dropped, in one spelling (shlex's)."""
    blocks = re.findall(r"^```bash\n(.*?)^```", page.read_text(), re.M | re.S)
    lines = [shlex.split(line, comments=True) for b in blocks for line in b.replace("\\\n", " ").splitlines()]
    return [shlex.join(argv).removeprefix(".venv/bin/") for argv in lines if argv]


def _check_command(cmd: str, tmp: Path) -> None:
    import tomllib

    argv = shlex.split(cmd)
    venv = ROOT / ".venv" / "bin"
    if cmd in RUN:
        exe = [str(venv / "bearing")] if argv[0] == "bearing" else [str(venv / "python")]
        p = subprocess.run(exe + argv[1:], cwd=tmp, capture_output=True, text=True, timeout=900)
        assert p.returncode == 0, f"{cmd}\n{p.stderr[-3000:]}"
        assert RUN[cmd](p.stdout + p.stderr, tmp), f"{cmd}: does not show what the text says\n{p.stdout[-2000:]}"
    elif argv[0] == "make":
        p = subprocess.run(["make", "-n", "-C", str(ROOT), *argv[1:]], capture_output=True, text=True, timeout=60)
        assert p.returncode == 0, f"{cmd}: {p.stderr[-2000:]}"
    elif argv[:3] == ["pip", "install", "-e"]:
        extras = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["optional-dependencies"])
        wanted = set(re.fullmatch(r"\.\[(.*)\]", argv[3])[1].split(","))
        assert wanted <= extras, f"{cmd}: no extra(s) {sorted(wanted - extras)}"
    elif argv[0] in ("bearing", "python"):
        target = ["-m", "benchmark.cli"] if argv[0] == "bearing" else [argv[1]]
        args = argv[1:] if argv[0] == "bearing" else argv[2:]
        p = subprocess.run(
            [str(venv / "python"), "-c", PARSE_ONLY, *target, *args],
            cwd=tmp,
            capture_output=True,
            text=True,
            timeout=300,
        )
        assert p.returncode == 0 and "PARSED-OK" in p.stdout, f"{cmd}: its parser refuses it\n{p.stderr[-2000:]}"
    else:
        raise AssertionError(f"no rule in tests/test_docs.py for the documented command {cmd!r}")


# integrations.md trains TorchRL's MAPPO and runs a smoke leaderboard with it (2 min on 2 cores): the slow tier
# (tests/test_foreign.py runs the same path in seconds)
@pytest.mark.parametrize(
    "page",
    [pytest.param(p, marks=pytest.mark.slow) if p.name == "integrations.md" else p for p in SHELL_PAGES],
    ids=lambda p: p.name,
)
def test_every_shell_command_runs_or_parses(page, tmp_path):
    (tmp_path / ".venv").symlink_to(ROOT / ".venv")
    (tmp_path / "examples").symlink_to(ROOT / "examples")
    (tmp_path / "docs").symlink_to(ROOT / "docs")  # the committed pages the commands read
    for cmd in shell_commands(page):
        _check_command(cmd, tmp_path)


def test_every_fast_command_is_still_documented():
    """A RUN rule whose command left the docs would check nothing."""
    documented = {c for p in SHELL_PAGES for c in shell_commands(p)}
    assert set(RUN) <= documented, sorted(set(RUN) - documented)


@pytest.mark.parametrize(
    "cmd",
    [
        "bearing leaderboard --suite default --out x --no-such-option",
        "python examples/rllib_ppo.py --iterations many",
        "make no-such-target",
        "pip install -e '.[rl,no_such_extra]'",
        "curl https://example.org",
    ],
)
def test_a_command_that_would_fail_fails_the_check(cmd, tmp_path):
    with pytest.raises(AssertionError):
        _check_command(cmd, tmp_path)
