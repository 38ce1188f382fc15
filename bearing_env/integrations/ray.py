"""Ray, for the executors of ``bearing leaderboard`` and ``bearing train --seeds`` (the ray extra)."""

from __future__ import annotations

from contextlib import contextmanager


@contextmanager
def ray_session(address: str | None = None, num_cpus: int | None = None):
    """Yield the ``ray`` module with Ray running: the caller's session if one is up, else a new one
    (a local Ray with ``num_cpus``, or the cluster at ``address``) that is shut down afterwards."""
    try:
        import ray
    except ImportError as e:
        raise ValueError("--executor ray needs the ray extra: pip install -e '.[ray]'") from e
    started = not ray.is_initialized()
    if started:
        ray.init(address=address, num_cpus=None if address else num_cpus, include_dashboard=False, log_to_driver=False)
    try:
        yield ray
    finally:
        if started:
            ray.shutdown()


__all__ = ["ray_session"]
