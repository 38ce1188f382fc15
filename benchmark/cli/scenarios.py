"""``bearing scenarios``: the registered scenarios and baselines."""

from __future__ import annotations

from .common import command


def add(sub) -> None:
    p = command(
        sub,
        "scenarios",
        "list the registered scenarios (name, tags, size, rate) and baselines",
        "bearing scenarios --tags test+3d",
        run,
    )
    p.add_argument("--tags", default="", help="only scenarios with these tags, joined by + (e.g. test+3d)")


def run(args) -> int:
    from baselines import BASELINES
    from bearing_env.registry import SCENARIOS, describe, parse_query

    unknown = sorted(set(parse_query(args.tags) if args.tags else ()) - SCENARIOS.all_tags())
    if unknown:
        raise ValueError(f"no scenario has tag(s) {unknown}; tags in use: {', '.join(sorted(SCENARIOS.all_tags()))}")

    rows = [("name", "tags", "n_f", "d", "model", "control", "λ_min(B*_ff)", "seeds")]
    dists = []
    for r in describe(*(parse_query(args.tags) if args.tags else ())):
        lam = "per formation" if r["distribution"] else f"{r['lambda_min_Bff']:.4f}"
        rows.append(
            (
                r["name"],
                ",".join(r["tags"]),
                str(r["n_f"]),
                str(r["d"]),
                r["model"],
                f"{r['control_hz']:g} Hz",
                lam,
                str(r["seeds"]) + (" formations" if r["distribution"] else ""),
            )
        )
        if r["distribution"]:
            dists.append(r)
    widths = [max(len(row[k]) for row in rows) for k in range(len(rows[0]))]
    for row in rows:
        print("  ".join(c.ljust(w) for c, w in zip(row, widths)).rstrip())
    if dists:
        print(
            "\ndistributions (each seed one formation, NAME@SEED; declare your own with "
            "bearing_env.register_distribution):"
        )
        for r in dists:
            d = r["distribution"]
            print(
                f"  {r['name']}: "
                + ", ".join(f"{k}={v}" for k, v in d.items() if k not in ("name", "fields"))
                + (f", fields={d['fields']}" if d["fields"] else "")
            )
    print("\nbaselines: " + ", ".join(r.name for r in BASELINES))
    width = max(len(r.name) for r in BASELINES)
    for r in BASELINES:  # each with what its registration says it is
        print(f"  {r.name.ljust(width)}  {r.doc}")
    return 0
