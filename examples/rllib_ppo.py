"""Multi-agent PPO with parameter sharing in RLlib (new API stack) on the bearing-only env.

RLlib's own PettingZoo adapter (``ParallelPettingZooEnv``) wraps ``bearing_env.parallel_env`` as is:
every follower maps to one shared RLModule. Episodes are ``--horizon`` seconds (the scenario's own
is 30-100 s, 3 000-10 000 steps, so RLlib would report no episode metric for a long while).

    pip install -e '.[rl,rllib]'
    python examples/rllib_ppo.py --scenario case2 --iterations 20

After training, the shared module is saved (``--save DIR``, RLlib's own ``save_to_path``) and read
back as data by ``agents.foreign`` (no RLlib code at evaluation), which acts through the benchmark's
own ``rollout`` (deterministic: the mean action, unsquashed to ±u_max as RLlib's
``normalize_actions`` does in training); ``bearing leaderboard --policy DIR`` ranks it.
"""

from __future__ import annotations

import argparse


def make_env(config: dict):
    from ray.rllib.env.wrappers.pettingzoo_env import ParallelPettingZooEnv

    import bearing_env

    return ParallelPettingZooEnv(
        bearing_env.parallel_env(config["scenario"], horizon=config["horizon"], normalized=config["normalized"])
    )


def build(scenario: str = "case2", horizon: float = 5.0, batch: int = 2000, seed: int = 0, normalized: bool = False):
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.rllib.core.rl_module.multi_rl_module import MultiRLModuleSpec
    from ray.rllib.core.rl_module.rl_module import RLModuleSpec
    from ray.tune.registry import register_env

    register_env("bearing_formation", make_env)
    config = (
        PPOConfig()
        .environment(
            "bearing_formation", env_config={"scenario": scenario, "horizon": horizon, "normalized": normalized}
        )
        .env_runners(num_env_runners=0)
        .multi_agent(policies={"shared"}, policy_mapping_fn=lambda agent_id, *args, **kwargs: "shared")
        .rl_module(rl_module_spec=MultiRLModuleSpec(rl_module_specs={"shared": RLModuleSpec()}))
        .training(train_batch_size_per_learner=batch, minibatch_size=batch // 4, num_epochs=4, lr=3e-4, gamma=0.99)
        .debugging(seed=seed)
    )
    return config.build_algo()


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.ArgumentDefaultsHelpFormatter
    )
    ap.add_argument("--scenario", default="case2", help="a registered scenario (bearing scenarios)")
    ap.add_argument("--horizon", type=float, default=5.0, help="training episode length (s)")
    ap.add_argument("--iterations", type=int, default=2, help="PPO iterations (algo.train() calls)")
    ap.add_argument("--batch", type=int, default=2000, help="env steps per iteration (all agents)")
    ap.add_argument("--save", default=None, help="folder for the trained RLModule; None: a temporary one")
    ap.add_argument(
        "--normalized", action="store_true", help="train on the normalized=True spaces (float32 in [-1, 1])"
    )
    args = ap.parse_args(argv)

    import tempfile
    from pathlib import Path

    import ray

    import bearing_env
    from agents.foreign import ForeignActor, describe
    from bearing_env.rollout import rollout

    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, ignore_reinit_error=True)
    try:
        algo = build(args.scenario, args.horizon, args.batch, normalized=args.normalized)
        for i in range(args.iterations):
            res = algo.train()
            ret = res.get("env_runners", {}).get("episode_return_mean", float("nan"))
            steps = res["num_env_steps_sampled_lifetime"]
            print(f"iteration {i + 1}: {steps} env steps, episode return mean {ret:.3f}")
        # RLlib saves to absolute paths only: a relative --save is resolved against the working folder
        save = str(Path(args.save).resolve()) if args.save else tempfile.mkdtemp(prefix="rllib_module_")
        algo.get_module("shared").save_to_path(save)
        name = f"rllib-ppo-{args.scenario}" + ("-normalized" if args.normalized else "")  # the entry's name
        describe(save, name=name, observation="normalized" if args.normalized else "raw")
        env = bearing_env.VectorBearingEnv(args.scenario, num_worlds=4, horizon=args.horizon)
        r = rollout(ForeignActor.load(save), env, seed=0)
        final = float(r.position_error[-1].max(axis=1).mean())
        print(f"greedy policy on 4 episodes: mean final position error {final:.3f} m")
        algo.stop()
        return {
            "iterations": args.iterations,
            "final_position_error": final,
            "episode_return_mean": ret,
            "module": save,
        }
    finally:
        ray.shutdown()


if __name__ == "__main__":
    main()
