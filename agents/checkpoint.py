"""A trained SB3 checkpoint as a ``bearing_env.policy.Policy``.

``RLPolicy.load(path)`` reads ``path`` (the SB3 zip) and the config JSON beside it; ``act`` runs
the model deterministically on observations only, handling frame stacking, observation
normalisation and recurrent state through ``episode_start``. A checkpoint trained on another
observation layout is refused.

Checkpoints are data, not code. An SB3 zip stores some entries (policy class, spaces, schedules,
buffers) with cloudpickle, and unpickling runs whatever the file says. ``load`` never unpickles:
every serialized entry is rebuilt from the JSON config (``rebuilt_entries``) and handed to SB3 as
``custom_objects``; the network weights are read by SB3 with ``torch.load(weights_only=True)``.
A zip with a serialized entry not in that list, or whose pickled entries (read statically with
``pickletools``, never executed) name a module outside ``SAFE_MODULES``, is refused unless the
caller passes ``trust=True`` (``--trust-checkpoint`` on the CLI), which uses SB3's own loader.
"""

from __future__ import annotations

import base64
import copy
import functools
import hashlib
import json
import math
import pickletools
import zipfile
from pathlib import Path

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.vec_env.stacked_observations import StackedObservations

from bearing_env import checks
from bearing_env.core.sensing import FEATURES, ObservationLayout
from bearing_env.io import LARGE_FILE, atomic_path, bounded_file, load_json, read_bounded, write_json
from bearing_env.policy import PolicySpec, check_episode_start, check_observation

from .algos import algo
from .compiled import RESIDUALS, set_law, set_rollout
from .features import ActionMap
from .memory import GATE_EPS, BearingIntegral, integral_mode
from .vec_env import repeats


def algo_class(name: str):
    """The SB3 class of the registered algorithm ``name`` (agents.algos)."""
    return algo(name).load()


def config_path(path) -> Path:
    return Path(path).with_suffix(".json")


SAFE_MODULES = ("stable_baselines3.", "sb3_contrib.", "gymnasium.spaces.", "numpy", "collections", "agents.")


# Sizes a checkpoint config may state, checked before anything is built from it (SB3 builds every layer,
# with an orthogonal initialisation costing width³, before it reads a weight): the shipped recipes use
# 7 neighbour slots and layers 64-128 wide; past these a file of a few KB would cost minutes and GBs.
MAX_DEGREE = checks.MAX_AGENTS - 1  # layout.max_degree: neighbour slots (as VectorBearingEnv's obs_max_degree)
MAX_WIDTH = 1024  # units in one layer (net_arch entries, lstm_hidden_size)
MAX_LAYERS = 16  # layers in one of net_arch's chains (pi, vf, qf), LSTM layers
MAX_CRITICS = 8  # SAC's n_critics
MAX_PARAMETERS = 1 << 23  # the policy's weights in all, estimated from the config (float32: 32 MB)
POLICY_KWARGS = (
    "net_arch",
    "log_std_init",
    "ortho_init",
    "lstm_hidden_size",
    "n_lstm_layers",
    "shared_lstm",
    "enable_critic_lstm",
    "n_critics",
    "use_sde",
    "full_std",
    "use_expln",
    "squash_output",
    "share_features_extractor",
)  # the policy keyword arguments a config may give (JSON values only)


def _chain(widths, what: str) -> list[int]:
    if not isinstance(widths, list) or len(widths) > MAX_LAYERS:
        raise ValueError(f"{what} must be a list of at most {MAX_LAYERS} layer widths, got {str(widths)[:80]}")
    return [checks.integer(w, f"{what}[{k}]", minimum=1, floats=False, maximum=MAX_WIDTH) for k, w in enumerate(widths)]


def _parameters(n_in: int, widths: list[int], n_out: int) -> int:
    sizes = [n_in, *widths, n_out]
    return sum((a + 1) * b for a, b in zip(sizes, sizes[1:]))


def check_config(config: dict, where) -> ObservationLayout:
    """Every size ``config`` states checked against the limits above (ValueError naming ``where`` and the
    field) before anything is allocated from it; returns its observation layout."""

    def bad(field, why):
        return ValueError(f"checkpoint config {where}: {field} {why}")

    checks.integer(
        config.get("frame_stack", 1),
        f"checkpoint config {where}: frame_stack",
        minimum=1,
        maximum=checks.MAX_FRAME_STACK,
    )
    layout = config.get("layout")
    if not isinstance(layout, dict):
        raise bad("layout", f"must be an object with max_degree and d, got {str(layout)[:80]}")
    degree = checks.integer(
        layout.get("max_degree"),
        f"checkpoint config {where}: layout.max_degree",
        minimum=0,
        floats=False,
        maximum=MAX_DEGREE,
    )
    d = layout.get("d")
    if d not in (2, 3) or isinstance(d, bool):
        raise bad("layout.d", f"must be 2 or 3, got {d!r}")
    lay = ObservationLayout(degree, d)
    if "size" in layout and layout["size"] != lay.size:
        raise bad("layout.size", f"{layout['size']!r} is not the size of {degree} slots in {d}-D ({lay.size})")
    features = config.get("features", "all")
    if features not in FEATURES:
        raise bad("features", f"{features!r} is not one of {list(FEATURES)}")
    for key in ("action_scale", "action_bound", "gate_eps"):
        if config.get(key) is not None:
            checks.real(config[key], f"checkpoint config {where}: {key}", positive=True)
    if config.get("decision_period") is not None:
        checks.real(config["decision_period"], f"checkpoint config {where}: decision_period", positive=True)
    integral_mode(config.get("integral"))
    hyper = config.get("hyperparameters", {})
    if not isinstance(hyper, dict):
        raise bad("hyperparameters", "must be an object")
    if "clip_range" in hyper:
        checks.real(hyper["clip_range"], f"checkpoint config {where}: hyperparameters.clip_range", positive=True)
    pk = hyper.get("policy_kwargs", {})
    if not isinstance(pk, dict):
        raise bad("hyperparameters.policy_kwargs", "must be an object")
    unknown = sorted(set(pk) - set(POLICY_KWARGS))
    if unknown:
        raise bad(
            "hyperparameters.policy_kwargs",
            f"has key(s) {unknown} this loader does not take; it takes {', '.join(POLICY_KWARGS)}",
        )
    n_in = len(lay.features(features)) * int(config.get("frame_stack", 1)) + (d if config.get("integral") else 0)
    if config.get("policy", "mlp") == "deepsets":
        n_in = 2 * d + (d if config.get("integral") else 0) + 64  # BearingSetExtractor's features
    pkf = f"checkpoint config {where}: hyperparameters.policy_kwargs"
    arch = pk.get("net_arch", [64, 64])
    if isinstance(arch, dict):
        if set(arch) - {"pi", "vf", "qf"}:
            raise bad(
                "hyperparameters.policy_kwargs.net_arch",
                f"has chain(s) {sorted(set(arch) - {'pi', 'vf', 'qf'})}; chains are pi, vf and qf",
            )
        chains = {k: _chain(v, f"{pkf}.net_arch.{k}") for k, v in arch.items()}
    else:  # one list: the actor's and the critic's chain alike
        chains = dict.fromkeys(("pi", "vf"), _chain(arch, f"{pkf}.net_arch"))
    critics = checks.integer(pk.get("n_critics", 2), f"{pkf}.n_critics", minimum=1, floats=False, maximum=MAX_CRITICS)
    hidden = checks.integer(
        pk.get("lstm_hidden_size", 0), f"{pkf}.lstm_hidden_size", minimum=0, floats=False, maximum=MAX_WIDTH
    )
    lstm_layers = checks.integer(
        pk.get("n_lstm_layers", 1), f"{pkf}.n_lstm_layers", minimum=1, floats=False, maximum=MAX_LAYERS
    )
    if "log_std_init" in pk:
        checks.real(pk["log_std_init"], f"{pkf}.log_std_init")
    kind = algo(config.get("algo"))
    first = hidden if kind.recurrent and hidden else n_in
    total = sum(_parameters(first, w, d) for w in chains.values()) * (critics if kind.off_policy else 1)
    total += 2 * 4 * hidden * (n_in + hidden + 2) * lstm_layers  # an actor's and a critic's LSTM at most
    if total > MAX_PARAMETERS:
        raise bad(
            "hyperparameters.policy_kwargs",
            f"describes a network of about {total} weights; at most {MAX_PARAMETERS} are read",
        )
    rms = config.get("obs_rms")
    if rms is not None:
        if not isinstance(rms, dict) or any(k not in rms for k in ("mean", "var", "epsilon", "clip")):
            raise bad("obs_rms", "must be an object with mean, var, epsilon and clip")
        for k in ("mean", "var"):
            a = rms[k]
            if (
                not isinstance(a, list)
                or not 1 <= len(a) <= n_in
                or not all(isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in a)
            ):
                raise bad(f"obs_rms.{k}", f"must be a list of at most {n_in} finite numbers (one per input)")
        checks.real(rms["epsilon"], f"checkpoint config {where}: obs_rms.epsilon", positive=True)
        checks.real(rms["clip"], f"checkpoint config {where}: obs_rms.clip", positive=True)
    return lay


def obs_rms_of(venv) -> dict | None:
    """A VecNormalize's observation statistics as a config's ``obs_rms`` (None for anything else)."""
    from stable_baselines3.common.vec_env import VecNormalize

    if not isinstance(venv, VecNormalize) or not venv.norm_obs:
        return None
    return {
        "mean": venv.obs_rms.mean.tolist(),
        "var": venv.obs_rms.var.tolist(),
        "epsilon": venv.epsilon,
        "clip": venv.clip_obs,
    }


def describe(model, env, path, *, name: str | None = None, vec_normalize=None) -> Path:
    """Save an SB3 ``model`` trained outside ``bearing train`` as a leaderboard entry: ``path`` (.zip) and the
    JSON beside it that ``bearing leaderboard --policy path`` reads. ``env`` is the
    :class:`agents.vec_env.FollowerVecEnv` it was trained on (the observation layout and features, the
    action scale and bound, the decision period, a residual's base come from it); ``vec_normalize``: the
    VecNormalize it was trained behind, if any (its observation statistics are what the policy reads)."""
    from .algos import ALGOS
    from .features import BearingSetExtractor

    kind = next((a for a in ALGOS.values() if type(model) is a.load()), None)
    if kind is None:
        raise ValueError(f"{type(model).__name__} is not an algorithm of agents.algos.ALGOS ({', '.join(ALGOS)})")
    if vec_normalize is not None and obs_rms_of(vec_normalize) is None:
        raise ValueError(
            "vec_normalize is not a VecNormalize of observations: give it only if the model read normalised ones"
        )
    fx = getattr(model.policy, "features_extractor", None)
    deepsets = isinstance(fx, BearingSetExtractor)
    layout, m = env.layout, env.maps[0]
    kwargs = {k: v for k, v in model.policy_kwargs.items() if k in POLICY_KWARGS}
    config = {
        "name": name or Path(path).stem,
        "algo": kind.name,
        "policy": "deepsets" if deepsets else "mlp",
        "layout": {"max_degree": layout.max_degree, "d": layout.d, "size": layout.size},
        "features": env.features,
        "action_scale": m.scale,
        "action_bound": m.bound,
        "base": env.base,
        "gate_eps": env.gate_eps,
        "decision_period": env.decision_period,
        "frame_stack": 1,
        "integral": bool(deepsets and fx.memory),
        "normalize": vec_normalize is not None,
        "obs_rms": obs_rms_of(vec_normalize),
        "hyperparameters": {"policy_kwargs": kwargs},
        "trained": "outside bearing train (agents.checkpoint.describe)",
    }
    if env.base is not None:
        from baselines import tuned_gains

        config["base_gains"] = tuned_gains(env.base)
    path = Path(path).with_suffix(".zip")
    with atomic_path(path) as tmp:
        model.save(tmp)
    write_json(config_path(path), config)
    check_config(config, config_path(path))
    return path


def policy_name(name: str) -> str:
    """The SB3 policy class name the registered algorithm ``name`` is built with."""
    return algo(name).policy


def policy_kwargs(config: dict) -> dict:
    """The policy's keyword arguments, from a checkpoint config: the JSON ones plus, for a
    ``deepsets`` policy, its features extractor (a class, which SB3 would otherwise pickle)."""
    pk = dict(config.get("hyperparameters", {}).get("policy_kwargs", {}))
    if config.get("policy", "mlp") == "deepsets":
        from .features import BearingSetExtractor

        pk.update(
            features_extractor_class=BearingSetExtractor,
            features_extractor_kwargs=dict(d=int(config["layout"]["d"]), integral=bool(config.get("integral"))),
        )
    return pk


def rebuilt_entries(config: dict) -> dict:
    """What an SB3 zip pickles, rebuilt from the config: the inference path needs only the policy
    class and the two spaces; schedules, buffers and the last rollout are training state."""
    from stable_baselines3.common.utils import ConstantSchedule

    name = config["algo"]
    layout = ObservationLayout(int(config["layout"]["max_degree"]), int(config["layout"]["d"]))
    n_in = len(layout.features(config.get("features", "all"))) * int(config.get("frame_stack", 1)) + (
        layout.d if config.get("integral") else 0
    )
    hyper = config.get("hyperparameters", {})
    pk = policy_kwargs(config)
    if not algo(name).off_policy:  # every weight is read from the file: no orthogonal initialisation (width³) first
        pk["ortho_init"] = False
    return {
        "policy_class": algo_class(name).policy_aliases[policy_name(name)],
        "observation_space": spaces.Box(-np.inf, np.inf, (n_in,), np.float32),
        "action_space": spaces.Box(-1.0, 1.0, (layout.d,), np.float32),
        "lr_schedule": ConstantSchedule(0.0),
        "policy_kwargs": pk,
        "clip_range": float(hyper.get("clip_range", 0.2)),
        "train_freq": 1,
        "rollout_buffer_class": None,
        "replay_buffer_class": None,
        "_last_obs": None,
        "_last_episode_starts": None,
        "_last_original_obs": None,
        "_last_lstm_states": None,
        "ep_info_buffer": None,
        "ep_success_buffer": None,
        # counts the zip states in plain JSON that size training buffers SB3 allocates on load: inference
        # needs none of them, so a file cannot ask for a 1e10-step rollout buffer
        "n_envs": 1,
        "n_steps": 1,
        "buffer_size": 1,
    }


def pickled_globals(payload: bytes) -> set[str]:
    """Modules and names a pickle would import, read from its opcodes without running it.
    A global whose name cannot be resolved statically is reported as '?'."""
    found, strings, memo = set(), [], {}
    for op, arg, _ in pickletools.genops(payload):
        if op.name == "GLOBAL":
            found.add(arg.replace(" ", "."))
        elif op.name == "STACK_GLOBAL":
            found.add(".".join(strings[-2:]) if len(strings) >= 2 and None not in strings[-2:] else "?")
        elif "UNICODE" in op.name or op.name in ("STRING", "BINSTRING", "SHORT_BINSTRING"):
            strings.append(arg)
        elif op.name == "MEMOIZE":
            memo[len(memo)] = strings[-1] if strings else None
        elif op.name in ("BINGET", "LONG_BINGET", "GET"):
            strings.append(memo.get(arg))
        elif op.name in ("BINPUT", "LONG_BINPUT", "PUT"):
            memo[arg] = strings[-1] if strings else None
    return found


def untrusted_content(path: Path, known) -> list[str]:
    """Why the zip at ``path`` cannot be loaded without unpickling (empty when it can)."""
    try:
        with zipfile.ZipFile(path) as z:
            data = json.loads(z.read("data"))
    except (zipfile.BadZipFile, KeyError, ValueError, OSError) as e:
        return [f"not an SB3 checkpoint ({e})"]
    problems = []
    for key, item in data.items():
        if not (isinstance(item, dict) and ":serialized:" in item):
            continue
        if key not in known:
            problems.append(f"entry {key!r} is pickled code or data this loader cannot rebuild")
            continue
        try:
            names = pickled_globals(base64.b64decode(item[":serialized:"]))
        except Exception as e:  # noqa: BLE001 - a payload pickletools cannot parse is untrusted
            problems.append(f"entry {key!r} is not a readable pickle ({e})")
            continue
        bad = sorted(n for n in names if not n.startswith(SAFE_MODULES))
        if bad:
            problems.append(f"entry {key!r} would import {', '.join(bad)}")
    return problems


def check_members(path: Path) -> None:
    """Refuse a zip whose members declare more than LARGE_FILE bytes in all (zipfile reads a member
    only up to its declared size, so this bounds what loading inflates), or whose torch members
    (``*.pth``: the weights, the optimizer's state) hold a tensor of zero stride, overlapping strides or
    more values than :data:`agents.foreign.MAX_ELEMENTS` (read with ``weights_only``; nothing is copied)."""
    try:
        with zipfile.ZipFile(path) as z:
            sizes = {i.filename: i.file_size for i in z.infolist()}
            if sum(sizes.values()) > LARGE_FILE:
                big = max(sizes, key=lambda k: sizes[k])
                raise ValueError(
                    f"checkpoint {path}: its members declare {sum(sizes.values())} bytes (at most "
                    f"{LARGE_FILE}; {big!r} alone {sizes[big]})"
                )
            for name in sizes:
                if name.endswith(".pth"):
                    _check_torch_member(z.read(name), f"checkpoint {path}: {name}")
    except (zipfile.BadZipFile, OSError) as e:
        raise ValueError(f"checkpoint {path}: not an SB3 checkpoint ({e})") from None


def _check_torch_member(data: bytes, label: str) -> None:
    import io

    import torch

    from .foreign import check_tensors

    try:
        tree = torch.load(io.BytesIO(data), weights_only=True, map_location="cpu")
    except MemoryError:
        raise ValueError(f"{label}: loading it ran out of memory (MemoryError); refused") from None
    except Exception as e:  # noqa: BLE001 - weights_only refuses anything that is not data
        raise ValueError(f"{label}: not torch data ({type(e).__name__}: {str(e)[:200]})") from None
    if isinstance(tree, (dict, list, tuple)):
        check_tensors(tree, label)
    elif hasattr(tree, "shape"):
        check_tensors([tree], label)


def _check_base(base, cfg_file, trust: bool) -> None:
    """A residual's ``base`` names a baseline this project ships (with ``trust``, any registered one):
    never ``module:callable``, which would run code named by a file."""
    if base is None:
        return
    from baselines import BASELINES, shipped

    if not isinstance(base, str) or ":" in base or base not in BASELINES or not (trust or shipped(base)):
        known = ", ".join(r.name for r in BASELINES if shipped(r.name))
        raise ValueError(
            f"checkpoint config {cfg_file}: 'base' {base!r} is not a baseline this project ships "
            f"(a config names one of {known}; never module:callable)"
        )


@functools.lru_cache(maxsize=64)
def _loaded(cls, path: str, trust: bool, digest: str):
    """One checked load per (file contents, trust) per process: a leaderboard job loads each checkpoint
    for its audit and its rollout, and a worker runs many jobs of one entry. ``digest`` keys the cache by
    the bytes, so a rewritten file is read again."""
    return cls._read(Path(path), trust)


class RLPolicy:
    """An SB3 model plus the config it was trained with (layout, scaling, stacking, normalisation)."""

    def __init__(self, model, config: dict, obs_rms: dict | None = None):
        self.model, self.config = model, config
        self.obs_rms = obs_rms if obs_rms is not None else config.get("obs_rms")
        self.name = config.get("name", config["algo"])
        self.spec: PolicySpec | None = None

    @classmethod
    def load(cls, path, trust: bool = False) -> "RLPolicy":
        """Load without unpickling (see the module docstring); ``trust=True`` allows SB3's own loader.
        A process loads a file's bytes once (:func:`_loaded`, keyed by the checkpoint's and its config's
        contents); each call returns a fresh policy around that model (its own episode state)."""
        path = Path(path)
        cfg_file = config_path(path)
        if not path.is_file():
            raise ValueError(f"no checkpoint at {path}")
        if not cfg_file.exists():
            raise ValueError(f"checkpoint {path} has no config {cfg_file.name} beside it")
        digest = hashlib.sha256(
            read_bounded(path, LARGE_FILE, "checkpoint") + read_bounded(cfg_file, what="checkpoint config")
        ).hexdigest()
        model, config = _loaded(cls, str(path), trust, digest)
        return cls(model, copy.deepcopy(config))

    @classmethod
    def _read(cls, path: Path, trust: bool):
        """(model, config) of the checkpoint at ``path``, checked (see :meth:`load`)."""
        cfg_file = config_path(path)
        check_members(bounded_file(path, LARGE_FILE, "checkpoint"))
        config = load_json(cfg_file, what="checkpoint config")
        if not isinstance(config, dict):
            raise ValueError(f"checkpoint config {cfg_file} is not a JSON object")
        missing = [k for k in ("algo", "layout", "action_scale") if k not in config]
        if missing:
            raise ValueError(f"checkpoint config {cfg_file} lacks {missing}")
        check_config(config, cfg_file)
        _check_base(config.get("base"), cfg_file, trust)
        if config.get("base_gains") is not None:
            from baselines import make_with_gains

            try:
                make_with_gains(config["base"], config["base_gains"])
            except (ValueError, TypeError, AttributeError) as e:
                raise ValueError(f"checkpoint config {cfg_file}: {e}") from e
        cls = algo_class(config["algo"])
        custom = None
        if not trust:
            custom = rebuilt_entries(config)
            problems = untrusted_content(path, custom)
            if problems:
                raise ValueError(
                    f"refusing checkpoint {path}: "
                    + "; ".join(problems)
                    + ". Loading it would run code from the file; pass trust=True "
                    "(--trust-checkpoint) only for a file whose origin you trust."
                )
        try:
            model = cls.load(path, device="cpu", custom_objects=custom)
        except MemoryError:
            raise ValueError(f"checkpoint {path}: loading it ran out of memory (MemoryError); refused") from None
        except (RuntimeError, AssertionError, KeyError, TypeError, ValueError, zipfile.BadZipFile) as e:
            raise ValueError(
                f"checkpoint {path} cannot be loaded as {config['algo']} with its config "
                f"({type(e).__name__}: {str(e)[:300]})"
            ) from None
        for name, p in model.policy.named_parameters():
            if not bool(p.isfinite().all()):
                raise ValueError(f"checkpoint {path}: parameter {name} holds NaN or inf")
        return model, config

    @functools.cached_property
    def network_kernel(self):
        """The deterministic network as a compiled kernel (agents.compiled) for a deep-sets policy of the
        shipped shape, else None (torch evaluates it)."""
        if not self.is_set_policy:
            return None
        from .compiled import CompiledSetNetwork

        try:
            return CompiledSetNetwork(
                self.model.policy, int(self.config["layout"]["d"]), self.action_bound, gated=self.memory == "gated"
            )
        except ValueError:
            return None

    @functools.cached_property
    def memory(self) -> str | None:
        """The integral memory the policy reads (agents.features: None, "plain" or "gated")."""
        return integral_mode(self.config.get("integral"))

    @property
    def action_bound(self) -> float:
        """A: the network acts in [-A, A]^d and ``action_scale · A`` is its largest force (its correction's,
        for a residual) per axis; 1 for a checkpoint whose config predates the key."""
        return float(self.config.get("action_bound", 1.0))

    @property
    def is_set_policy(self) -> bool:
        """A deep-sets policy acts on any number of neighbour slots (see agents.features)."""
        return self.config.get("policy", "mlp") == "deepsets"

    def obs_max_degree(self, scenario) -> int:
        """The observation padding this policy needs on ``scenario`` (ValueError if it cannot act there)."""
        want = self.config["layout"]
        if want["d"] != scenario.d:
            raise ValueError(
                f"checkpoint {self.name!r} acts in {want['d']}-D; scenario {scenario.name!r} is {scenario.d}-D"
            )
        if self.is_set_policy:
            return 0
        if want["max_degree"] < scenario.max_degree:
            raise ValueError(
                f"checkpoint {self.name!r} reads {want['max_degree']} neighbour slots; scenario "
                f"{scenario.name!r} has followers with {scenario.max_degree} neighbours"
            )
        return int(want["max_degree"])

    def reset(self, spec: PolicySpec, num_worlds: int, seed: int | None = None) -> None:
        want = self.config["layout"]
        have = {"max_degree": spec.layout.max_degree, "d": spec.layout.d, "size": spec.layout.size}
        if have["d"] != want["d"] or (have != want and not self.is_set_policy):
            raise ValueError(
                f"checkpoint {self.name!r} was trained on observation layout {want}, the env has "
                f"{have}; build the env with obs_max_degree={want['max_degree']} and d={want['d']}"
                + (" (a deepsets policy takes any obs_max_degree, not another d)" if self.is_set_policy else "")
            )
        self.spec, self.num_worlds = spec, num_worlds
        self._keep = spec.layout.features(self.config.get("features", "all"))
        rows = num_worlds * spec.n_f
        k = int(self.config.get("frame_stack", 1))
        self._stack = None
        if k > 1:
            box = spaces.Box(-np.inf, np.inf, (len(self._keep),), np.float32)
            self._stack = StackedObservations(rows, k, box)
        self._state = None
        self._fresh = True
        self._repeat = repeats(self.config.get("decision_period"), spec.control_dt)
        self._count = np.zeros(num_worlds, np.int64)
        self._held = np.zeros((num_worlds, spec.n_f, spec.d))
        self._integral = (
            BearingIntegral(spec.layout, num_worlds, spec.n_f, self._repeat * spec.control_dt, mode=self.memory)
            if self.memory
            else None
        )
        base = self.config.get("base")
        if base is not None:  # the base it was trained on: its recorded gains where it names them
            from baselines import make_baseline, make_with_gains

            gains = self.config.get("base_gains")
            base = make_with_gains(base, gains) if gains else make_baseline(base)
        self._map = ActionMap(
            float(self.config["action_scale"]), base, float(self.config.get("gate_eps", GATE_EPS)), self.action_bound
        )
        self._map.reset(spec, num_worlds)
        if self._law is not None:
            self._net = self.network_kernel.net(self._keep, num_worlds * spec.n_f, self._repeat * spec.control_dt)

    @functools.cached_property
    def _law(self):
        """(law, cached driver) of agents.compiled for this policy, or None if torch evaluates it."""
        if self.network_kernel is None:
            return None
        base = self.config.get("base")
        if base is None:
            return set_law, set_rollout
        from baselines import make_baseline

        return RESIDUALS.get(getattr(type(make_baseline(base)), "law", None))  # the class attribute: a dispatcher binds

    @property
    def compiled(self):
        """``compiled(episode_start) -> (law, args)`` for the env's compiled loop (``bearing_env.rollout``)
        when the whole policy is a kernel (agents.compiled: a set network, from scratch or a residual on
        a compiled base), else None (torch and the step-by-step loop). Call ``reset`` first."""
        return self._compiled if self._law is not None else None

    @property
    def rollout_driver(self):
        """The compiled law's cached fused rollout (None without one)."""
        return self._law[1] if self._law is not None else None

    def _compiled(self, episode_start: np.ndarray):
        """Restarts the decision count (and the base's memory) where ``episode_start`` is true."""
        start = np.asarray(episode_start, dtype=bool)
        self._count[start] = 0
        args = (self._net, self._held, self._count, self._repeat, self._map.scale)
        if self._map.base is None:
            return self._law[0], args
        _, base_args = self._map.base.compiled(start)
        return self._law[0], (*args, self._map.eps, self.spec.layout.max_degree, base_args)

    def act(self, obs: np.ndarray, episode_start: np.ndarray) -> np.ndarray:
        if self.spec is None:
            raise RuntimeError("call reset(spec, num_worlds) before act()")
        obs = check_observation(obs, self.spec, self.num_worlds)
        starts = check_episode_start(episode_start, self.num_worlds)
        if self.compiled is not None:  # one call of the kernel the compiled loop runs
            law, args = self._compiled(starts)
            u = np.zeros((self.num_worlds, self.spec.n_f, self.spec.d))
            law(obs, u, *args)
            return u
        self._count[starts] = 0
        due = self._count % self._repeat == 0  # a new decision every decision_period; held in between
        if due.any():
            self._held[due] = self._network(obs, starts, due)[due]
        self._count += 1
        return self._map.forces(obs, self._held, starts)

    def _network(self, obs: np.ndarray, starts: np.ndarray, due: np.ndarray) -> np.ndarray:
        """The deterministic network action a ∈ [-A, A]^d per follower (A: :attr:`action_bound`), (B, n_f, d),
        for the worlds ``due`` to decide (the integral memory steps there only)."""
        n_f, d = self.spec.n_f, self.spec.d
        x = np.asarray(obs, dtype=np.float64).reshape(self.num_worlds * n_f, -1)[:, self._keep]
        if self._integral is not None:  # eq. (integral), after v
            x = np.concatenate([x, self._integral.step(obs, starts, due).reshape(len(x), d)], 1)
        if self.network_kernel is not None:  # the set encoder takes any number of slots; compiled: CPU-independent
            return self.network_kernel(x).reshape(self.num_worlds, n_f, d)
        x = x.astype(np.float32)
        rows = np.repeat(starts, n_f)
        if self.is_set_policy:  # a set policy of another shape: torch
            import torch

            with torch.no_grad():
                a = self.model.policy.get_distribution(torch.as_tensor(x)).get_actions(deterministic=True)
            return np.clip(a.numpy(), -self.action_bound, self.action_bound).reshape(self.num_worlds, n_f, d)
        if self._stack is not None:
            if self._fresh:
                x = self._stack.reset(x)
            else:
                x, _ = self._stack.update(x, rows, [{} for _ in range(len(x))])
        self._fresh = False
        if self.obs_rms is not None:
            r = self.obs_rms
            # as VecNormalize: float32 observations, float64 statistics
            x = np.clip(
                (x - np.asarray(r["mean"])) / np.sqrt(np.asarray(r["var"]) + r["epsilon"]), -r["clip"], r["clip"]
            ).astype(np.float32)
        actions, self._state = self.model.predict(x, state=self._state, episode_start=rows, deterministic=True)
        return np.clip(actions, -self.action_bound, self.action_bound).reshape(self.num_worlds, n_f, d)
