"""``bearing scenarios``: the registered scenarios and baselines."""
from __future__ import annotations

from .common import command


def add(sub) -> None:
    p = command(sub, "scenarios", "list the registered scenarios (name, tags, size, rate) and baselines",
                "bearing scenarios --tags test+3d", run)
    p.add_argument("--tags", default="", help="only scenarios with these tags, joined by + (e.g. test+3d)")


def run(args) -> int:
    from baselines import BASELINES
    from bearing_env.registry import describe, parse_query

    rows = [("name", "tags", "n_f", "d", "model", "control", "λ_min(B*_ff)", "seeds")]
    for r in describe(*(parse_query(args.tags) if args.tags else ())):
        rows.append((r["name"], ",".join(r["tags"]), str(r["n_f"]), str(r["d"]), r["model"], f"{r['control_hz']:g} Hz",
                     f"{r['lambda_min_Bff']:.4f}", str(r["seeds"])))
    widths = [max(len(row[k]) for row in rows) for k in range(len(rows[0]))]
    for row in rows:
        print("  ".join(c.ljust(w) for c, w in zip(row, widths)).rstrip())
    print("\nbaselines: " + ", ".join(r.name for r in BASELINES))
    return 0
