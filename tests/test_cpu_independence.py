"""The same numbers on any x86-64 CPU (issue 22 item 6): nothing that shapes a trajectory goes
through a CPU-dispatched kernel. Episodes of every entry family (a tuned PD, a 3-D non-smooth
adaptive law, a prior-tuned adaptive law, the zero policy, an RL checkpoint from scratch, a
residual one and a BenchMARL actor) on a 3-D and a 2-D two-link formation and a noisy Case 1 (tanh-sine leaders) are
bit-identical with numpy's SIMD dispatch limited to x86-64-v2, MKL limited to SSE4.2, ATen to its
default kernels and glibc to its code for CPUs without AVX-512, AVX2 or FMA (x86-64 before
Haswell: glibc's libm would pick other variants of sin, cos, exp and log there, 1 ulp apart on
about 0.07 % of arguments; the simulator calls none, bearing_env.core.elementary), and with numba
compiling for a generic x86-64 instead of this host."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = [pytest.mark.slow, pytest.mark.alone]

ENTRIES = (
    "zero,pd-tuned,paper,smooth+projection+prior-tuned,rl:ppo-deepsets,rl:ppo-integral,rl:residual-sampled,rl:ippo"
)
SCENARIOS = "gen3d@1000003,adapt2d@1000001,noise_1deg"
SCRIPT = """
import json, sys
from benchmark.entries import all_entries
from benchmark.evaluate import evaluate
from benchmark.jobs import Job
from bearing_env.registry import make_scenario
entries = {e.name: e for e in all_entries()}
rows = []
for name in sys.argv[1].split(","):
    for scenario in sys.argv[2].split(","):
        job = Job(entries[name], make_scenario(scenario), "x", (1000000, 1000001), scenario.partition("@")[0])
        rows += [{k: (v.hex() if isinstance(v, float) else v) for k, v in r.items()} for r in evaluate(job)["rows"]]
print(json.dumps(rows))
"""
LIMITED = {
    "NPY_DISABLE_CPU_FEATURES": "X86_V4 X86_V3 AVX512_ICL AVX512_SPR",
    "MKL_ENABLE_INSTRUCTIONS": "SSE4_2",
    "ATEN_CPU_CAPABILITY": "default",
    "GLIBC_TUNABLES": "glibc.cpu.hwcaps=-AVX512F,-AVX2,-FMA",
}


def _episodes(**env) -> list[dict]:
    out = subprocess.run(
        [sys.executable, "-c", SCRIPT, ENTRIES, SCENARIOS],
        capture_output=True,
        text=True,
        env={**os.environ, **env},
        timeout=1500,
        check=True,
    )  # numba's cache is keyed by CPU
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_episodes_are_bit_identical_whatever_the_cpu_dispatch():
    host = _episodes()
    # 4 scripted entries and 3 SB3 ones (5 training runs each), on 3 scenarios, 2 episodes each
    seeds = len(
        list((Path(__file__).resolve().parent.parent / "agents" / "checkpoints" / "ppo-deepsets").glob("d2_seed*.zip"))
    )  # training seeds per RL entry and d (make train)
    marl = [r for r in host if r["entry"] == "rl:ippo"]  # a BenchMARL actor (agents.foreign): 2-D formations only
    assert {r["entry"] for r in host} == set(ENTRIES.split(",")) and len(host) - len(marl) == (4 + 3 * seeds) * 3 * 2
    assert len(marl) >= 5 * 2 and {r["train_seed"] for r in marl} == set(range(5))
    assert _episodes(**LIMITED) == host
    assert _episodes(NUMBA_CPU_NAME="generic") == host
