"""MAPPO (shared actor, centralised critic) on the batched TorchRL env, TorchRL's own modules and loss.

    python examples/torchrl_mappo.py --iterations 50 --save mappo.pt    (needs: pip install -e '.[torchrl]')
    bearing leaderboard --suite default --policy mappo.pt                 (ranks the actor: agents.foreign)

The actor sees each follower's own observation only (MultiAgentMLP, centralised=False, shared
parameters); the critic, used in training only, sees all followers' observations of a world.
"""

from __future__ import annotations

import argparse

import torch
from tensordict.nn import NormalParamExtractor, TensorDictModule
from torch import nn
from torchrl.collectors import Collector
from torchrl.data.replay_buffers import ReplayBuffer
from torchrl.data.replay_buffers.samplers import SamplerWithoutReplacement
from torchrl.data.replay_buffers.storages import LazyTensorStorage
from torchrl.modules import MultiAgentMLP, ProbabilisticActor, TanhNormal
from torchrl.objectives import ClipPPOLoss, ValueEstimators

from bearing_env.integrations.torchrl import GROUP, BearingTorchEnv


def make_actor(env: BearingTorchEnv, width: int = 64) -> ProbabilisticActor:
    """The decentralised actor: one MLP shared by the followers, on each one's own observation."""
    n_f, d, size = env.n_f, env.d, env.vec.layout.size
    u_max = float(env.vec.action_space.high[0])  # the action spec's bound: u_max, or 1 with normalized=True
    actor_net = nn.Sequential(
        MultiAgentMLP(
            n_agent_inputs=size,
            n_agent_outputs=2 * d,
            n_agents=n_f,
            centralised=False,
            share_params=True,
            depth=2,
            num_cells=width,
            activation_class=nn.Tanh,
        ),
        NormalParamExtractor(),
    )
    return ProbabilisticActor(
        TensorDictModule(actor_net, in_keys=[(GROUP, "observation")], out_keys=[(GROUP, "loc"), (GROUP, "scale")]),
        in_keys=[(GROUP, "loc"), (GROUP, "scale")],
        out_keys=[(GROUP, "action")],
        spec=env.full_action_spec_unbatched,
        distribution_class=TanhNormal,
        distribution_kwargs={"low": -u_max, "high": u_max},
        return_log_prob=True,
    )


def train(
    scenario="case1_random_start",
    iterations=10,
    num_worlds=32,
    steps_per_batch=64,
    epochs=4,
    seed=0,
    save=None,
    normalized=False,
):
    """MAPPO for ``iterations``; returns the mean reward per iteration. ``save``: a ``.pt`` path for the
    actor's weights (``bearing leaderboard --policy PATH`` ranks it: agents.foreign), its JSON beside it
    saying which spaces it was trained on (``normalized``: float32 in [-1, 1])."""
    torch.manual_seed(seed)
    env = BearingTorchEnv(scenario, num_worlds=num_worlds, seed=seed, max_cycles=500, normalized=normalized)
    n_f, size = env.n_f, env.vec.layout.size
    actor = make_actor(env)
    critic = TensorDictModule(
        MultiAgentMLP(
            n_agent_inputs=size,
            n_agent_outputs=1,
            n_agents=n_f,
            centralised=True,
            share_params=True,
            depth=2,
            num_cells=64,
            activation_class=nn.Tanh,
        ),
        in_keys=[(GROUP, "observation")],
        out_keys=[(GROUP, "state_value")],
    )
    frames = num_worlds * steps_per_batch
    collector = Collector(env, actor, frames_per_batch=frames, total_frames=frames * iterations)
    buffer = ReplayBuffer(
        storage=LazyTensorStorage(frames), sampler=SamplerWithoutReplacement(), batch_size=frames // 4
    )
    loss = ClipPPOLoss(
        actor_network=actor, critic_network=critic, clip_epsilon=0.2, entropy_coeff=1e-3, normalize_advantage=False
    )
    loss.set_keys(
        reward=(GROUP, "reward"),
        action=(GROUP, "action"),
        value=(GROUP, "state_value"),
        done=(GROUP, "done"),
        terminated=(GROUP, "terminated"),
    )
    loss.make_value_estimator(ValueEstimators.GAE, gamma=0.99, lmbda=0.95)
    optim = torch.optim.Adam(loss.parameters(), 3e-4)
    history = []
    for batch in collector:
        for key in ("done", "terminated"):  # a world's end is every follower's end
            batch.set(
                ("next", GROUP, key),
                batch.get(("next", key)).unsqueeze(-1).expand(batch.get_item_shape(("next", GROUP, "reward"))),
            )
        with torch.no_grad():
            loss.value_estimator(
                batch, params=loss.critic_network_params, target_params=loss.target_critic_network_params
            )
        buffer.extend(batch.reshape(-1))
        for _ in range(epochs):
            for _ in range(4):
                sample = buffer.sample()
                out = loss(sample)
                total = out["loss_objective"] + out["loss_critic"] + out["loss_entropy"]
                optim.zero_grad()
                total.backward()
                nn.utils.clip_grad_norm_(loss.parameters(), 1.0)
                optim.step()
        history.append(float(batch.get(("next", GROUP, "reward")).mean()))
        print(f"iteration {len(history)}: mean reward {history[-1]:.4f}", flush=True)
    collector.shutdown()
    if save is not None:
        from agents.foreign import describe
        from bearing_env.io import atomic_path

        with atomic_path(save) as tmp:  # its folder is created
            torch.save(actor.state_dict(), tmp)
        name = f"torchrl-mappo-{scenario}" + ("-normalized" if normalized else "")  # the entry's name
        describe(save, name=name, observation="normalized" if normalized else "raw")
    return history


if __name__ == "__main__":
    ap = argparse.ArgumentParser(
        description=__doc__.splitlines()[0], formatter_class=argparse.ArgumentDefaultsHelpFormatter
    )
    ap.add_argument("--iterations", type=int, default=10, help="MAPPO iterations (collect, then update)")
    ap.add_argument("--scenario", default="case1_random_start", help="a registered scenario (bearing scenarios)")
    ap.add_argument(
        "--save", default=None, help="write the actor's weights to this .pt (then: bearing leaderboard --policy SAVE)"
    )
    ap.add_argument(
        "--normalized", action="store_true", help="train on the normalized=True spaces (float32 in [-1, 1])"
    )
    args = ap.parse_args()
    train(args.scenario, args.iterations, save=args.save, normalized=args.normalized)
