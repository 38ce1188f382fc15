"""The ``bearing`` command line: one module per command, each ``add(subparsers)`` (its arguments)
and ``run(args)`` (a call of the library function it drives, and printing).

Every command that takes ``--scenario`` accepts every registered scenario (``bearing scenarios``
lists them); ``--import MODULE`` (any command, repeatable) imports your module first so the
scenarios and baselines it registers are known. ``--policy`` takes a registered baseline, a
``module:factory`` or an RL checkpoint.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

from . import certify, leaderboard, rollout, scenarios, stability, train, tune, warmup
from .common import Help

COMMANDS = (scenarios, certify, train, tune, leaderboard, stability, warmup, rollout)


def build_parser() -> argparse.ArgumentParser:
    from bearing_env import __version__

    ap = argparse.ArgumentParser(
        prog="bearing",
        formatter_class=Help,
        description=(
            "Bearing-only formation control benchmark: scenarios, the paper's certificate, baselines, RL training, "
            "tuning and the leaderboard.\n\nExample:\n  bearing leaderboard --suite default --out results/leaderboard"
        ),
    )
    ap.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    ap.add_argument(
        "--import",
        dest="imports",
        action="append",
        default=[],
        metavar="MODULE",
        help="import MODULE first (it may register scenarios and baselines); repeatable",
    )
    sub = ap.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for c in COMMANDS:
        c.add(sub)
    return ap


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(argv)
    args.argv = argv
    if "" not in sys.path and os.getcwd() not in sys.path:  # a module:factory from the working folder, as with
        sys.path.append(os.getcwd())  # `python -m`, after the installed packages
    try:
        for m in args.imports:
            try:
                importlib.import_module(m)
            except ImportError as e:
                raise ValueError(f"--import {m}: {e}") from e
        return args.func(args)
    except ValueError as e:  # bad input: one clear line, no traceback
        print(f"bearing {args.command}: error: {e}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # the reader left (`bearing scenarios | head`): what it read is what it wanted
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # no second error while Python flushes
        return 0
    except OSError as e:  # an unwritable or missing path
        print(f"bearing {args.command}: error: {e.strerror or e}: {e.filename or ''}".rstrip(": "), file=sys.stderr)
        return 2
    except RuntimeError as e:  # a worker or a follower process that died or hung, named by the message
        print(f"bearing {args.command}: error: {e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:  # Ctrl-C: one line; staged output was never swapped in, shards are kept
        print(f"bearing {args.command}: interrupted; earlier output is unchanged", file=sys.stderr)
        return 130


__all__ = ["COMMANDS", "build_parser", "main"]
