"""Stage 1 of the pipeline, entries: what competes. A registered baseline, a ``module:factory``
controller, or RL checkpoints (a checkpoint, or a folder of them: one per training seed and d).

Kinds: ``analytic`` (a baseline this project ships; its code runs in the evaluator, fused),
``external`` (a ``module:factory`` or a baseline a plugin registered: code the project does not
ship, evaluated one follower per sandboxed process by :mod:`benchmark.harness`), ``rl`` (checkpoints
loaded as data and evaluated by the project's own forward pass: SB3 zips, :mod:`agents.checkpoint`;
TorchRL/BenchMARL ``.pt`` files and RLlib module folders, :mod:`agents.foreign`)."""

from __future__ import annotations

import functools
import importlib.util
from dataclasses import dataclass
from pathlib import Path

from agents.foreign import is_foreign as _foreign  # numpy only: torch is imported when an actor is read
from agents.foreign import read_config
from baselines import BASELINES, make_baseline, shipped
from bearing_env import checks
from bearing_env.io import load_json
from bearing_env.registry import safe_name

CHECKPOINT_DIR = Path(__file__).resolve().parent.parent / "agents" / "checkpoints"
KINDS = ("analytic", "external", "rl")  # registered baseline, module:factory, RL checkpoint (SB3, TorchRL, RLlib)


@dataclass(frozen=True)
class Entry:
    """A leaderboard entry; ``source`` is the baseline name, module:factory, checkpoint or folder."""

    name: str
    kind: str  # one of KINDS
    source: str
    trust: bool = False  # an RL checkpoint that may be unpickled (--trust-checkpoint)
    imports: tuple[str, ...] = ()  # external: the plugin modules its follower processes import first

    def __post_init__(self):
        safe_name(self.name, f"entry name (from {str(self.source)[:200]!r})")

    def checkpoints(self) -> list[Path]:
        p = Path(self.source)
        if p.is_dir() and not _foreign(p):  # a folder: one SB3 zip, or one .pt, per training seed and d
            return sorted(p.glob("*.zip")) or sorted(p.glob("*.pt"))
        return [p]

    def load(self, checkpoint=None):
        if self.kind == "rl":
            path = checkpoint or self.checkpoints()[0]
            if _foreign(path):
                from agents.foreign import ForeignActor

                return ForeignActor.load(path)
            from agents.checkpoint import RLPolicy

            return RLPolicy.load(path, trust=self.trust)
        if self.kind == "external":
            from .harness import IsolatedPolicy

            return IsolatedPolicy(self.source, self.imports)
        return make_baseline(self.source)

    def factories(self) -> list:
        """One policy factory per training run (RL: per checkpoint; otherwise the entry itself)."""
        if self.kind != "rl":
            return [self.load]
        return [functools.partial(self.load, c) for c in self.checkpoints()]


def _baseline(name: str, imports=()) -> Entry:
    return Entry(name, "analytic", name) if shipped(name) else Entry(name, "external", name, imports=tuple(imports))


def analytic_entries(imports=()) -> list[Entry]:
    """Every registered baseline (baselines.BASELINES); those a plugin registered are ``external``."""
    return [_baseline(r.name, imports) for r in BASELINES]


def _findable(module: str, policy: str) -> None:
    """A ``module:factory``'s top-level module must lie on the import path (the followers get this process's),
    found without running any of its code: else a ValueError now, before any process starts."""
    import sys

    top = module.partition(".")[0]
    try:
        found = importlib.util.find_spec(top) is not None
    except (ImportError, ValueError):
        found = False
    if not found:
        folders = [p or "." for p in sys.path if p]
        raise ValueError(
            f"policy {policy!r}: no module {top!r} in the working folder or on the import path "
            f"({len(folders)} folders: {', '.join(folders[:3])}, ...): run from the folder that "
            "holds it, or add its folder to PYTHONPATH"
        )


def entries_from(policies=(), trust: bool = False, imports=()) -> list[Entry]:
    """Entries for ``--policy`` values: registered names, ``module:factory`` or checkpoint paths
    (``trust``: user checkpoints may be unpickled). A ``module:factory`` is not imported here: its
    code runs in the follower processes only (:func:`validate` tries it there)."""
    out = []
    for p in policies:
        if ":" in p and not Path(p).exists():
            module, _, attr = p.partition(":")
            if not module or not attr:
                raise ValueError(f"policy {p!r}: expected module:factory (e.g. mypkg.control:make_lqr)")
            out.append(Entry(p, "external", p, imports=tuple(imports)))  # its name checked first
            _findable(module, p)
        elif p in BASELINES:
            out.append(_baseline(p, imports))
        else:
            out += rl_entries([p], shipped=False, trust=trust)
    return out


def rl_entries(paths=(), shipped: bool = True, trust: bool = False) -> list[Entry]:
    """Shipped checkpoints (agents/checkpoints/: a *.zip, or a folder of them, one per training seed
    and d; skipped without the rl extra) plus user paths (a checkpoint or such a folder)."""
    user = [Path(p) for p in paths]
    shipped = shipped and importlib.util.find_spec("stable_baselines3") is not None
    found = (
        (sorted(CHECKPOINT_DIR.glob("*.zip")) + sorted(p for p in CHECKPOINT_DIR.iterdir() if p.is_dir()))
        if shipped and CHECKPOINT_DIR.is_dir()
        else []
    ) + user
    out = []
    for p in found:
        if not p.exists():
            raise ValueError(
                f"--policy {p}: unknown baseline and no such checkpoint (a registered baseline, "
                "module:factory, a checkpoint .zip or a folder of them, a TorchRL/BenchMARL .pt, "
                "an RLlib module folder)"
            )
        if _foreign(p):  # its name from its JSON; the weights are read by validate()
            out.append(Entry(f"rl:{read_config(p)['name']}", "rl", str(p)))
            continue
        zips = sorted(p.glob("*.zip")) if p.is_dir() else [p]
        if not zips and sorted(p.glob("*.pt")):  # a folder of TorchRL/BenchMARL actors, one per training seed
            out.append(Entry(f"rl:{p.name}", "rl", str(p)))
            continue
        if not zips:
            raise ValueError(f"--policy {p}: a folder with no checkpoint (*.zip or *.pt) in it")
        names = set()
        for z in zips:
            cfg = z.with_suffix(".json")
            if not cfg.exists():
                raise ValueError(f"--policy {z}: missing config {cfg.name} beside it")
            config = load_json(cfg, what=f"--policy {z}: config")
            if not isinstance(config, dict):
                raise ValueError(f"--policy {z}: config {cfg.name} is not a JSON object")
            names.add(str(config.get("name", z.stem)))
        name = p.name if p.is_dir() else names.pop()
        out.append(Entry(f"rl:{name}", "rl", str(p), trust=trust and p in user))
    return out


def submissions(entries: list[Entry], imports=()) -> set[str]:
    """The names of the entries the project does not ship (code, plugin baselines, user checkpoints):
    the ones a private draw ranks."""
    shipped = {e.name for e in analytic_entries(imports) + rl_entries() if e.kind != "external"}
    return {e.name for e in entries if e.name not in shipped}


def all_entries(policies=(), trust: bool = False, imports=()) -> list[Entry]:
    """The leaderboard's field: every registered baseline, the shipped RL checkpoints, then
    ``policies`` (:func:`entries_from`) not already among them."""
    entries = analytic_entries(imports) + rl_entries()
    entries += [e for e in entries_from(policies, trust=trust, imports=imports) if e not in entries]
    names: dict[str, Entry] = {}
    for e in entries:
        if e.name in names:
            raise ValueError(
                f"two entries are named {e.name!r} ({names[e.name].source} and {e.source}): rename one "
                "(a checkpoint's name is its config's 'name' or its folder's); entries are never pooled"
            )
        names[e.name] = e
    return entries


def _training(record, where) -> dict:
    """A foreign checkpoint's ``training`` record with the fields :func:`conditions` and the report read, checked
    (ValueError naming ``where`` and the field)."""
    checks.integer(record.get("frames"), f"{where}: training.frames", minimum=0)
    for key in ("episodes", "wall_time_s"):
        checks.real(record.get(key), f"{where}: training.{key}", nonnegative=True)
    for key in ("algorithm", "library"):
        safe_name(record.get(key), f"{where}: training.{key}")
    checks.seed(record.get("seed"), f"{where}: training.seed")
    return record


def _sb3_run(config: dict, where) -> tuple[int, float, float]:
    """(steps run, wall seconds, world-episodes) of an SB3 checkpoint config, its fields checked (ValueError
    naming ``where`` and the field): what :func:`conditions` and the report read."""
    from agents.budget import episodes_played

    key = "timesteps_run" if "timesteps_run" in config else "timesteps"
    steps = checks.integer(config.get(key, 0), f"{where}: {key}", minimum=0)
    wall = checks.real(config.get("wall_time_s", 0.0), f"{where}: wall_time_s", nonnegative=True)
    checks.seed(config.get("seed"), f"{where}: seed")
    if not steps:
        return steps, wall, 0.0
    checks.integer(config.get("num_worlds"), f"{where}: num_worlds", minimum=1, maximum=checks.MAX_WORLDS)
    checks.integer(config.get("rows"), f"{where}: rows", minimum=1)
    names = config.get("scenarios")
    if not isinstance(names, list) or not names or not all(isinstance(n, str) for n in names):
        raise ValueError(
            f"{where}: scenarios must be a list of the scenario names it trained on, got {str(names)[:80]}"
        )
    if not isinstance(config.get("overrides", {}), dict):
        raise ValueError(f"{where}: overrides must be an object of scenario fields")
    try:
        episodes = float(episodes_played(config)(steps))
    except (TypeError, KeyError) as e:
        raise ValueError(f"{where}: scenarios/overrides do not build its training scenarios ({e})") from None
    return steps, wall, episodes


def conditions(entry: Entry) -> dict:
    """What an entry was given, for the table: its tuning or training budget (``budget``; wall minutes on
    this project's 2-core machines where recorded) and a force bound of its own below the scenario's
    u_max (``force_bound``, N per axis), if it has one. A record's field of the wrong kind is a ValueError
    naming the file and the field (:func:`validate` calls this before any job runs)."""
    if entry.kind == "external":
        return {"budget": "not stated (submitted)", "force_bound": None}
    if entry.kind == "rl" and all(_foreign(c) for c in entry.checkpoints()):
        records = []
        for c in entry.checkpoints():
            r = read_config(c).get("training")
            records.append(_training(r, f"checkpoint {c}") if r else r)
        if not all(records):
            return {"budget": "not stated (submitted)", "force_bound": None}
        frames = max(int(r["frames"]) for r in records)
        episodes = sum(float(r["episodes"]) for r in records)
        minutes = sum(float(r["wall_time_s"]) for r in records) / 60
        return {
            "budget": f"{len(records)} runs (one per training seed) × {frames / 1e6:.1f}M frames "
            f"(≥{episodes:.0f} episodes in all), {records[0]['algorithm']} through "
            f"{records[0]['library']}, no hyperparameter search, {minutes:.0f} min",
            "force_bound": None,
        }
    if entry.kind == "rl":
        configs = [load_json(c.with_suffix(".json"), what="checkpoint config") for c in entry.checkpoints()]
        runs = [
            _sb3_run(cfg, f"checkpoint config {c.with_suffix('.json')}") for cfg, c in zip(configs, entry.checkpoints())
        ]
        steps = max(r[0] for r in runs)  # older configs: selected at
        minutes = sum(r[1] for r in runs) / 60
        bound = (
            None
            if any(c.get("base") for c in configs)
            else max(float(c["action_scale"]) * float(c.get("action_bound", 1.0)) for c in configs)
        )
        from agents.search import shipped
        from agents.ship import CHECKPOINTS

        episodes = sum(r[2] for r in runs)
        ours = all(
            c.resolve().parent == (CHECKPOINTS / entry.name.removeprefix("rl:")).resolve() for c in entry.checkpoints()
        )  # a search chose the recipe of the shipped checkpoints only
        searches = shipped(entry.name) if ours else []
        search = (
            "no hyperparameter search"
            if not searches
            else "an optuna search of its recipe: "
            + " + ".join(
                f"{r.get('d', '?')}-D {r['budget']['trials']} trials ({r['budget']['env_steps'] / 1e6:.0f}M steps, "
                f"{r['budget']['episodes']:.0f} episodes, {r['budget']['cpu_minutes']:.0f} CPU min; best: trial "
                f"{r['best']['trial']}{', the recipe' if r['best']['trial'] == 0 else ''})"
                for r in searches
            )
        )
        return {
            "budget": f"{len(configs)} runs (one per training seed and d) × ≤{steps / 1e6:.1f}M steps "
            f"(≥{episodes:.0f} episodes in all), {search}, {minutes:.0f} min",
            "force_bound": bound,
        }
    from baselines import BASELINES, tuned_dimensions, tuned_path

    if "tuned" not in BASELINES.get(entry.source).tags:
        return {"budget": "none (default gains)", "force_bound": None}
    record = load_json(tuned_path(entry.source.removesuffix("-tuned")), what="tuning record")
    dims = tuned_dimensions(record)
    parts = [f"{d}-D {int(r['budget'])} trials × {int(r['episodes'])} train episodes" for d, r in dims.items()]
    total = sum(int(r["budget"]) * int(r["episodes"]) for r in dims.values())
    return {
        "budget": f"{'; '.join(parts)} ({total} episodes), {record['wall_time_s'] / 60:.0f} min",
        "force_bound": None,
    }


VALIDATION_SCENARIO = "smoke_case1"


def validate(entries: list[Entry]) -> None:
    """Load every entry once, before any job runs: a corrupt checkpoint, a broken factory or a record
    :func:`conditions` cannot read (the table's budget column) is reported now, naming the entry, not
    after the other jobs. An external entry is reset and acts once on ``VALIDATION_SCENARIO``, in its
    follower processes."""
    import numpy as np

    from bearing_env import VectorBearingEnv
    from bearing_env.policy import spec_of

    for e in entries:
        try:
            for make in e.factories():
                policy = make()
                if e.kind == "external":
                    env = VectorBearingEnv(VALIDATION_SCENARIO)
                    obs, _ = env.reset(seed=[0])
                    policy.reset(spec_of(env), 1, [0])
                    policy.act(obs, np.ones(1, dtype=bool))
                    policy.close()
            conditions(e)
        except (ValueError, ImportError, OSError, KeyError, TypeError, RuntimeError) as err:
            raise ValueError(f"entry {e.name} ({e.source}): {err}") from None


__all__ = [
    "CHECKPOINT_DIR",
    "KINDS",
    "Entry",
    "all_entries",
    "analytic_entries",
    "conditions",
    "entries_from",
    "submissions",
    "rl_entries",
    "validate",
]
