"""How long each extra takes to install: a fresh venv per extra, ``pip install -e '.[EXTRA]'``.

    python speed/bench_install.py --out docs/install_times.md [--extras rl torchrl ...]

The pip cache is whatever the machine has (warm after `make test`); the time includes creating the
venv and upgrading pip. One run per extra; the machine is named in the output.
"""

from __future__ import annotations

import argparse
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
EXTRAS = ["", "rl", "dev", "video", "tune", "torchrl", "benchmarl", "ray", "rllib"]
AFTER = {"benchmarl": ["benchmarl==1.5.2"]}  # installed with --no-deps after the extra (pyproject)


def install(extra: str, where: Path) -> float:
    t0 = time.perf_counter()
    venv = where / (extra or "base")
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    pip = [str(venv / "bin" / "python"), "-m", "pip", "install", "-q"]
    subprocess.run(pip + ["--upgrade", "pip"], check=True)
    subprocess.run(
        pip + ["-c", str(ROOT / "constraints.txt"), "-e", f"{ROOT}[{extra}]" if extra else str(ROOT)], check=True
    )
    if extra in AFTER:
        subprocess.run(pip + ["--no-deps"] + AFTER[extra], check=True)
    return time.perf_counter() - t0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=None, help="write the table here (markdown)")
    ap.add_argument("--extras", nargs="+", default=EXTRAS, help="extras to time ('' = the base package)")
    args = ap.parse_args(argv)
    rows = []
    with tempfile.TemporaryDirectory(prefix="bench_install_") as tmp:
        for extra in args.extras:
            dt = install(extra, Path(tmp))
            rows.append((extra or "(base)", dt))
            print(f"{extra or '(base)'}: {dt:.0f} s", flush=True)
    text = (
        "\n".join(
            [
                "# Install time per extra (`python speed/bench_install.py`)",
                "",
                f"Machine: {platform.machine()}, {platform.python_version()}, "
                f"{__import__('os').cpu_count()} cores; pip cache warm; one run each; a fresh venv per extra, "
                "creation and pip upgrade included.",
                "",
                "| extra | wall time (s) |",
                "|---|---:|",
            ]
            + [f"| {e} | {t:.0f} |" for e, t in rows]
        )
        + "\n"
    )
    if args.out:
        sys.path.insert(0, str(ROOT))
        from bearing_env.io import write_text

        write_text(args.out, text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
