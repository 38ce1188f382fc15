"""The evaluate stage over many jobs: in this process, a local process pool or Ray tasks, with
resumable shards. Results come back in job order and depend on the jobs only."""

from __future__ import annotations

import json
import multiprocessing
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path

from bearing_env.io import private_dir, write_json

from .evaluate import JobResult, evaluate
from .jobs import Job, job_key

EXECUTORS = ("local", "ray")


def shards_beside(out) -> Path:
    """The shard folder of a run writing to ``out``: one file per finished job, so an interrupted run
    resumes; removed when the run completes."""
    out = Path(out)
    return out.parent / f".{out.name}.shards"


def _exit_with_parent(parent: int, every: float = 1.0) -> None:
    """A daemon thread that ends this worker when the process that spawned it is gone (a SIGKILLed
    leaderboard would otherwise leave its pool, and so the resource tracker, running)."""
    import threading
    import time

    def watch():
        while os.getppid() == parent:
            time.sleep(every)
        os._exit(1)

    threading.Thread(target=watch, daemon=True, name="exit-with-parent").start()


def init_worker(modules=(), parent: int | None = None):
    """One thread per worker process (the pool already spreads jobs over the cores); exit with the
    parent; import the user's plugin modules so their baselines resolve by name."""
    import importlib

    import numba

    if parent is not None:
        _exit_with_parent(parent)
    numba.set_num_threads(1)
    for m in modules:
        importlib.import_module(m)


def timed_evaluate(job: Job) -> tuple[dict, float]:
    """(evaluate(job), its wall time in seconds in the process that ran it)."""
    t0 = time.perf_counter()
    res = evaluate(job)
    return res, time.perf_counter() - t0


def _ray_job(job: Job, imports=()) -> tuple[dict, float]:
    """timed_evaluate inside a Ray worker (one numba thread, the user's plugin modules imported)."""
    init_worker(imports)
    return timed_evaluate(job)


def run_jobs(
    jobs: list[Job],
    workers: int | None = None,
    progress: bool = True,
    imports=(),
    desc: str = "jobs",
    executor: str = "local",
    address: str | None = None,
    shards=None,
    seconds: dict | None = None,
) -> list[JobResult]:
    """:func:`benchmark.evaluate.evaluate` for every job, results in job order.

    ``executor="local"``: ``workers`` spawned processes (1: in this one). ``executor="ray"``: Ray
    tasks, on a local Ray with ``workers`` CPUs or on the cluster at ``address`` (``ray.init``'s).
    With ``shards`` (a folder), each finished job is written there as one JSON file named by
    :func:`benchmark.jobs.job_key`, and jobs whose shard exists are not run again: an interrupted
    sweep resumes where it stopped, on either executor, with the same numbers. ``seconds`` (a dict), if
    given, gains each entry's job seconds run here (summed over workers; jobs read from shards add none)."""
    if executor not in EXECUTORS:
        raise ValueError(f"unknown executor {executor!r}; use one of {EXECUTORS}")
    results: list[dict | None] = [None] * len(jobs)
    keys = [job_key(j) for j in jobs] if shards is not None else None
    if shards is not None:
        shards = private_dir(shards)  # 0700: not for the sandboxed followers' uids
        for i, k in enumerate(keys):
            f = shards / f"{k}.json"
            if f.exists():
                results[i] = json.loads(f.read_text())
    # longest first (results stay in job order): a long job started last would leave the other workers idle
    todo = sorted(((i, j) for i, j in enumerate(jobs) if results[i] is None), key=lambda ij: -ij[1].cost)
    workers = workers or min(max(len(todo), 1), os.cpu_count() or 1)
    meter = Progress(desc, [j.cost for _, j in todo], len(jobs) - len(todo), len(jobs), bar=progress)

    def finished(i: int, timed: tuple[dict, float]) -> None:
        results[i], s = timed
        if seconds is not None:
            seconds[jobs[i].entry.name] = seconds.get(jobs[i].entry.name, 0.0) + s
        if shards is not None:
            write_json(shards / f"{keys[i]}.json", results[i])
        meter.done(jobs[i])

    if executor == "ray":
        _run_on_ray(todo, workers, address, imports, finished)
    elif workers <= 1:
        for i, j in todo:
            finished(i, timed_evaluate(j))
    else:
        # spawn, not fork: the parent may already run numba's OpenMP threads, which do not survive a fork
        with ProcessPoolExecutor(
            max_workers=workers,
            mp_context=multiprocessing.get_context("spawn"),
            initializer=init_worker,
            initargs=(tuple(imports), os.getpid()),
        ) as pool:
            futures = {pool.submit(timed_evaluate, j): (i, j) for i, j in todo}
            for f in as_completed(futures):  # written as they finish: an interrupted run keeps them all
                i, j = futures[f]
                try:
                    finished(i, f.result())
                except BrokenProcessPool:
                    raise RuntimeError(
                        f"a worker process died while evaluating {j.entry.name} on {j.scenario.name} "
                        "(or a job running beside it); finished jobs are kept in the shards"
                    ) from None
    meter.close()
    return results


PROGRESS_EVERY = 60.0  # s: without a bar, a line this often (and at the end)


class Progress:
    """How far a run of jobs is: a bar weighted by the jobs' work (``Job.cost``: the longest run first,
    so a count of jobs would promise too early an end), with the jobs done and the last one finished;
    without a bar (``--no-progress``), the same as a line on stderr every PROGRESS_EVERY seconds."""

    def __init__(self, desc: str, costs: list[int], done: int, total: int, bar: bool):
        self.desc, self.work, self.count, self.total = desc, float(sum(costs)) or 1.0, done, total
        self.t0 = self.last = time.perf_counter()
        self.spent, self.bar = 0.0, None
        if bar:
            from tqdm.auto import tqdm

            self.bar = tqdm(
                total=self.work,
                desc=desc,
                unit="work",
                bar_format="{desc}: {percentage:3.0f}%|{bar}| {postfix} [{elapsed}<{remaining}]",
            )
            self.bar.set_postfix_str(f"{done}/{total} jobs")

    def done(self, job) -> None:
        self.count += 1
        what = f"{self.count}/{self.total} jobs, last: {job.entry.name} on {job.label}"
        if self.bar is not None:
            self.bar.set_postfix_str(what, refresh=False)
            self.bar.update(job.cost)
            return
        self.spent += job.cost
        now = time.perf_counter()
        if now - self.last >= PROGRESS_EVERY or self.count == self.total:
            self.last = now
            eta = (now - self.t0) * (self.work - self.spent) / max(self.spent, 1.0)
            print(
                f"{self.desc}: {self.spent / self.work:.0%} of the work, {what}; {now - self.t0:.0f} s, "
                f"about {eta:.0f} s left",
                file=sys.stderr,
                flush=True,
            )

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _run_on_ray(todo, workers: int, address: str | None, imports, finished) -> None:
    from bearing_env.integrations.ray import ray_session

    with ray_session(address, workers) as ray:
        task = ray.remote(num_cpus=1)(_ray_job)
        pending = {task.remote(j, tuple(imports)): i for i, j in todo}
        while pending:
            done, _ = ray.wait(list(pending), num_returns=1)
            for ref in done:
                finished(pending.pop(ref), ray.get(ref))


__all__ = ["EXECUTORS", "init_worker", "run_jobs", "shards_beside", "timed_evaluate"]
