"""What the per-follower harness adds: one act of a foreign entry (benchmark.harness.IsolatedPolicy, one
process per follower, sandboxed where the machine allows) against the same law acting in process, on
the same observations, per follower-step; beside it the floor of the design on this machine: one
round of a 300-byte message to as many trivial child processes (an echo over a socketpair each) and
their answers.

Every figure is the median of --repeats batches of --calls acts, the rows timed in turns
(speed/timing.py); the env's own step is the same for both and is not timed.

    python speed/bench_harness.py [--repeats 5] [--calls 2000] [--out docs/performance.md]
"""

from __future__ import annotations

import argparse

from timing import check_section, interleaved, marks, per_call, replace_section

CASES = (("case2", 1), ("case2", 10), ("gen3d@1000000", 1))  # (scenario, worlds)
LAW = "pd"  # a registered baseline: in process, and as the foreign entry the harness runs


def echo_round(children: int, calls: int) -> float:
    """Seconds per round of a 300-byte message to ``children`` echo processes and their 20-byte answers."""
    import os
    import socket
    import time

    socks = []
    for _ in range(children):
        mine, theirs = socket.socketpair()
        if os.fork() == 0:  # the child echoes until its connection closes
            mine.close()
            while data := theirs.recv(4096):
                theirs.sendall(data[:20])
            os._exit(0)
        theirs.close()
        socks.append(mine)
    msg = b"x" * 300
    try:
        for _ in range(100):  # warm-up
            for s in socks:
                s.sendall(msg)
            for s in socks:
                s.recv(4096)
        t0 = time.perf_counter()
        for _ in range(calls):
            for s in socks:
                s.sendall(msg)
            for s in socks:
                s.recv(4096)
        return (time.perf_counter() - t0) / calls
    finally:
        for s in socks:
            s.close()
        for _ in socks:
            os.wait()


def measure(repeats: int, calls: int) -> list[dict]:
    import numpy as np

    import bearing_env
    from baselines import make_baseline
    from bearing_env.policy import spec_of
    from benchmark.harness import IsolatedPolicy, isolation

    rows = []
    for name, worlds in CASES:
        env = bearing_env.VectorBearingEnv(name, num_worlds=worlds)
        obs, _ = env.reset(seed=list(range(worlds)))
        start = np.zeros(worlds, dtype=bool)
        local, foreign = make_baseline(LAW), IsolatedPolicy(LAW)
        for p in (local, foreign):
            p.reset(spec_of(env), worlds, seed=list(range(worlds)))
        try:
            np.testing.assert_array_equal(local.act(obs, start), foreign.act(obs, start))  # the same law
            acts = {"in process": local.act, "harness": foreign.act}
            runners = {k: per_call(lambda a=a, o=obs, s=start: a(o, s), calls) for k, a in acts.items()}
            runners["floor"] = lambda n=env.n_f: echo_round(n, calls)
            t = interleaved(runners, repeats)
        finally:
            foreign.close()
        n_f = env.n_f
        rows.append(
            {
                "scenario": name,
                "worlds": worlds,
                "followers": n_f,
                "in_process_us": 1e6 * t["in process"],
                "harness_us": 1e6 * t["harness"],
                "added_per_follower_step_us": 1e6 * (t["harness"] - t["in process"]) / n_f,
                "floor_per_follower_step_us": 1e6 * t["floor"] / n_f,
                "isolation": isolation(),
            }
        )
    return rows


def main(argv=None) -> int:
    from bearing_env.io import machine

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=5, help="timed batches per row (median)")
    ap.add_argument("--calls", type=int, default=2000, help="acts per batch")
    ap.add_argument("--out", help="replace the harness section of this page (docs/performance.md)")
    args = ap.parse_args(argv)
    if args.out:
        check_section(args.out, "harness")
    rows = measure(args.repeats, args.calls)
    lines = [
        "| scenario | worlds | followers | act in process (µs) | act through the harness (µs) "
        "| added per follower-step (µs) | floor: echo processes, per follower-step (µs) |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        lines.append(
            f"| {r['scenario']} | {r['worlds']} | {r['followers']} | {r['in_process_us']:.1f} | {r['harness_us']:.1f} "
            f"| {r['added_per_follower_step_us']:.1f} | {r['floor_per_follower_step_us']:.1f} |"
        )
    note = (
        f"`{LAW}` in process and as a foreign entry (isolation: {rows[0]['isolation']}) on {machine()['cpu']}, "
        f"{machine()['cores']} cores; medians of {args.repeats} batches of {args.calls} acts, in turns. "
        "`python speed/bench_harness.py [--out docs/performance.md]`"
    )
    print("\n".join(lines) + "\n\n" + note)
    if args.out:
        begin, end = marks("harness")
        replace_section(args.out, "harness", begin + "\n" + "\n".join(lines) + "\n\n" + note + "\n" + end)
        print(f"wrote the harness section of {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
