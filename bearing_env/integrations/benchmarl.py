"""BenchMARL tasks over the batched TorchRL env (the VMAS route: one ``EnvBase`` with
``batch_size=[num_envs]``, every world stepped in one compiled call).

``BearingTask`` has one member per registered scenario (upper-cased name); its task class hands
BenchMARL a :class:`~bearing_env.integrations.torchrl.BearingTorchEnv`, the followers as one group
(``"followers"``) and the full state for centralised critics (MAPPO, MASAC); policies read
``("followers", "observation")`` only. The task config goes to the env (``horizon``, ``reward``,
any scenario override)::

    from benchmarl.algorithms import MappoConfig
    from benchmarl.experiment import Experiment, ExperimentConfig
    from benchmarl.models.mlp import MlpConfig
    from bearing_env.integrations.benchmarl import BearingTask

    task = BearingTask.CASE2.get_task(config={"horizon": 10.0})
    Experiment(task=task, algorithm_config=MappoConfig.get_from_yaml(), model_config=MlpConfig.get_from_yaml(),
               critic_model_config=MlpConfig.get_from_yaml(), seed=0, config=ExperimentConfig.get_from_yaml()).run()

Needs the ``benchmarl`` extra (``examples/benchmarl_mappo.py``, docs/integrations.md).
"""
from __future__ import annotations

from benchmarl.environments.common import Task, TaskClass
from torchrl.data import Composite

from ..registry import list_scenarios
from .torchrl import GROUP, BearingTorchEnv


class BearingTaskClass(TaskClass):
    """How BenchMARL builds and reads a bearing-formation task."""

    def get_env_fun(self, num_envs, continuous_actions, seed, device):
        scenario, config = self.name.lower(), dict(self.config)
        return lambda: BearingTorchEnv(scenario, num_worlds=num_envs, seed=seed or 0, device=device, **config)

    def supports_continuous_actions(self) -> bool:
        return True

    def supports_discrete_actions(self) -> bool:
        return False

    def has_render(self, env) -> bool:
        return False

    def max_steps(self, env) -> int:
        return env.vec.max_cycles

    def group_map(self, env) -> dict[str, list[str]]:
        s = env.vec.scenario
        return {GROUP: [f"follower_{i}" for i in range(s.n_l, s.n)]}

    def observation_spec(self, env) -> Composite:
        spec = env.full_observation_spec_unbatched.clone()
        del spec["state"]
        return spec

    def state_spec(self, env) -> Composite:
        return Composite({"state": env.full_observation_spec_unbatched["state"].clone()})

    def action_mask_spec(self, env):
        return None

    def info_spec(self, env):
        return None

    def action_spec(self, env) -> Composite:
        return env.full_action_spec_unbatched

    @staticmethod
    def env_name() -> str:
        return "bearing_formation"


class _BearingTasks(Task):
    @staticmethod
    def associated_class():
        return BearingTaskClass


BearingTask = _BearingTasks("BearingTask", {name.upper(): None for name in list_scenarios()})
"""One BenchMARL task per registered scenario (``BearingTask.CASE2``, ``BearingTask.RAND2D_F6``, ...)."""

__all__ = ["BearingTask", "BearingTaskClass"]
