"""What every command of the ``bearing`` CLI shares: argument types, help formatting, common options."""

from __future__ import annotations

import argparse
import math


def _count(minimum: int):
    """argparse type: an integer >= minimum (named in the error)."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"must be >= {minimum}, got {value}")
        return value

    parse.__name__ = f"integer >= {minimum}"
    return parse


def _number(positive: bool = False, nonnegative: bool = False):
    """argparse type: a finite float (optionally > 0 or >= 0)."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"must be finite, got {text}")
        if positive and value <= 0:
            raise argparse.ArgumentTypeError(f"must be > 0, got {text}")
        if nonnegative and value < 0:
            raise argparse.ArgumentTypeError(f"must be >= 0, got {text}")
        return value

    parse.__name__ = "positive number" if positive else "non-negative number" if nonnegative else "finite number"
    return parse


SEED, COUNT = _count(0), _count(1)
WORKERS = DEGREE = COUNT
POSITIVE, NONNEGATIVE, FINITE = _number(positive=True), _number(nonnegative=True), _number()


class Help(argparse.RawDescriptionHelpFormatter):
    """Descriptions keep their line breaks; every option with a value shows its default."""

    def _get_help_string(self, action):
        text = action.help or ""
        quiet = (
            action.default is None
            or action.default is False
            or action.default == []
            or action.default is argparse.SUPPRESS
            or isinstance(action, argparse._StoreFalseAction)
        )
        if "%(default)" in text or quiet or not action.option_strings:
            return text
        return f"{text} (default: %(default)s)"


def command(sub, name: str, summary: str, example: str, func):
    """A subcommand parser whose description is the summary and an example; ``func(args)`` runs it."""
    p = sub.add_parser(
        name,
        help=summary,
        description=f"{summary[0].upper()}{summary[1:]}.\n\nExample:\n  {example}",
        formatter_class=Help,
    )
    p.set_defaults(func=func)
    return p


def progress_arg(p) -> None:
    p.add_argument(
        "--no-progress",
        dest="progress",
        action="store_false",
        help="no progress bars (for logs); the one-line status messages stay",
    )


def trust_arg(p) -> None:
    p.add_argument(
        "--trust-checkpoint",
        action="store_true",
        help="allow unpickling the --policy checkpoint (runs code from the file; off by default: "
        "checkpoints are loaded as data and one that needs unpickling is refused)",
    )


def command_line(args) -> str:
    """The command as typed, for the records a command writes."""
    return "bearing " + " ".join(args.argv)
