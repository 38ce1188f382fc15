"""A leaderboard page's verdicts under every view (benchmark.views), as text: each track's best RL
entry learned from scratch and its best residual against the best analytic entry, paired, one line
per view. A page written before verdicts were part of it is aggregated again from its episodes (its
residual entries told apart by their checkpoints' ``base``), so two pages can be compared view by view.

    python -m studies.verdicts docs/leaderboard              (about a minute on 2 cores)
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from benchmark.entries import CHECKPOINT_DIR


def page_verdicts(page) -> dict:
    """``{track: [verdict line, ...]}`` of the page in folder ``page``: its own when it has them, else
    its episodes aggregated again."""
    from benchmark.aggregate import aggregate, results_of

    page = Path(page)
    board = json.loads((page / "leaderboard.json").read_text())
    if "verdicts" in board:
        return board["verdicts"]
    rows = json.loads((page / "episodes.json").read_text())
    residuals = {}
    for e in sorted({r["entry"] for r in rows if r["kind"] == "rl"}):
        configs = [json.loads(f.read_text()) for f in (CHECKPOINT_DIR / e.removeprefix("rl:")).glob("d*_seed*.json")]
        base = next((c["base"] for c in configs if c.get("base")), None)
        if base:
            residuals[e] = {"base": base}
    return aggregate(results_of(rows, residuals), single_episode=board["single_episode"])["verdicts"]


def report(verdicts: dict) -> str:
    """Each verdict's sentence, then its views (a reversing view marked)."""
    from benchmark.views import statement, text

    lines = []
    for track, found in verdicts.items():
        for line in found:
            lines.append(f"- {track}, {statement(line)}.")
            lines += [
                f"    - {'**' if name in line['reversed_by'] else ''}{name}: {text(name, v)}"
                f"{'**' if name in line['reversed_by'] else ''}"
                for name, v in line["views"].items()
            ]
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("page", help="a leaderboard folder (leaderboard.json, episodes.json), e.g. docs/leaderboard")
    args = ap.parse_args(argv)
    print(report(page_verdicts(args.page)), end="")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
