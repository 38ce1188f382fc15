"""Actors trained with TorchRL, BenchMARL or RLlib as leaderboard entries, read as data.

``--policy PATH`` takes, besides SB3 zips (:mod:`agents.checkpoint`):

- **torchrl**: ``torch.save(actor.state_dict(), "X.pt")`` of an actor built as TorchRL's multi-agent
  PPO tutorial builds it: a ``MultiAgentMLP`` (``centralised=False``; shared or per-follower
  parameters) then ``NormalParamExtractor`` and ``TanhNormal`` over the action spec.
- **benchmarl**: a BenchMARL experiment checkpoint (``<run>/checkpoints/checkpoint_<frames>.pt``) of
  an MLP actor on a bearing task (``bearing_env.integrations.benchmarl``).
- **rllib**: an RLModule checkpoint folder (``module.save_to_path(dir)``, or
  ``<algorithm checkpoint>/learner_group/learner/rl_module/<module id>``) of RLlib's default PPO
  module (MLP encoder, then the ``pi`` head; Gaussian, actions normalised to the space's bounds, RLlib's
  ``normalize_actions=True`` default).

Data, not code: ``.pt`` files are read with ``torch.load(weights_only=True)``; RLlib's
``module_state.pkl`` with an unpickler that builds numpy arrays, dtypes and dicts only (anything
else in the file is refused, never imported); RLlib's ``class_and_ctor_args.pkl`` (pickled code) is
never read. The network is rebuilt here from the weights alone, as a chain of dense layers with
``activation`` between them, and evaluated in float64 on each follower's own row by the kernel law
:func:`mlp_law`, which sums in one fixed order with arithmetic-only tanh and exp (the same forces on
any x86-64 CPU): an actor is decentralised by construction (the audit checks it as for every entry).
``act`` is one call of that kernel, and the env's compiled loop runs it inside the fused rollout
(:func:`mlp_rollout`, cached on disk), as it runs the analytic laws.

The JSON beside the checkpoint (``X.json``; for a folder, ``<folder>.json``; required) says what the
weights cannot: ``{"name": ..., "activation": "tanh" | "relu" | "elu" | "identity", "action":
"tanh_normal" | "unsquash" | "identity", "features": "all" | "no_position",
"training": {...}}`` (defaults: the file's stem, tanh, and the
library's action map: TorchRL/BenchMARL ``tanh_normal``, u = u_max tanh(loc); RLlib ``unsquash``,
u = u_max clip(mean, -1, 1); ``identity``: loc in newtons, clipped to ±u_max by the env; features: all, or
``no_position``, an actor trained without its own absolute position, e.g. on a ``BearingTask`` with
``features: no_position``; ``"observation": "raw" | "normalized"``, the spaces it was trained on: a
``normalized`` actor (``normalized=True``: float32 observations in [-1, 1], actions in [-1, 1] times u_max)
is fed each observation in that form, its positions scaled by the episode's observation box
(:func:`bearing_env.vector.normalization`); a checkpoint without its JSON is refused, naming the
fix). :func:`describe` writes it, the observation always. ``training`` is the run's record (its ``seed``
names the training seed of the leaderboard's rows; :mod:`agents.marl` writes it, with the budget the
leaderboard shows). A folder of ``.pt`` files, one per training seed, is one entry. The layout is read from
the first layer's width.
"""

from __future__ import annotations

import io
import json
import math
import pickle
import re
from pathlib import Path
from typing import NamedTuple

import numpy as np
from numba import njit

from baselines.base import CompiledPolicy
from bearing_env import checks
from bearing_env.core.elementary import tanh
from bearing_env.core.sensing import FEATURES
from bearing_env.core.step import env_step, fused_rollout
from bearing_env.io import LARGE_FILE, atomic_path, load_json, read_bounded
from bearing_env.policy import PolicySpec
from bearing_env.vector import normalization

from .compiled import dense, pack

LIBRARIES = ("torchrl", "benchmarl", "rllib")
ACTIVATIONS = ("tanh", "relu", "elu", "identity")  # between layers (mlp_law's codes: their index)
ACTIONS = ("tanh_normal", "unsquash", "identity")
OBSERVATIONS = ("raw", "normalized")  # what the actor was trained on: bearing_env's default spaces, or normalized=True
DEFAULT_ACTION = {"torchrl": "tanh_normal", "benchmarl": "tanh_normal", "rllib": "unsquash"}
RLLIB_STATE = "module_state.pkl"
_PARAM = re.compile(r"^(?P<prefix>.*)\.(?P<k>\d+)\.(?P<kind>weight|bias)$")
_RLLIB_LAYERS = ("encoder.actor_encoder.net.mlp.", "pi.net.mlp.")


def is_foreign(path) -> bool:
    """Whether ``path`` is a checkpoint of this module's kinds (a ``.pt`` file, or an RLlib module folder)."""
    p = Path(path)
    return (p.is_file() and p.suffix == ".pt") or (p.is_dir() and (p / RLLIB_STATE).is_file())


def config_file(path) -> Path:
    p = Path(path)
    return p.with_suffix(".json") if p.is_file() else p.parent / f"{p.name}.json"


def files(path) -> list[Path]:
    """The files whose bytes define the actor (for the leaderboard's shard key)."""
    p = Path(path)
    weights = p / RLLIB_STATE if p.is_dir() else p
    return [weights] + ([config_file(p)] if config_file(p).exists() else [])


def describe(
    path,
    name: str | None = None,
    activation: str = "tanh",
    action: str | None = None,
    features: str = "all",
    observation: str = "raw",
) -> Path:
    """Write the JSON beside checkpoint ``path`` (see the module docstring), its observation convention
    always stated; returns its path."""
    p = Path(path)
    if not is_foreign(p):
        raise ValueError(f"{p}: not a TorchRL/BenchMARL .pt file or an RLlib module folder ({RLLIB_STATE})")
    cfg = {
        "name": name or default_name(p),
        "activation": activation,
        **({"action": action} if action else {}),
        **({"features": features} if features != "all" else {}),
        "observation": observation,
    }
    _check_config(cfg, p)
    out = config_file(p)
    with atomic_path(out) as tmp:
        Path(tmp).write_text(json.dumps(cfg, indent=2) + "\n")
    return out


def default_name(path) -> str:
    """An actor's name when its JSON gives none: the file's stem, or for a BenchMARL experiment
    checkpoint (``<run>/checkpoints/checkpoint_<frames>.pt``) its run folder's name."""
    p = Path(path)
    if p.parent.name == "checkpoints" and p.stem.startswith("checkpoint_") and p.parent.parent.name:
        return p.parent.parent.name
    return p.stem


def read_config(path) -> dict:
    """The checkpoint's JSON (checked), with its name defaulting to :func:`default_name`; the weights are
    not read."""
    p = Path(path)
    cfg_file = config_file(p)
    if not cfg_file.exists():
        raise ValueError(
            f"{p}: no {cfg_file.name} beside it, so the observations it was trained on (raw or normalized) and "
            f"its name cannot be told: write it with agents.foreign.describe({str(p)!r}, observation='raw') "
            "(or 'normalized'; the TorchRL, BenchMARL and RLlib examples and agents.marl write it)"
        )
    cfg = load_json(cfg_file, what=f"{p}: config")
    if not isinstance(cfg, dict):
        raise ValueError(f"{cfg_file}: not a JSON object")
    _check_config(cfg, p)
    return {"name": default_name(p), **cfg}


def _check_config(cfg: dict, path: Path) -> None:
    unknown = sorted(set(cfg) - {"name", "activation", "action", "features", "observation", "training"})
    if unknown:
        raise ValueError(
            f"{config_file(path)}: unknown key(s) {unknown}; keys are name, activation, action, features, "
            "observation, training"
        )
    if cfg.get("observation", "raw") not in OBSERVATIONS:
        raise ValueError(f"{config_file(path)}: observation {cfg['observation']!r} is not one of {list(OBSERVATIONS)}")
    if cfg.get("features", "all") not in FEATURES:
        raise ValueError(f"{config_file(path)}: features {cfg['features']!r} is not one of {list(FEATURES)}")
    if not isinstance(cfg.get("training", {}), dict):
        raise ValueError(f"{config_file(path)}: training must be a JSON object (the record of the run)")
    if cfg.get("activation", "tanh") not in ACTIVATIONS:
        raise ValueError(f"{config_file(path)}: activation {cfg['activation']!r} is not one of {sorted(ACTIVATIONS)}")
    if cfg.get("action", "tanh_normal") not in ACTIONS:
        raise ValueError(f"{config_file(path)}: action {cfg['action']!r} is not one of {list(ACTIONS)}")


class _ArraysOnly(pickle.Unpickler):
    """Builds numpy arrays, dtypes and dicts; refuses every other global a pickle names."""

    ALLOWED = {
        ("numpy._core.numeric", "_frombuffer"),
        ("numpy.core.numeric", "_frombuffer"),
        ("numpy", "dtype"),
        ("collections", "OrderedDict"),
        ("numpy._core.multiarray", "_reconstruct"),
        ("numpy.core.multiarray", "_reconstruct"),
        ("numpy", "ndarray"),
    }

    def find_class(self, module, name):
        if (module, name) not in self.ALLOWED:
            raise ValueError(f"it would import {module}.{name}, which is not data")
        import importlib

        return getattr(importlib.import_module(module), name)


# Sizes a weights file may hold, checked on the loaded tensors' shapes and strides before any value is copied
# (a tensor of stride 0 is one stored number shown as many: 2.4 KB of them would become GBs as float64). The
# shipped actors have 2-3 layers 64 wide and about 10^4 weights.
MAX_ELEMENTS = 1 << 24  # float values in all the tensors of one file together (as float64: 128 MB)
MAX_LAYERS = 16  # dense layers in the actor's chain
MAX_WIDTH = 1024  # a hidden layer's units (and the outputs)
MAX_INPUTS = (checks.MAX_AGENTS - 1) * (1 + 3 * 3) + 2 * 3  # the first layer's: the widest observation (3-D)
MAX_BLOCKS = checks.MAX_AGENTS  # per-follower parameter blocks (a MultiAgentMLP without parameter sharing)


def _is_float(v) -> bool:
    return (
        hasattr(v, "shape")
        and hasattr(v, "dtype")
        and str(v.dtype).replace("torch.", "").startswith(("float", "bfloat"))
    )


def check_tensor(v, key: str, label) -> int:
    """The number of values of tensor/array ``v``, or ValueError naming ``label`` and ``key``: a stride of 0
    (one stored value repeated along an axis), or more values than its storage holds (overlapping
    strides), or a tensor that is not dense."""
    shape = tuple(int(n) for n in v.shape)
    if hasattr(v, "untyped_storage"):  # torch
        import torch

        if v.layout != torch.strided:
            raise ValueError(f"{label}: tensor {key} is {v.layout}, not a dense tensor")
        strides = tuple(int(s) for s in v.stride())
        stored = v.untyped_storage().nbytes() // max(v.element_size(), 1) - int(v.storage_offset())
    else:
        strides = tuple(int(s) for s in v.strides)
        stored = None
    if any(st == 0 and n > 1 for st, n in zip(strides, shape)):
        raise ValueError(
            f"{label}: tensor {key} has a zero stride (shape {shape}, strides {strides}): one stored "
            "value shown as many; refused"
        )
    n = math.prod(shape)
    if stored is not None and n > max(stored, 0):
        raise ValueError(
            f"{label}: tensor {key} shows {n} values of a storage holding {stored} (overlapping strides); refused"
        )
    return n


def _walk(tree):
    """(dotted key, value) of every leaf of nested dicts, lists and tuples, without recursion."""
    stack = [("", tree)]
    while stack:
        prefix, node = stack.pop()
        items = node.items() if isinstance(node, dict) else enumerate(node)
        for k, v in items:
            key = f"{prefix}{k}"
            if isinstance(v, (dict, list, tuple)):
                stack.append((key + ".", v))
            else:
                yield key, v


def check_tensors(tree, label) -> None:
    """Every float tensor or array in ``tree`` (nested dicts, lists) checked by :func:`check_tensor`, and
    at most :data:`MAX_ELEMENTS` values in all, before any is copied (ValueError naming ``label``)."""
    total = 0
    for key, v in _walk(tree):
        if hasattr(v, "shape") and hasattr(v, "dtype"):
            total += check_tensor(v, key, label) if _is_float(v) else 0
            if total > MAX_ELEMENTS:
                raise ValueError(
                    f"{label}: its tensors hold more than {MAX_ELEMENTS} values (at {key}); at most "
                    f"{MAX_ELEMENTS} are read"
                )


def _flat(tree, prefix="") -> dict:
    """Nested dicts of tensors/arrays as {dotted key: the float tensor or array} (not copied: :func:`_f64`)."""
    out = {}
    stack = [(prefix, tree)]
    while stack:
        pre, node = stack.pop()
        for k, v in node.items():
            key = f"{pre}{k}"
            if isinstance(v, dict):
                stack.append((key + ".", v))
            elif _is_float(v):
                out[key] = v
    return out


def _f64(v) -> np.ndarray:
    return np.asarray(v.detach().cpu().double() if hasattr(v, "detach") else v, dtype=np.float64)


def _chain(params: dict, prefix: str, label) -> list:
    found: dict[int, dict] = {}
    for key, a in params.items():
        m = _PARAM.match(key)
        if m and m["prefix"] == prefix:
            found.setdefault(int(m["k"]), {})[m["kind"]] = a
    lacking = [f"{prefix}.{k}.{kind}" for k in sorted(found) for kind in ("weight", "bias") if kind not in found[k]]
    if lacking:
        raise ValueError(f"{label}: no {lacking[0]} beside its layer's other parameter")
    return [(found[k]["weight"], found[k]["bias"]) for k in sorted(found)]


def check_layers(layers, label) -> None:
    """The chain's shapes against the limits above (ValueError naming ``label``) before a value is copied:
    at most :data:`MAX_LAYERS` layers, each W (out, in) or (blocks, out, in) with a bias (out,) or
    (blocks, out), widths within :data:`MAX_WIDTH` (:data:`MAX_INPUTS` for the first layer's inputs)."""
    if len(layers) > MAX_LAYERS:
        raise ValueError(f"{label}: {len(layers)} dense layers; at most {MAX_LAYERS} are read")
    for k, (w, b) in enumerate(layers):
        ws, bs = tuple(w.shape), tuple(b.shape)
        if len(ws) not in (2, 3) or bs != ws[:-1]:
            raise ValueError(
                f"{label}: layer {k} has weights {ws} and bias {bs}; expected (out, in) and (out,), or "
                "(followers, out, in) and (followers, out)"
            )
        if len(ws) == 3 and not 1 <= ws[0] <= MAX_BLOCKS:
            raise ValueError(f"{label}: layer {k} has parameters for {ws[0]} followers; at most {MAX_BLOCKS}")
        n_out, n_in = ws[-2], ws[-1]
        if not 1 <= n_out <= MAX_WIDTH or not 1 <= n_in <= (MAX_INPUTS if k == 0 else MAX_WIDTH):
            most = MAX_INPUTS if k == 0 else MAX_WIDTH
            raise ValueError(
                f"{label}: layer {k} is {n_in} -> {n_out} wide; at most {most} inputs and {MAX_WIDTH} outputs are read"
            )


def torch_layers(state: dict, label) -> tuple[str, list[tuple[np.ndarray, np.ndarray]]]:
    """(library, dense layers) of a TorchRL actor's state dict or a BenchMARL experiment's (``loss_<group>``
    entries: the actor of its one group); ``label`` names the source in errors. Every tensor is checked
    (:func:`check_tensors`, :func:`check_layers`) before one value is copied."""
    check_tensors(state, label)
    params = _flat(state)
    losses = sorted({k.split(".")[0] for k in params if k.startswith("loss_")})
    library = "benchmarl" if losses else "torchrl"
    if losses:
        if len(losses) > 1:
            raise ValueError(f"{label}: a BenchMARL checkpoint with several groups {losses}; one group is expected")
        params = {k: v for k, v in params.items() if k.startswith(f"{losses[0]}.actor_network_params.")}
    prefixes = sorted({m["prefix"] for k in params if (m := _PARAM.match(k)) and m["prefix"].endswith("params")})
    if len(prefixes) != 1:
        raise ValueError(
            f"{label}: expected one MultiAgentMLP's weights (...params.K.weight), found {prefixes or 'none'}"
        )
    return library, _checked(_chain(params, prefixes[0], label), label)


def _checked(layers, label) -> list[tuple[np.ndarray, np.ndarray]]:
    """``layers`` (tensors or arrays) as float64 arrays, once their shapes passed :func:`check_layers`."""
    if not layers:
        raise ValueError(f"{label}: no dense layers found")
    check_layers(layers, label)
    for (w1, _), (w2, _) in zip(layers, layers[1:]):
        if w1.shape[-2] != w2.shape[-1] or tuple(w1.shape[:-2]) != tuple(w2.shape[:-2]):
            raise ValueError(f"{label}: layer widths do not chain ({tuple(w1.shape)} then {tuple(w2.shape)})")
    try:
        return [(_f64(w), _f64(b)) for w, b in layers]
    except MemoryError:
        raise ValueError(f"{label}: its layers ran out of memory (MemoryError); refused") from None


def read_layers(path) -> tuple[str, list[tuple[np.ndarray, np.ndarray]]]:
    """(library, dense layers [(W (out, in) or (n_agents, out, in), b)]) of checkpoint ``path``."""
    p = Path(path)
    if p.is_dir():
        raw = read_bounded(p / RLLIB_STATE, LARGE_FILE, "RLlib module state")
        try:
            state = _ArraysOnly(io.BytesIO(raw)).load()
        except MemoryError:
            raise ValueError(f"{p / RLLIB_STATE}: loading it ran out of memory (MemoryError); refused") from None
        except Exception as e:  # noqa: BLE001 - any failure to read it as data refuses it
            raise ValueError(f"{p / RLLIB_STATE}: not an RLlib module state readable as data ({e})") from None
        if not isinstance(state, dict):
            raise ValueError(f"{p / RLLIB_STATE}: holds {type(state).__name__}, not a module state (a dict)")
        check_tensors(state, p / RLLIB_STATE)
        params = _flat(state)
        return "rllib", _checked(
            [layer for prefix in _RLLIB_LAYERS for layer in _chain(params, prefix.rstrip("."), p)], p
        )
    import torch

    try:
        state = torch.load(io.BytesIO(read_bounded(p, LARGE_FILE, "checkpoint")), weights_only=True, map_location="cpu")
    except MemoryError:
        raise ValueError(f"{p}: loading it ran out of memory (MemoryError); refused") from None
    except Exception as e:  # noqa: BLE001 - weights_only refuses anything that is not data
        raise ValueError(f"{p}: not a torch checkpoint readable as data ({e})") from None
    if not isinstance(state, dict):
        raise ValueError(f"{p}: a torch file holding {type(state).__name__}, not a state dict")
    return torch_layers(state, p)


class MLPNet(NamedTuple):
    """A dense chain's weights (one block of layers for a shared actor, one per follower otherwise) and
    work buffers: :func:`mlp_law`'s argument."""

    keep: np.ndarray  # (inputs,) the observation entries the first layer reads
    table: np.ndarray  # (blocks · layers, 3) agents.compiled.pack's table of every block in turn
    weights: np.ndarray
    layers: int
    activation: int  # between layers: ACTIVATIONS' index
    action: int  # after the last: ACTIONS' index
    u_max: float
    normalized: bool  # the actor reads normalized=True's observations: each input x -> (x - centre) / scale ...
    centre: np.ndarray  # (inputs,)
    scale: np.ndarray  # (inputs,)
    squash: np.ndarray  # (inputs,) ... through tanh where 1, clipped to [-1, 1], as float32 (bearing_env.vector)
    x: np.ndarray  # (rows, inputs) the rows evaluated: followers of every world
    a: np.ndarray  # (rows, width) layer buffers
    b: np.ndarray
    res: np.ndarray


@njit(cache=True, error_model="numpy")
def mlp_law(obs, u, net):
    """Each follower's force from its own row only: the dense chain (agents.compiled.dense: each sum from
    b in one fixed order, the activation between layers), then the action map (tanh_normal u = u_max
    tanh(loc), unsquash u = u_max clip(loc, ±1), identity u = loc, or u_max loc for an actor of normalized
    observations and actions, whose inputs are first put in that form): the same forces on any x86-64 CPU."""
    B, n_f, d = u.shape
    blocks, n_keep = net.table.shape[0] // net.layers, net.keep.shape[0]
    for k in range(blocks):  # shared: one block for every follower; per follower: block f for its rows
        rows = 0
        for b in range(B):
            for f in range(n_f):
                if blocks == 1 or f == k:
                    for i in range(n_keep):
                        v = obs[b, f, net.keep[i]]
                        if net.normalized:  # the env's normalized=True form of the entry (vector.normalization)
                            v = (v - net.centre[i]) / net.scale[i]
                            if net.squash[i]:
                                v = tanh(v)
                            v = np.float64(np.float32(-1.0 if v < -1.0 else (1.0 if v > 1.0 else v)))
                        net.x[rows, i] = v
                    rows += 1
        dense(
            net.table,
            net.weights,
            k * net.layers,
            (k + 1) * net.layers,
            net.x,
            rows,
            n_keep,
            0,
            net,
            net.action == 0,
            net.activation,
        )
        rows = 0
        for b in range(B):
            for f in range(n_f):
                if blocks == 1 or f == k:
                    for c in range(d):  # the last layer's output is [loc, scale]
                        v = net.res[rows, c]
                        if net.action == 0:
                            v = net.u_max * v
                        elif net.action == 1:
                            v = net.u_max * (-1.0 if v < -1.0 else (1.0 if v > 1.0 else v))
                        elif net.normalized:  # identity on normalized actions: loc in units of u_max
                            v = net.u_max * v
                        u[b, f, c] = v
                    rows += 1


@njit(cache=True, error_model="numpy", _nrt=False)
def mlp_rollout(args):  # mlp_law's fused rollout, cached on disk (baselines.base)
    return fused_rollout(mlp_law, env_step, args)


class ForeignActor(CompiledPolicy):
    """A TorchRL/BenchMARL/RLlib actor as a ``bearing_env.policy.Policy`` whose whole forward is the
    kernel :func:`mlp_law`: ``act`` calls it, and the env's compiled loop runs it (module docstring)."""

    law, rollout_driver = mlp_law, staticmethod(mlp_rollout)

    def __init__(self, layers, library: str, config: dict):
        self.layers, self.library = layers, library
        self.activation = config.get("activation", "tanh")
        self.action = config.get("action", DEFAULT_ACTION[library])
        self.features = config.get("features", "all")  # no_position: the input leaves out p_i
        self.observation = config.get("observation", "raw")  # raw | normalized: the spaces it was trained on
        self.name = str(config["name"])
        self.config = {"seed": config.get("training", {}).get("seed"), **config, "library": library}
        self.n_in = layers[0][0].shape[-1]
        self.n_out = layers[-1][0].shape[-2]
        self.n_agents = layers[0][0].shape[0] if layers[0][0].ndim == 3 else None  # per-follower parameters
        blocks = self.n_agents or 1  # a block of layers per follower, or one shared
        self._table, self._weights = pack(
            [
                (w[k] if w.ndim == 3 else w, np.reshape(b, (-1, b.shape[-1]))[k])
                for k in range(blocks)
                for w, b in layers
            ]
        )

    @classmethod
    def load(cls, path) -> "ForeignActor":
        library, layers = read_layers(path)
        return cls(layers, library, read_config(path))

    def obs_max_degree(self, scenario) -> int:
        """The neighbour slots this actor reads on ``scenario`` (ValueError if it cannot act there)."""
        d = scenario.d
        slots, rest = divmod(self.n_in - (d if self.features == "no_position" else 2 * d), 1 + 3 * d)
        if rest or slots < 0:
            own = d if self.features == "no_position" else 2 * d
            raise ValueError(
                f"actor {self.name!r} reads {self.n_in} inputs: not a {d}-D bearing observation "
                f"(scenario {scenario.name!r}: 1 + 3·{d} per neighbour slot, then {own})"
            )
        if self.n_out < d:
            raise ValueError(
                f"actor {self.name!r} writes {self.n_out} outputs: fewer than a {d}-D action "
                f"(scenario {scenario.name!r})"
            )
        if slots < scenario.max_degree:
            raise ValueError(
                f"actor {self.name!r} reads {slots} neighbour slots; scenario {scenario.name!r} has "
                f"followers with {scenario.max_degree} neighbours"
            )
        if self.n_agents is not None and self.n_agents != scenario.n_f:
            raise ValueError(
                f"actor {self.name!r} has parameters for {self.n_agents} followers; scenario "
                f"{scenario.name!r} has {scenario.n_f}"
            )
        return int(slots)

    def reset_memory(self, spec: PolicySpec, num_worlds: int) -> None:
        keep = spec.layout.features(self.features)
        if len(keep) != self.n_in:
            raise ValueError(
                f"actor {self.name!r} reads {self.n_in} inputs; the env's observation has "
                f"{len(keep)} of its features ({self.features}) (build it with obs_max_degree from "
                "obs_max_degree())"
            )
        if self.n_agents is not None and spec.n_f != self.n_agents:
            raise ValueError(
                f"actor {self.name!r} has parameters for {self.n_agents} followers, the env has {spec.n_f}"
            )
        rows = checks.integer(num_worlds, "num_worlds", minimum=1) * spec.n_f
        width = int(self._table[:, :2].max())
        normalized = self.observation == "normalized"
        if normalized and spec.position_box is None:
            raise ValueError(
                f"actor {self.name!r} reads normalized observations, whose positions are scaled by the "
                "observation space's box, and the spec gives none (bearing_env.policy.spec_of gives it)"
            )
        n = spec.layout.size  # a raw actor's inputs as they are (mlp_law reads these only when normalized)
        centre, scale, squash = (
            normalization(spec.layout, *spec.position_box)
            if normalized
            else (np.zeros(n), np.ones(n), np.zeros(n, dtype=bool))
        )
        self._net = MLPNet(
            keep=np.ascontiguousarray(keep, dtype=np.int64),
            table=self._table,
            weights=self._weights,
            layers=len(self.layers),
            activation=ACTIVATIONS.index(self.activation),
            action=ACTIONS.index(self.action),
            u_max=float(spec.u_max),
            normalized=normalized,
            centre=np.ascontiguousarray(centre[keep]),
            scale=np.ascontiguousarray(scale[keep]),
            squash=np.ascontiguousarray(squash[keep], dtype=np.int64),
            x=np.zeros((rows, self.n_in)),
            a=np.zeros((rows, width)),
            b=np.zeros((rows, width)),
            res=np.zeros((rows, width)),
        )

    def compiled(self, episode_start: np.ndarray):
        """(:func:`mlp_law`, its args): memoryless, so ``episode_start`` changes nothing."""
        return mlp_law, (self._net,)


__all__ = [
    "ACTIONS",
    "ACTIVATIONS",
    "ForeignActor",
    "LIBRARIES",
    "MAX_BLOCKS",
    "MAX_ELEMENTS",
    "MAX_INPUTS",
    "MAX_LAYERS",
    "MAX_WIDTH",
    "MLPNet",
    "check_layers",
    "check_tensor",
    "check_tensors",
    "config_file",
    "default_name",
    "describe",
    "files",
    "is_foreign",
    "mlp_law",
    "mlp_rollout",
    "read_config",
    "read_layers",
]
