"""Ship trained runs: ``python -m agents.ship RESULTS RUN [RUN ...]``.

Each RUN is a ``bearing train --seeds`` output folder ``RESULTS/RUN`` named ``ENTRY-dD`` (D = 2 or 3).
For every seed, its *selected* checkpoint (``best.zip``: best validation objective, not the last
one), once it passes :func:`gate` (not selected at step 0, no weights equal to another checkpoint's),
goes to ``agents/checkpoints/ENTRY/dD_seedK.zip`` with its config; the learning curves and the
per-seed summary go to ``docs/rl/``. An entry's folder is replaced whole, so no stale seed stays.
"""

from __future__ import annotations

import argparse
import re
import shutil
from pathlib import Path

from bearing_env.io import MANIFEST, load_json, staged_dir, write_json, write_manifest

ROOT = Path(__file__).resolve().parent.parent
CHECKPOINTS = ROOT / "agents" / "checkpoints"
DOCS = ROOT / "docs" / "rl"


def weights_digest(path: Path) -> str:
    """A hash of a checkpoint's weights: an SB3 zip's ``policy.pth`` member (not its metadata), else the file."""
    import hashlib
    import zipfile

    if path.suffix == ".zip":
        with zipfile.ZipFile(path) as z:
            return hashlib.sha256(z.read("policy.pth")).hexdigest()
    return hashlib.sha256(path.read_bytes()).hexdigest()


def gate(files: list[tuple[Path, int]], shipped: Path = CHECKPOINTS, replacing: tuple[str, ...] = ()) -> None:
    """The ship gate: refuse every checkpoint (path, selected step) that was selected at step 0 (its
    initialisation: it learned nothing on validation), or whose weights equal another checkpoint's
    (among ``files`` or already shipped, outside the entries being ``replacing``d); one ValueError
    naming each refused file."""
    problems, seen = [], {}
    for path in sorted(shipped.glob("*/*.zip")) + sorted(shipped.glob("*/*.pt")):
        if path.parent.name not in replacing:
            seen.setdefault(weights_digest(path), path)
    for path, step in files:
        if int(step) == 0:
            problems.append(f"{path}: selected at step 0, its initialisation (it did not improve on validation)")
        digest = weights_digest(path)
        if digest in seen:
            problems.append(f"{path}: the same weights as {seen[digest]}")
        seen.setdefault(digest, path)
    if problems:
        raise ValueError("ship gate: refusing\n  " + "\n  ".join(problems))


def ship(results: Path, runs: list[str], checkpoints: Path = CHECKPOINTS, docs: Path = DOCS) -> dict[str, list[Path]]:
    entries: dict[str, list[tuple[str, Path]]] = {}
    for run in runs:
        m = re.fullmatch(r"(.+)-d([23])", run)
        if m is None:
            raise ValueError(f"run {run!r}: expected a name ENTRY-d2 or ENTRY-d3")
        folder = results / run
        seeds = sorted(folder.glob("seed_*/best.zip"))
        if not seeds:
            raise ValueError(f"run {run!r}: no seed_*/best.zip under {folder}")
        for best in seeds:
            k = best.parent.name.removeprefix("seed_")
            entries.setdefault(m.group(1), []).append((f"d{m.group(2)}_seed{k}", best))
    gate(
        [
            (best, load_json(best.with_suffix(".json"), what="checkpoint config").get("timesteps", 0))
            for files in entries.values()
            for _, best in files
        ],
        checkpoints,
        replacing=tuple(entries),
    )
    shipped = {}
    for entry, files in entries.items():
        with staged_dir(checkpoints / entry, legacy=(MANIFEST,), protect=False) as tmp:
            for stem, best in files:
                shutil.copyfile(best, tmp / f"{stem}.zip")
                config = load_json(best.with_suffix(".json"), what="checkpoint config")
                last = best.parent / "model.json"  # the run's last checkpoint: every step it trained
                if "timesteps_run" not in config and last.exists():
                    config["timesteps_run"] = int(load_json(last, what="checkpoint config")["timesteps"])
                write_json(tmp / f"{stem}.json", config)
            write_manifest(tmp, command="python -m agents.ship", runs=[str(results / r) for r in runs])
        shipped[entry] = sorted((checkpoints / entry).glob("*.zip"))
    docs.mkdir(parents=True, exist_ok=True)
    for run in runs:
        shutil.copyfile(results / run / "seeds.json", docs / f"{run}_seeds.json")
        for curve in sorted((results / run).glob("seed_*/learning_curve.csv")):  # figure: benchmark.rl_report
            shutil.copyfile(curve, docs / f"{run}_{curve.parent.name}_{curve.name}")
    return shipped


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("results", type=Path, help="the folder holding the runs (make train: results/train)")
    ap.add_argument("runs", nargs="+", help="run folders named ENTRY-d2 / ENTRY-d3")
    args = ap.parse_args(argv)
    for entry, files in ship(args.results, args.runs).items():
        print(f"{entry}: {len(files)} checkpoints -> {CHECKPOINTS / entry}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
