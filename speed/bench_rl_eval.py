"""Learned entries against analytic ones: the wall time of one leaderboard job (an entry on one
scenario's 10 seeds, audit included; an RL entry: every training seed's checkpoint on every
episode), and the RL policies evaluated as before this change for comparison (the torch forward
called from the step-by-step Python loop).

Every figure is the median of --repeats timed runs, the rows of a scenario timed in turns
(speed/timing.py). `make bench-full` puts this table in docs/performance.md (speed/bench_env.py).

    python speed/bench_rl_eval.py [--out docs/performance.md]
"""

from __future__ import annotations

import argparse
from pathlib import Path

from timing import check_section, interleaved, marks, per_call, replace_section

SCENARIOS = ("case2", "gen2d@1000000", "gen3d@1000000")
ENTRIES = ("pd-tuned", "sampled-tuned", "rl:ppo-deepsets", "rl:ppo-integral", "rl:residual-pd", "rl:residual-sampled")
SEEDS = tuple(range(10))
CHECKPOINT = Path(__file__).resolve().parent.parent / "agents/checkpoints/ppo-integral/d2_seed0.zip"
TORCH_SCENARIOS = ("case2",)  # the torch comparison column (twice the time of the compiled path) on these only


def _variant(entry, change):
    """The entry with every loaded checkpoint passed through ``change(policy) -> policy``."""
    import dataclasses

    from benchmark.entries import Entry

    @dataclasses.dataclass(frozen=True)
    class Changed(Entry):
        def load(self, checkpoint=None):
            return change(super().load(checkpoint))

    return Changed(**dataclasses.asdict(entry))


def _on_torch(policy):
    """A set policy evaluated by torch step by step (the path before agents.compiled)."""
    policy.__dict__.update(network_kernel=None, _law=None)
    return policy


def _step_by_step(policy):
    """A kernel-law policy whose kernel the step-by-step Python loop calls (one call per control step)."""
    from bearing_env.rollout import Uncompiled

    class StepByStep(Uncompiled):
        compiled = None

        def __getattr__(self, name):  # obs_max_degree, config: the policy's
            return getattr(self.policy, name)

    return StepByStep(policy)


MARL = ("rl:ippo", "rl:mappo")  # the shipped BenchMARL actors (agents.foreign): 2-D formations of degree <= 4


def job_seconds(scenario: str, repeats: int, names=None, slow=None) -> dict:
    """Seconds of one evaluate(job) per entry of ``names`` (default: ENTRIES) on ``scenario``, and with
    ``slow = (label, change)`` per RL entry whose checkpoints pass through ``change`` ("NAME (label)")."""
    from bearing_env import make_scenario
    from benchmark.entries import entries_from, rl_entries
    from benchmark.evaluate import evaluate
    from benchmark.jobs import Job

    names = ENTRIES if names is None else names
    s = make_scenario(scenario)
    runners = {}
    entries = entries_from([e for e in names if not e.startswith("rl:")]) + [e for e in rl_entries() if e.name in names]
    for e in entries:
        runners[e.name] = lambda e=e: _timed(evaluate, Job(e, s, "bench", SEEDS, scenario))
        if e.kind == "rl" and slow:
            changed = _variant(e, slow[1])
            runners[f"{e.name} ({slow[0]})"] = lambda e=changed: _timed(evaluate, Job(e, s, "bench", SEEDS, scenario))
    return interleaved(runners, repeats)


def marl_line(repeats: int, scenario: str = "case2") -> str:
    """Seconds of one ``scenario`` job of each shipped multi-agent actor in the fused rollout and with its
    kernel called step by step from Python (the path before agents.foreign.mlp_law), and of pd-tuned's,
    timed in turns."""
    from benchmark.entries import rl_entries

    t = job_seconds(scenario, repeats, ("pd-tuned", *MARL), ("step by step", _step_by_step))
    runs = {len(e.checkpoints()) for e in rl_entries() if e.name in MARL}
    cells = [
        f"`{e}` {t[e]:.2f} s ({t[e] / t['pd-tuned']:.0f}×), step by step {t[e + ' (step by step)']:.2f} s" for e in MARL
    ]
    return (
        f"The multi-agent actors (agents.foreign, the MLP in the fused rollout) on {scenario}, "
        f"{'/'.join(map(str, sorted(runs)))} checkpoints × {len(SEEDS)} episodes: "
        + "; ".join(cells)
        + f"; `pd-tuned` {t['pd-tuned']:.2f} s. `python speed/bench_rl_eval.py`"
    )


def network_line(repeats: int, rows: int = 30, calls: int = 300) -> str:
    """µs per follower-decision of the shipped 2-D ``rl:ppo-integral`` network in its kernel (``rows``
    followers at once, 3 real neighbour slots of 4) and of its tanh alone (as many values, the same tanh),
    timed in turns."""
    import numpy as np
    from numba import njit

    from agents.checkpoint import RLPolicy
    from agents.compiled import _set_actions
    from bearing_env.core.elementary import tanh

    @njit(error_model="numpy")
    def tanhs(x, out, reps):
        for _ in range(reps):
            for i in range(x.shape[0]):
                out[i] = tanh(x[i])

    kernel = RLPolicy.load(CHECKPOINT).network_kernel
    d, slots = 2, 4
    slot = 1 + 3 * d
    x = np.random.default_rng(0).normal(0, 0.3, (rows, slots * slot + d + kernel.memory))
    x[:, [k * slot for k in range(slots)]] = [1.0, 1.0, 1.0, 0.0]  # the real-slot marks
    net = kernel.net(np.arange(x.shape[1] - kernel.memory), rows)
    net.x[:] = x
    net.where[:, 2] = np.arange(rows) * slots
    out = np.empty((rows, d))
    widths = [int(kernel.table[a:b, 0].sum()) for a, b in kernel.ranges[:2]]
    n_tanh = 3 * widths[0] + 2 * widths[1]  # phi's layers on each real slot, rho's twice (the centring term)
    t_in, t_out = np.random.default_rng(1).normal(0, 1.0, n_tanh * rows), np.empty(n_tanh * rows)
    t = interleaved(
        {
            "net": per_call(lambda: _set_actions(net, rows, out), calls),
            "tanh": per_call(lambda: tanhs(t_in, t_out, 1), calls),
        },
        max(5, repeats),
    )
    net_us, tanh_us = t["net"] / rows * 1e6, t["tanh"] / rows * 1e6
    return (
        f"The network per follower-decision (shipped 2-D `rl:ppo-integral`, {rows} followers at once, 3 real "
        f"slots): {net_us:.1f} µs, of which its {n_tanh} tanh {tanh_us:.1f} µs ({tanh_us / net_us:.0%}; "
        f"{tanh_us / n_tanh * 1e3:.1f} ns each). `python speed/bench_rl_eval.py`"
    )


def _timed(fn, *args) -> float:
    import time

    t0 = time.perf_counter()
    fn(*args)
    return time.perf_counter() - t0


MARK = marks("rl_eval")  # the section of docs/performance.md this script can replace


def table(repeats: int, before: bool = True) -> list[str]:
    """The markdown section (between the MARK comments), printed as it goes; without ``before``, the
    current paths only (no torch column, no step-by-step MARL runs: the quick bench)."""
    from bearing_env import make_scenario
    from bearing_env.io import machine
    from benchmark.entries import rl_entries

    rl = {e.name: e for e in rl_entries() if e.name in ENTRIES}
    runs = {len([c for c in e.checkpoints() if c.name.startswith("d2_")]) for e in rl.values()}
    lines = [
        MARK[0],
        f"One leaderboard job: an entry on one scenario's {len(SEEDS)} seeds with its audit (an `rl:` "
        f"entry: {'/'.join(map(str, sorted(runs)))} checkpoints × {len(SEEDS)} episodes, one per training "
        f"seed); seconds, median of {repeats} runs timed in turns, on {machine()['cpu']}; in brackets the ratio "
        "to `pd-tuned`'s job, and for an `rl:` entry that ratio per checkpoint (its job over its checkpoints: "
        "what the same number of episodes costs). `python speed/bench_rl_eval.py [--out docs/performance.md]`",
        "",
        "| scenario | " + " | ".join(ENTRIES) + (" | RL on torch step by step (before) |" if before else " |"),
        "|---|" + "---|" * (len(ENTRIES) + before),
    ]
    print("\n".join(lines), flush=True)
    for scenario in SCENARIOS:
        slow = ("torch", _on_torch) if before and scenario in TORCH_SCENARIOS else None
        t = job_seconds(scenario, repeats, slow=slow)
        base, d = t["pd-tuned"], make_scenario(scenario).d
        cells = []
        for e in ENTRIES:
            cell = f"{t[e]:.2f} s"
            if e in rl:
                n = len([c for c in rl[e].checkpoints() if c.name.startswith(f"d{d}_")])
                cell += f" ({t[e] / base:.0f}×; {t[e] / base / n:.1f}× per checkpoint)"
            elif e != "pd-tuned":
                cell += f" ({t[e] / base:.1f}×)"
            cells.append(cell)
        if before:
            cells.append(
                ", ".join(f"{e.removeprefix('rl:')} {t[e + ' (torch)']:.1f} s" for e in ENTRIES if e.startswith("rl:"))
                if scenario in TORCH_SCENARIOS
                else "not timed"
            )
        lines.append(f"| {scenario} | " + " | ".join(cells) + " |")
        print(lines[-1], flush=True)
    if before:
        lines += ["", marl_line(repeats)]
        print(lines[-1], flush=True)
    lines += ["", network_line(repeats)]
    print(lines[-1], flush=True)
    return lines + [MARK[1]]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3, help="timed runs per row (median reported)")
    ap.add_argument("--out", help="replace this section of a page written by speed/bench_env.py (its rl_eval marks)")
    args = ap.parse_args(argv)
    if args.out:
        check_section(args.out, "rl_eval")
    text = "\n".join(table(args.repeats))
    if args.out:
        replace_section(args.out, "rl_eval", text)


if __name__ == "__main__":
    main()
