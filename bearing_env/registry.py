"""Registries with tags (dm_control's suite style: a name, its factory, tags and seeds), and the scenario one.

One :class:`Registry` holds named factories with tags; a suite is a query over tags. Scenario
tags follow conventions every command understands:

- track: ``faithful``, ``nominal``, ``generalisation``, ``adaptation``, ``shift``, ``stress``
  (leaderboard tracks; ``faithful`` is also a rate);
- split: ``train`` (tuning and RL) or ``test`` (ranking only);
- dimension: ``2d`` or ``3d``; rate: ``faithful`` (control period ≤ 1 ms, where the paper's
  continuous-time law is sound) or ``sampled`` (100 Hz and slower: sampled-time stress);
- suites: ``default``, ``quick``, ``smoke`` (membership of a named suite).

``bearing_env.register_scenario(name, factory, tags=(...))`` adds a scenario from anywhere; with a
suite tag and a split tag it reaches ``bearing leaderboard`` (``--import your_module``).
"""

from __future__ import annotations

import functools
import re
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

TRACKS = ("faithful", "nominal", "generalisation", "adaptation", "shift", "stress")
TRACK_NOTES = {
    "faithful": "8 kHz control (0.125 ms): the paper's continuous-time laws at the coarsest step at which the "
    "exact law passes the step-halving check; scripted entries only (an RL policy decides every "
    "0.05 s: sampled time)",
    "nominal": "the paper's cases at 100 Hz (sampled time)",
    "generalisation": "a fresh formation per episode from the declared 2-D and 3-D distributions the train split "
    "draws from (other seeds), 100 Hz",
    "adaptation": "a fresh formation per episode whose followers' parameters differ from the nominal model and from "
    "each other (distributions shared with the train split), 100 Hz",
    "shift": "a fresh formation per episode from wider distributions than any train scenario (more followers, "
    "parameter factors outside the training range, accelerating leaders), 100 Hz",
    "stress": "noise, 20 Hz control, saturation, fast leaders, unmodelled dynamics (sampled-time stress)",
}


def track_note(track: str) -> str:
    """The track's note as a sentence (first letter upper-cased, the rest as written: "kHz", "RL")."""
    text = TRACK_NOTES[track]
    return text[:1].upper() + text[1:] + "."


SPLITS = ("train", "test")
RATES = ("faithful", "sampled")
FAITHFUL_MAX_DT = 1e-3  # s: the control period at or below which a scenario is "faithful"

TEST_SEEDS = tuple(range(1_000_000, 1_000_010))
TRAIN_SEEDS = tuple(range(10))
CONFIRMATION_SEEDS = tuple(range(5_000_000, 5_000_050))  # the confirmation set (`make confirm`): every test
#   distribution's members at these seeds, run once per regeneration of the board; no command tunes, trains,
#   selects or ranks a track on them (tests/test_distributions.py checks them against every seed the others use)


MAX_NAME = 100  # characters in a scenario, baseline or leaderboard entry name
NAME_CHARS = "A-Z a-z 0-9 _ . : + / = -"  # and '@' in entry names (a registry's '@' joins NAME@SEED)
_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.:+/=@-]*")


def safe_name(name, what: str = "name", at: bool = True) -> str:
    """``name`` if it is 1..MAX_NAME of the characters NAME_CHARS (with ``at``, also '@'), starting with a
    letter, digit or '_', else ValueError naming it. Names are written as they are into markdown tables, the
    HTML page and CSV files: a '|' or a newline would forge a table row, '<' markup, and a cell starting with
    '=', '+', '-' or '@' is a formula to a spreadsheet."""
    if (
        not isinstance(name, str)
        or not 1 <= len(name) <= MAX_NAME
        or not _NAME.fullmatch(name)
        or (not at and "@" in name)
    ):
        chars = NAME_CHARS + (" @" if at else "")
        raise ValueError(
            f"{what} {str(name)[: MAX_NAME + 20]!r} is not a safe name: 1 to {MAX_NAME} of the "
            f"characters {chars}, starting with a letter, a digit or '_'"
        )
    return name


@dataclass(frozen=True)
class Registered:
    """A named factory with tags and, for scenarios, evaluation seeds."""

    name: str
    factory: Callable[..., Any]
    tags: frozenset[str]
    seeds: tuple[int, ...] = ()
    doc: str = ""
    meta: Mapping[str, Any] = field(default_factory=dict)  # what a registry's readers need besides tags

    def has(self, *tags: str) -> bool:
        return set(tags) <= self.tags

    def _one_of(self, options: tuple[str, ...]) -> str | None:
        found = [t for t in options if t in self.tags]
        return found[0] if found else None

    @property
    def track(self) -> str | None:
        """The leaderboard track: a named track, else ``faithful`` for a faithful-rate scenario."""
        return self._one_of(tuple(t for t in TRACKS if t not in RATES)) or self._one_of(TRACKS)

    @property
    def split(self) -> str | None:
        return self._one_of(SPLITS)

    @property
    def distribution(self):
        """The FormationDistribution of a registered distribution (each seed one formation), else None."""
        return self.meta.get("distribution")


class Registry:
    """Named factories with tags. ``kind`` names what it holds, for error messages."""

    def __init__(self, kind: str):
        self.kind = kind
        self._items: dict[str, Registered] = {}
        self.listeners: list[Callable[[Registered], None]] = []  # called with every item registered from now on

    def register(
        self,
        name: str,
        factory: Callable[..., Any],
        *,
        tags: Iterable[str] = (),
        seeds: Iterable[int] | None = None,
        doc: str | None = None,
        replace: bool = False,
        meta: Mapping[str, Any] | None = None,
    ) -> Registered:
        """Add ``factory`` under ``name``; a name already taken raises unless ``replace``."""
        safe_name(name, f"{self.kind} name", at=False)
        if not callable(factory):
            raise ValueError(f"{self.kind} {name!r}: factory must be callable, got {type(factory).__name__}")
        if name in self._items and not replace:
            raise ValueError(f"{self.kind} {name!r} is already registered (pass replace=True to redefine it)")
        tags = frozenset(tags)
        for group in (tuple(t for t in TRACKS if t not in RATES), SPLITS, RATES):
            if len(tags & set(group)) > 1:
                raise ValueError(f"{self.kind} {name!r}: at most one of {group} in tags, got {sorted(tags)}")
        if seeds is None:
            seeds = TRAIN_SEEDS if "train" in tags else TEST_SEEDS
        seeds = tuple(seeds)
        if not all(isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in seeds):
            raise ValueError(f"{self.kind} {name!r}: seeds must be non-negative integers, got {seeds}")
        item = Registered(
            name, factory, tags, seeds, doc if doc is not None else (factory.__doc__ or "").strip(), dict(meta or {})
        )
        self._items[name] = item
        for listener in self.listeners:
            listener(item)
        return item

    def __contains__(self, name: str) -> bool:
        return name in self._items

    def __iter__(self):
        return iter(self._items.values())

    def get(self, name: str) -> Registered:
        if name not in self._items:
            raise ValueError(f"unknown {self.kind} {name!r}; registered: {', '.join(sorted(self._items))}")
        return self._items[name]

    def names(self, *tags: str) -> list[str]:
        return [r.name for r in self.query(*tags)]

    def query(self, *tags: str, exclude: Iterable[str] = ()) -> list[Registered]:
        """Entries carrying every tag in ``tags`` and none in ``exclude``, in registration order."""
        exclude = set(exclude)
        return [r for r in self._items.values() if r.has(*tags) and not (r.tags & exclude)]

    def all_tags(self) -> set[str]:
        return set().union(*(r.tags for r in self._items.values())) if self._items else set()


SCENARIOS = Registry("scenario")


def register_scenario(
    name: str,
    factory: Callable[[], Any],
    *,
    tags: Iterable[str] = (),
    seeds: Iterable[int] | None = None,
    replace: bool = False,
) -> Registered:
    """Register a scenario factory (no arguments, returns a Scenario) under ``name`` with tags."""
    return SCENARIOS.register(name, factory, tags=tags, seeds=seeds, replace=replace)


def register_distribution(
    name: str, distribution, *, tags: Iterable[str] = (), seeds: Iterable[int] | None = None, replace: bool = False
) -> Registered:
    """Register a :class:`~bearing_env.distributions.FormationDistribution` under ``name``: a scenario
    whose seeds are formations (seed s is member ``name@s``, one episode). Give a train and a test
    registration of one distribution disjoint seeds."""
    from .distributions import FormationDistribution

    if not isinstance(distribution, FormationDistribution):
        raise ValueError(f"distribution {name!r} must be a FormationDistribution, got {type(distribution).__name__}")
    seeds = None if seeds is None else tuple(seeds)
    if seeds == ():
        raise ValueError(f"distribution {name!r} needs at least one seed (one formation)")
    return SCENARIOS.register(
        name,
        functools.partial(_first_member, name),
        tags=tags,
        seeds=seeds,
        replace=replace,
        meta={"distribution": distribution},
        doc=f"formations of {distribution.name}",
    )


def member_names(item: Registered, limit: int | None = None) -> list[str]:
    """The names :func:`members` gives, without building a scenario."""
    seeds = item.seeds[:limit] if limit else item.seeds
    return [item.name] if item.distribution is None else [f"{item.name}@{s}" for s in seeds]


def members(item: Registered, limit: int | None = None) -> list[tuple[str, Any, tuple[int, ...]]]:
    """What a registered scenario runs, as (member name, Scenario, seeds): one scenario on its first
    ``limit`` seeds, or for a distribution its first ``limit`` formations, each on its own seed."""
    seeds = item.seeds[:limit] if limit else item.seeds
    if item.distribution is None:
        return [(item.name, make_scenario(item.name), tuple(seeds))]
    return [(name, _member(item, s), (s,)) for name, s in zip(member_names(item, limit), seeds)]


def _member(item: Registered, seed: int):
    """Formation ``seed`` of a registered distribution, named ``NAME@SEED`` by its registration."""
    return item.distribution.draw(seed, name=f"{item.name}@{seed}")  # the name member_names gives


def _first_member(name: str):
    """A distribution's factory: its first formation."""
    item = SCENARIOS.get(name)
    return _member(item, item.seeds[0])


def list_scenarios(*tags: str) -> list[str]:
    """Names of the registered scenarios carrying every given tag (all of them without tags)."""
    return SCENARIOS.names(*tags)


def rate_of(scenario) -> str:
    """``faithful`` (control period ≤ FAITHFUL_MAX_DT: the paper's continuous-time law) or ``sampled``:
    the one definition, which a scenario's rate tag is checked against."""
    return "faithful" if scenario.control_dt <= FAITHFUL_MAX_DT else "sampled"


def load_scenario(name: str):
    """(scenario, gains): a registered scenario by name with None, or a .json / .toml scenario file with its
    gains table (None if it has none)."""
    if str(name).endswith((".json", ".toml")):
        from .scenario_file import load_scenario_file

        return load_scenario_file(name)
    return make_scenario(name), None


def make_scenario(scenario="paper_case1", **overrides):
    """A registered scenario by name, a .json / .toml scenario file (bearing_env.scenario_file) or a
    Scenario as is, with field overrides."""
    from .scenarios import Scenario

    if isinstance(scenario, Scenario):
        base = scenario
    elif isinstance(scenario, (str, Path)) and str(scenario).endswith((".json", ".toml")):
        from .scenario_file import load_scenario_file

        base = load_scenario_file(scenario)[0]
    elif isinstance(scenario, str) and "@" in scenario:  # a member of a distribution: NAME@SEED
        name, _, seed = scenario.partition("@")
        item = SCENARIOS.get(name)
        if item.distribution is None or not seed.isdigit():
            raise ValueError(
                f"{scenario!r}: NAME@SEED names a member of a registered distribution "
                f"({', '.join(r.name for r in SCENARIOS if r.distribution is not None) or 'none'})"
            )
        base = _member(item, int(seed))
    elif isinstance(scenario, str):
        item = SCENARIOS.get(scenario)
        base = item.factory()
        if base.name != scenario:
            base = base.replace(name=scenario)
        tagged = item._one_of(RATES)
        if tagged is not None and tagged != rate_of(base):  # the tag must say what the control period is
            raise ValueError(
                f"scenario {scenario!r} is tagged {tagged!r} but its control period "
                f"{base.control_dt:g} s makes it {rate_of(base)!r} (faithful: <= {FAITHFUL_MAX_DT:g} s)"
            )
    else:
        raise ValueError(f"scenario must be a registered name or a Scenario, got {type(scenario).__name__}")
    return base.replace(**overrides) if overrides else base


def describe(*tags: str) -> list[dict]:
    """One row per registered scenario carrying every tag: name, tags, size, model, rate, the
    conditioning λ_min(B*_ff) and the number of evaluation seeds (``bearing scenarios``); for a
    distribution, the range of n_f, its first member's model and rate, the number of formations and
    the declaration."""
    from .core.geometry import lambda_min_Bff

    rows = []
    for r in SCENARIOS.query(*tags):
        s = make_scenario(r.name)
        dist = r.distribution
        rows.append(
            {
                "name": r.name,
                "tags": sorted(r.tags),
                "n_f": s.n_f if dist is None else "{}-{}".format(*dist.n_f),
                "d": s.d,
                "model": s.model.name,
                "control_hz": 1 / s.control_dt,
                "lambda_min_Bff": lambda_min_Bff(s.p_star_array, s.edges, s.n_l) if dist is None else None,
                "seeds": len(r.seeds),
                "distribution": None if dist is None else dist.describe(),
            }
        )
    return rows


def parse_query(text: str) -> tuple[str, ...]:
    """A suite query: a tag, or tags joined by ``+`` (all must hold), e.g. ``default``, ``3d+test``."""
    tags = tuple(t for t in text.split("+") if t)
    if not tags:
        raise ValueError(f"empty suite query {text!r}")
    return tags


def suite(query: str = "default", split: str = "test") -> list[Registered]:
    """Scenarios of a suite query and split; a query that matches nothing raises ValueError."""
    if split not in SPLITS:
        raise ValueError(f"split must be one of {SPLITS}, got {split!r}")
    tags = parse_query(query)
    unknown = set(tags) - SCENARIOS.all_tags()
    if unknown:
        raise ValueError(
            f"unknown suite {query!r}: no scenario has tag(s) {sorted(unknown)}; "
            f"tags in use: {', '.join(sorted(SCENARIOS.all_tags()))}"
        )
    items = SCENARIOS.query(*tags, split)
    if not items:
        raise ValueError(f"suite {query!r} has no {split} scenarios")
    return items
