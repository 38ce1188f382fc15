"""`import bearing_env` stays light: no torch, no SB3, no matplotlib until rendering."""

import os
import subprocess
import sys


def test_import_bearing_env_is_light():
    code = (
        "import sys, bearing_env, baselines; "
        "print(sorted(m for m in ('torch', 'stable_baselines3', 'matplotlib') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test_the_budget_column_is_written_without_torch():
    """The report stage's budget prose (benchmark.entries.conditions) is arithmetic on JSON records: every
    shipped entry's, RL ones included, is written without importing torch or SB3."""
    code = (
        "import sys; from benchmark.entries import all_entries, conditions; "
        "rl = [conditions(e)['budget'] for e in all_entries() if e.kind == 'rl']; "
        "print(len(rl), sorted(m for m in ('torch', 'stable_baselines3') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    out = out.split(maxsplit=1)
    assert int(out[0]) >= 5 and out[1].strip() == "[]"


def test_numba_cache_is_keyed_by_the_kernel_sources(tmp_path):
    """Any source edit moves the cache folder (numba alone would keep stale callees)."""
    code = "import numba, bearing_env; print(numba.config.CACHE_DIR)"

    def run(env):
        return subprocess.run(
            [sys.executable, "-c", code], capture_output=True, text=True, check=True, env=env
        ).stdout.strip()

    import os

    from bearing_env._numba_cache import _source_hash

    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    assert run(env).endswith(_source_hash())
    assert run(dict(env, NUMBA_CACHE_DIR=str(tmp_path))) == str(tmp_path)


def test_a_moved_checkout_loads_the_kernels_compiled_before(tmp_path):
    """The kernels' cache files are named by their path inside the checkout (not its absolute path):
    a copy of the packages elsewhere, with the same sources, loads a kernel the first copy compiled."""
    import shutil
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    for copy in ("a", "b"):
        for pkg in ("bearing_env", "baselines", "agents"):
            shutil.copytree(
                root / pkg, tmp_path / copy / pkg, ignore=shutil.ignore_patterns("*.zip", "*.pt", "__pycache__")
            )
    code = (
        "import numpy as np, bearing_env; from bearing_env.core.models import regressor_batch as f; "
        "z = np.zeros((1, 2)); f(0, 3, z, z, z, z); "
        "print(sum(f.stats.cache_hits.values()), sum(f.stats.cache_misses.values()), bearing_env.__file__)"
    )
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "PYTHONPATH")}
    env["XDG_CACHE_HOME"] = str(tmp_path / "cache")

    def run(copy):
        out = subprocess.run(
            [sys.executable, "-c", code], cwd=tmp_path / copy, capture_output=True, text=True, env=env, check=True
        ).stdout.split()
        assert out[-1] == str(tmp_path / copy / "bearing_env" / "__init__.py")  # the copy's own package
        return Counter(hits=int(out[-3]), misses=int(out[-2]))

    from collections import Counter

    assert run("a")["misses"] == 1
    assert run("b") == Counter(hits=1, misses=0)  # another folder, the same sources: loaded, not compiled


_RACER = """
import os, sys, time
import numpy as np
import bearing_env  # installs the cache lock
from numba import njit
from numba.core.caching import IndexDataCacheFile

barrier, me = sys.argv[1], sys.argv[2]
plain_save_index = IndexDataCacheFile._save_index

def save_index_at_the_barrier(self, overloads):
    open(os.path.join(barrier, me), "w").close()  # arrive, then wait (at most 3 s) for the other
    t = time.time()
    while len(os.listdir(barrier)) < 2 and time.time() - t < 3:
        time.sleep(0.05)
    plain_save_index(self, overloads)

IndexDataCacheFile._save_index = save_index_at_the_barrier
sys.path.insert(0, barrier + "/..")
from racemod import f
print(f(np.int64(2)) if me == "int" else f(2.5))
"""


def test_processes_compiling_one_function_at_once_keep_both_cache_entries(tmp_path):
    """numba's cache index has no cross-process arbitration: two processes that both read an empty
    index before either writes it store their two signatures under one data file. With the lock
    (bearing_env._numba_cache) the second waits for the first, and a third process loads both."""
    (tmp_path / "racemod.py").write_text("from numba import njit\n\n@njit(cache=True)\ndef f(x):\n    return x * 3\n")
    barrier = tmp_path / "barrier"
    barrier.mkdir()
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"))
    racers = [
        subprocess.Popen([sys.executable, "-c", _RACER, str(barrier), kind], env=env, stdout=subprocess.PIPE, text=True)
        for kind in ("int", "float")
    ]
    assert [p.communicate(timeout=120)[0].split() for p in racers] == [["6"], ["7.5"]]
    check = (
        "import numpy as np, bearing_env, sys; sys.path.insert(0, %r); from racemod import f; "
        "print(f(np.int64(2)), f(2.5), sum(f.stats.cache_hits.values()), sum(f.stats.cache_misses.values()))"
    )
    out = subprocess.run(
        [sys.executable, "-c", check % str(tmp_path)], env=env, capture_output=True, text=True, check=True
    ).stdout.split()
    assert out == ["6", "7.5", "2", "0"]


def _imports(path) -> set[str]:
    """The modules a source file imports (absolute names; relative ones resolved in its package)."""
    import ast
    from pathlib import Path

    path = Path(path)
    package = ".".join(path.with_suffix("").parts[:-1])
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = package.rsplit(".", node.level - 1)[0] if node.level > 1 else package
            out.add(f"{base}.{node.module}" if node.level and node.module else node.module or base)
    return out


def test_the_layers_and_the_pipeline_stages_import_downwards_only():
    """bearing_env imports no upper layer, baselines no agents or benchmark; each stage of the
    benchmark pipeline imports earlier stages only (entries -> jobs -> evaluate -> aggregate ->
    report), and the stages the wiring composes never import the wiring or the CLI."""
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    forbidden = {
        "bearing_env": ("baselines", "agents", "benchmark", "studies"),
        "baselines": ("agents", "benchmark", "studies"),
        "agents": ("studies",),
    }
    for package, above in forbidden.items():
        for f in (root / package).rglob("*.py"):
            bad = {m for m in _imports(f.relative_to(root)) if m.split(".")[0] in above}
            assert not bad, (f, bad)
    order = ["entries", "jobs", "evaluate", "execute", "aggregate", "report", "leaderboard", "cli"]
    allowed = {
        "evaluate": set(),
        "execute": {"evaluate", "jobs"},
        "aggregate": {"evaluate", "resample", "views"},
        "report": {"aggregate", "evaluate", "html", "views"},
    }  # html: the report stage's HTML page

    def uses(module):
        return {m.split(".")[1] for m in _imports(f"benchmark/{module}.py") if m.startswith("benchmark.")}

    # the aggregate stage's parts: the bootstrap (imports nothing) and the views (the bootstrap, the scoring)
    assert uses("resample") == set() and uses("views") <= {"evaluate", "resample"}, (uses("resample"), uses("views"))
    html = uses("html")
    assert html <= {"aggregate", "evaluate", "views"}, html
    for k, stage in enumerate(order[:-1]):
        mine = {m.split(".")[1] for m in _imports(f"benchmark/{stage}.py") if m.startswith("benchmark.")}
        assert not mine & set(order[k + 1 :]), (stage, mine)
        if stage in allowed:
            assert mine <= allowed[stage], (stage, mine)
    agents_use = {
        m for f in (root / "agents").rglob("*.py") for m in _imports(f.relative_to(root)) if m.startswith("benchmark")
    }
    assert agents_use == set(), agents_use  # scoring is at the bottom (bearing_env.scoring)


def _project_graph() -> dict[str, set[str]]:
    """Each module of the four packages -> the project modules it imports anywhere in its source (inside
    functions too; ``if TYPE_CHECKING:`` blocks aside), ``from pkg import mod`` counted as mod."""
    import ast
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    files = {
        ".".join(f.relative_to(root).with_suffix("").parts).removesuffix(".__init__"): f
        for pkg in ("bearing_env", "baselines", "agents", "benchmark")
        for f in (root / pkg).rglob("*.py")
    }

    def resolve(m):
        while m and m not in files:
            m = m.rpartition(".")[0]
        return m

    graph = {}
    for name, f in files.items():
        tree, package = ast.parse(f.read_text()), name if f.name == "__init__.py" else name.rpartition(".")[0]
        typing_only = {
            id(n)
            for node in ast.walk(tree)
            if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.dump(node.test)
            for b in node.body
            for n in ast.walk(b)
        }
        out = set()
        for node in ast.walk(tree):
            if id(node) in typing_only:
                continue
            if isinstance(node, ast.Import):
                out |= {resolve(a.name) for a in node.names}
            elif isinstance(node, ast.ImportFrom):
                base = package.rsplit(".", node.level - 1)[0] if node.level > 1 else package
                m = (f"{base}.{node.module}" if node.module else base) if node.level else node.module
                subs = {f"{m}.{a.name}" for a in node.names} & set(files)
                out |= subs | ({resolve(m)} if len(subs) < len(node.names) else set())
        graph[name] = out - {None, "", name}
    return graph


def test_no_import_cycles_not_even_inside_functions():
    """No module of the project imports, at any depth and however late, a module that imports it back: a
    shared piece lives below both (agents.memory, bearing_env.video, registry.load_scenario)."""
    from graphlib import CycleError, TopologicalSorter

    graph = _project_graph()
    assert "agents.memory" in graph["agents.compiled"] and "bearing_env.rollout" in graph["bearing_env.video"]
    try:
        tuple(TopologicalSorter(graph).static_order())
    except CycleError as e:
        raise AssertionError(f"import cycle: {' -> '.join(e.args[1])}") from None


def test_the_evaluate_stage_is_light_and_the_studies_are_not_shipped():
    code = (
        "import sys, benchmark.evaluate; "
        "print(sorted(m for m in ('torch', 'baselines', 'agents', 'benchmark.entries', 'matplotlib') "
        "if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
    from pathlib import Path

    import tomllib

    meta = tomllib.loads((Path(__file__).resolve().parent.parent / "pyproject.toml").read_text())
    shipped = meta["tool"]["setuptools"]["packages"]["find"]["include"]
    assert "benchmark*" in shipped and not any(p.startswith(("studies", "tests")) for p in shipped)


def test_torch_is_pinned_where_the_project_installs_itself_not_for_users():
    """make (and so CI) installs with constraints.txt, which pins the CPU wheel; the extras accept a range."""
    import re
    from pathlib import Path

    import tomllib

    root = Path(__file__).resolve().parent.parent
    assert re.search(r"^torch==2\.13\.0$", (root / "constraints.txt").read_text(), re.M)
    make = (root / "Makefile").read_text()
    installs = [line for line in make.splitlines() if re.search(r"\bpip install\b|\$\(PIP\)", line) and "-e" in line]
    assert installs and all("$(PIP)" in line for line in installs), installs
    assert "PIP    := $(BIN)/pip install -c constraints.txt" in make
    extras = tomllib.loads((root / "pyproject.toml").read_text())["project"]["optional-dependencies"]
    torch = [r for reqs in extras.values() for r in reqs if r.startswith("torch") and not r.startswith("torchrl")]
    assert torch and all(r == "torch>=2.3" for r in torch), torch
