"""Stage 1 of the pipeline, entries: what competes. A registered baseline, a ``module:factory``
controller, or RL checkpoints (a checkpoint, or a folder of them: one per training seed and d)."""
from __future__ import annotations

import functools
import importlib.util
import json
from dataclasses import dataclass
from pathlib import Path

from baselines import BASELINES, make_baseline

CHECKPOINT_DIR = Path(__file__).resolve().parent.parent / "agents" / "checkpoints"
KINDS = ("analytic", "external", "rl")  # registered baseline, module:factory, SB3 checkpoint


@dataclass(frozen=True)
class Entry:
    """A leaderboard entry; ``source`` is the baseline name, module:factory, checkpoint or folder."""

    name: str
    kind: str            # one of KINDS
    source: str
    trust: bool = False  # an RL checkpoint that may be unpickled (--trust-checkpoint)

    def checkpoints(self) -> list[Path]:
        p = Path(self.source)
        return sorted(p.glob("*.zip")) if p.is_dir() else [p]

    def load(self, checkpoint=None):
        if self.kind == "rl":
            from agents.checkpoint import RLPolicy

            return RLPolicy.load(checkpoint or self.checkpoints()[0], trust=self.trust)
        return make_baseline(self.source)

    def factories(self) -> list:
        """One policy factory per training run (RL: per checkpoint; otherwise the entry itself)."""
        if self.kind != "rl":
            return [self.load]
        return [functools.partial(self.load, c) for c in self.checkpoints()]


def analytic_entries() -> list[Entry]:
    """Every registered baseline (baselines.BASELINES)."""
    return [Entry(r.name, "analytic", r.name) for r in BASELINES]


def entries_from(policies=(), trust: bool = False) -> list[Entry]:
    """Entries for ``--policy`` values: registered names, ``module:factory`` or checkpoint paths
    (``trust``: user checkpoints may be unpickled)."""
    out = []
    for p in policies:
        if ":" in p and not Path(p).exists():
            make_baseline(p)  # fails now, with a clear message, rather than in a worker
            out.append(Entry(p, "external", p))
        elif p in BASELINES:
            out.append(Entry(p, "analytic", p))
        else:
            out += rl_entries([p], shipped=False, trust=trust)
    return out


def rl_entries(paths=(), shipped: bool = True, trust: bool = False) -> list[Entry]:
    """Shipped checkpoints (agents/checkpoints/: a *.zip, or a folder of them, one per training seed
    and d; skipped without the rl extra) plus user paths (a checkpoint or such a folder)."""
    user = [Path(p) for p in paths]
    shipped = shipped and importlib.util.find_spec("stable_baselines3") is not None
    found = ((sorted(CHECKPOINT_DIR.glob("*.zip")) + sorted(p for p in CHECKPOINT_DIR.iterdir() if p.is_dir()))
             if shipped and CHECKPOINT_DIR.is_dir() else []) + user
    out = []
    for p in found:
        if not p.exists():
            raise ValueError(f"--policy {p}: unknown baseline and no such checkpoint (a registered baseline, "
                             "module:factory, a checkpoint .zip or a folder of them)")
        zips = sorted(p.glob("*.zip")) if p.is_dir() else [p]
        if not zips:
            raise ValueError(f"--policy {p}: a folder with no checkpoint (*.zip) in it")
        names = set()
        for z in zips:
            cfg = z.with_suffix(".json")
            if not cfg.exists():
                raise ValueError(f"--policy {z}: missing config {cfg.name} beside it")
            try:
                names.add(json.loads(cfg.read_text()).get("name", z.stem))
            except (ValueError, AttributeError) as e:
                raise ValueError(f"--policy {z}: config {cfg.name} is not a JSON object ({e})") from None
        name = p.name if p.is_dir() else names.pop()
        out.append(Entry(f"rl:{name}", "rl", str(p), trust=trust and p in user))
    return out


def all_entries(policies=(), trust: bool = False) -> list[Entry]:
    """The leaderboard's field: every registered baseline, the shipped RL checkpoints, then
    ``policies`` (:func:`entries_from`) not already among them."""
    entries = analytic_entries() + rl_entries()
    return entries + [e for e in entries_from(policies, trust=trust) if e not in entries]


def validate(entries: list[Entry]) -> None:
    """Load every entry once, before any job runs: a corrupt checkpoint or a broken factory is
    reported now, naming the entry, not after the other jobs."""
    for e in entries:
        try:
            for make in e.factories():
                make()
        except (ValueError, ImportError, OSError, KeyError, TypeError) as err:
            raise ValueError(f"entry {e.name} ({e.source}): {err}") from None


__all__ = ["CHECKPOINT_DIR", "KINDS", "Entry", "all_entries", "analytic_entries", "entries_from", "rl_entries",
           "validate"]
