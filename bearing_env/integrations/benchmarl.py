"""BenchMARL tasks over the batched TorchRL env (the VMAS route: one ``EnvBase`` with
``batch_size=[num_envs]``, every world stepped in one compiled call).

``BearingTask`` has one member per registered scenario (upper-cased name; a scenario registered
later becomes a member when it is registered). Its task class hands BenchMARL a
:class:`~bearing_env.integrations.torchrl.BearingTorchEnv`, the followers as one group
(``"followers"``), the full state for centralised critics (MAPPO, MASAC) and the info
(``bearing_env.INFO_KEYS``) for BenchMARL's logs; policies read ``("followers", "observation")``
only. The task config is a :class:`TaskConfig` (checked when the task is built, so a typo fails
there, not inside ``Experiment``); ``get_from_yaml()`` reads the YAML :func:`task_yaml` writes for
the scenario (generated, never stored: ``python -m bearing_env.integrations.benchmarl DIR`` writes
them as files for BenchMARL's hydra runner); a scenario registered by a user
has none and gets the defaults)::

    from benchmarl.algorithms import MappoConfig
    from benchmarl.experiment import Experiment, ExperimentConfig
    from benchmarl.models.mlp import MlpConfig
    from bearing_env.integrations.benchmarl import BearingTask

    task = BearingTask.CASE2.get_task(config={"horizon": 10.0})     # or BearingTask.CASE2.get_from_yaml()
    Experiment(task=task, algorithm_config=MappoConfig.get_from_yaml(), model_config=MlpConfig.get_from_yaml(),
               critic_model_config=MlpConfig.get_from_yaml(), seed=0, config=ExperimentConfig.get_from_yaml()).run()

Rendering: ``env.render(mode="rgb_array")`` draws world 0, which BenchMARL's ``render`` hands its
loggers; they write videos through torchvision, whose PyPI wheel does not load beside a CPU torch,
so without it the task says so once and draws nothing. ``Experiment(..., callbacks=[VideoCallback()])``
writes ``<experiment folder>/videos/<scenario>_iter<k>.mp4`` after each evaluation instead (imageio).
Needs the ``benchmarl`` extra (``examples/benchmarl_mappo.py``, docs/integrations.md).
"""

from __future__ import annotations

import dataclasses
import importlib.util
import math
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from benchmarl.environments.common import Task, TaskClass
from benchmarl.experiment.callback import Callback
from benchmarl.utils import _read_yaml_config
from torchrl.data import Composite

from .. import registry
from ..core.sensing import FEATURES
from ..scenarios import Scenario
from ..vector import DEFAULT_REWARD, REWARD_KINDS
from .torchrl import GROUP, BearingTorchEnv

_WARNED = False  # has_render's warning, once per process
_SCENARIO_FIELDS = tuple(f.name for f in dataclasses.fields(Scenario) if f.name not in ("name", "horizon"))


@dataclass
class TaskConfig:
    """A bearing-formation task's config (BenchMARL's ``TaskConfig`` convention; the YAML's keys)."""

    horizon: float | None = None  # episode length in s (None: the scenario's own)
    reward: str = DEFAULT_REWARD  # one of bearing_env.vector.REWARD_KINDS
    max_cycles: int | None = None  # steps per episode, instead of horizon / control_dt
    overrides: dict[str, Any] = field(default_factory=dict)  # other Scenario fields: {"u_max": 50.0}
    features: str = "all"  # all | no_position (the observation without the own absolute position)
    normalized: bool = False  # float32 observations and actions in [-1, 1] (bearing_env.vector, normalized=True)

    def env_kwargs(self) -> dict[str, Any]:
        horizon = {} if self.horizon is None else {"horizon": self.horizon}
        return {
            "reward": self.reward,
            "max_cycles": self.max_cycles,
            "features": self.features,
            "normalized": self.normalized,
            **horizon,
            **self.overrides,
        }


def check_config(scenario: str, config: dict[str, Any] | None) -> TaskConfig:
    """``config`` as a TaskConfig, every key and value checked against ``scenario`` (ValueError naming it)."""
    config = dict(config or {})
    keys = [f.name for f in dataclasses.fields(TaskConfig)]
    unknown = sorted(set(config) - set(keys))
    if unknown:
        hint = [k for k in unknown if k in _SCENARIO_FIELDS]
        raise ValueError(
            f"task {scenario}: unknown config key(s) {unknown}; the keys are {keys}"
            + (f" (Scenario fields such as {hint} go under overrides)" if hint else "")
        )
    cfg = TaskConfig(**config)
    if cfg.horizon is not None and (
        not isinstance(cfg.horizon, (int, float))
        or isinstance(cfg.horizon, bool)
        or not math.isfinite(cfg.horizon)
        or cfg.horizon <= 0
    ):
        raise ValueError(f"task {scenario}: horizon must be a positive number of seconds or None, got {cfg.horizon!r}")
    if not isinstance(cfg.normalized, bool):
        raise ValueError(f"task {scenario}: normalized must be true or false, got {cfg.normalized!r}")
    if cfg.features not in FEATURES:
        raise ValueError(f"task {scenario}: unknown features {cfg.features!r}; use one of {list(FEATURES)}")
    if cfg.reward not in REWARD_KINDS:
        raise ValueError(f"task {scenario}: unknown reward {cfg.reward!r}; use one of {list(REWARD_KINDS)}")
    if not isinstance(cfg.overrides, dict):
        raise ValueError(f"task {scenario}: overrides must be a mapping of Scenario fields, got {cfg.overrides!r}")
    bad = sorted(set(cfg.overrides) - set(_SCENARIO_FIELDS))
    if bad:
        raise ValueError(f"task {scenario}: overrides {bad} are not Scenario fields; they are {list(_SCENARIO_FIELDS)}")
    horizon = {} if cfg.horizon is None else {"horizon": float(cfg.horizon)}
    registry.make_scenario(scenario, **horizon, **cfg.overrides)  # the scenario's own checks, now
    if cfg.max_cycles is not None and (not isinstance(cfg.max_cycles, int) or cfg.max_cycles < 1):
        raise ValueError(f"task {scenario}: max_cycles must be a positive integer or None, got {cfg.max_cycles!r}")
    return cfg


def task_yaml(scenario: str) -> str:
    """The YAML shipped for ``scenario``: TaskConfig's defaults, with the scenario's own values in comments."""
    s = registry.make_scenario(scenario)
    return (
        f"# BenchMARL task bearing_formation/{scenario} (bearing_env.integrations.benchmarl.TaskConfig)\n"
        f"# {s.n_l} leaders, {s.n_f} {s.model.name} followers in {s.d}-D, control at "
        f"{1 / s.control_dt:g} Hz, u_max {s.u_max:g}\n"
        f"horizon: null        # episode length in s; null: the scenario's own ({s.horizon:g} s)\n"
        f"reward: {DEFAULT_REWARD}          # {' | '.join(REWARD_KINDS)}\n"
        "max_cycles: null     # steps per episode instead of the horizon\n"
        "overrides: {}        # other Scenario fields, e.g. {u_max: 50.0, bearing_noise: 0.05}\n"
        "features: all        # all | no_position (no own absolute position in the observation)\n"
        "normalized: false    # true: observations and actions in [-1, 1] (record it: agents.foreign.describe)\n"
    )


class BearingTaskClass(TaskClass):
    """How BenchMARL builds and reads a bearing-formation task; ``config`` is checked here."""

    def __init__(self, name: str, config: dict[str, Any] | None):
        self.task_config = check_config(name.lower(), config)
        super().__init__(name, dataclasses.asdict(self.task_config))

    def get_env_fun(self, num_envs, continuous_actions, seed, device):
        scenario, kwargs = self.name.lower(), self.task_config.env_kwargs()
        return lambda: BearingTorchEnv(scenario, num_worlds=num_envs, seed=seed or 0, device=device, **kwargs)

    def supports_continuous_actions(self) -> bool:
        return True

    def supports_discrete_actions(self) -> bool:
        return False

    def has_render(self, env) -> bool:
        """BenchMARL's loggers write its evaluation videos through torchvision (csv: torchvision.io), whose PyPI
        wheel does not load beside a CPU torch: without it, no frames are drawn and a warning says so once."""
        if importlib.util.find_spec("torchvision") is not None:
            return True
        global _WARNED
        if not _WARNED:
            _WARNED = True
            warnings.warn(
                "BenchMARL render: its loggers need torchvision to write videos, which is not installed; "
                "no video from ExperimentConfig.render. Pass callbacks=[bearing_env.integrations.benchmarl."
                "VideoCallback()] to Experiment for MP4s of each evaluation (imageio), or set render=False.",
                RuntimeWarning,
                stacklevel=2,
            )
        return False

    def max_steps(self, env) -> int:
        return env.vec.max_cycles

    def group_map(self, env) -> dict[str, list[str]]:
        return {GROUP: list(env.agent_names)}

    def observation_spec(self, env) -> Composite:
        spec = env.full_observation_spec_unbatched.clone()
        del spec["state"]
        del spec[GROUP, "info"]
        return spec

    def info_spec(self, env) -> Composite:
        return Composite(
            {GROUP: Composite(info=env.full_observation_spec_unbatched[GROUP, "info"].clone(), shape=(env.n_f,))}
        )

    def state_spec(self, env) -> Composite:
        return Composite({"state": env.full_observation_spec_unbatched["state"].clone()})

    def action_mask_spec(self, env):
        return None

    def action_spec(self, env) -> Composite:
        return env.full_action_spec_unbatched

    @staticmethod
    def env_name() -> str:
        return "bearing_formation"


class VideoCallback(Callback):
    """A BenchMARL callback that writes world 0 of each evaluation to
    ``<experiment folder>/videos/<scenario>_iter<k>.mp4`` (imageio; the ``video`` extra), drawn from the
    rollout's full state: what ``render`` gives where BenchMARL's own video path (torchvision) is missing."""

    def on_evaluation_end(self, rollouts) -> None:
        from ..render import Renderer
        from ..video import save_video

        exp = self.experiment
        env = exp.test_env.base_env if hasattr(exp.test_env, "base_env") else exp.test_env
        sim, s = env.vec.sim, env.vec.scenario
        state = rollouts[0].get(("next", "state")).double().numpy()
        p = state[:, : s.n * s.d].reshape(-1, s.n, s.d)
        steps = np.arange(1, len(p) + 1)
        renderer = Renderer(s, "rgb_array")
        frames = [
            renderer.draw(p[k], sim.p_star + sim.leader_disp[steps[k]], steps[k] * s.control_dt) for k in range(len(p))
        ]
        path = Path(exp.folder_name) / "videos" / f"{exp.task.name.lower()}_iter{exp.n_iters_performed}.mp4"
        path.parent.mkdir(exist_ok=True)
        try:
            save_video(frames, path)
        except ImportError as e:
            warnings.warn(f"VideoCallback: no video written ({e})", RuntimeWarning, stacklevel=2)


class _BearingTasks(Task):
    @staticmethod
    def associated_class():
        return BearingTaskClass

    def get_from_yaml(self, path: str | None = None) -> BearingTaskClass:
        """The task with the config of the YAML file ``path``, or of :func:`task_yaml` for this scenario."""
        if path is None:
            import yaml

            return self.get_task(config=yaml.safe_load(task_yaml(self.name.lower())))
        return self.get_task(config=_read_yaml_config(str(path)))


BearingTask = _BearingTasks("BearingTask", {name.upper(): None for name in registry.list_scenarios()})
"""One BenchMARL task per registered scenario (``BearingTask.CASE2``, ``BearingTask.RAND2D_F6``, ...)."""


def _add_task(item) -> None:
    """Make a scenario registered after import a member of BearingTask (an Enum extended in place)."""
    name = item.name.upper()
    if name in BearingTask.__members__:
        return
    member = object.__new__(BearingTask)
    member._name_, member._value_ = name, len(BearingTask._member_names_) + 1
    member.__objclass__ = BearingTask
    BearingTask._member_map_[name] = member
    BearingTask._member_names_.append(name)
    BearingTask._value2member_map_[member._value_] = member
    type.__setattr__(BearingTask, name, member)


registry.SCENARIOS.listeners.append(_add_task)

__all__ = ["BearingTask", "BearingTaskClass", "TaskConfig", "VideoCallback", "check_config", "task_yaml"]


if __name__ == "__main__":  # the task YAMLs as files, for BenchMARL's hydra runner: DIR/bearing_formation/<name>.yaml
    import sys

    from ..io import write_text

    if len(sys.argv) != 2:
        sys.exit("usage: python -m bearing_env.integrations.benchmarl DIR   (writes DIR/bearing_formation/*.yaml)")
    for _name in registry.list_scenarios():
        write_text(Path(sys.argv[1]) / "bearing_formation" / f"{_name}.yaml", task_yaml(_name))
