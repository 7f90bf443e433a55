"""Episodes as Ray tasks: ``grdf evaluate/reproduce/sweep --backend ray``.

``ray.init(address=...)`` joins the cluster given by ``--address`` or ``RAY_ADDRESS``; with
neither, a local Ray with ``workers`` CPUs is started (and shut down at the end).  Each task
is :func:`grdf.eval.runner.run_chunk` on the local backend's chunks, so a record depends
only on (configuration, method, seed) exactly as there.  grdf must be installed on every node.  Ray is the
optional extra ``.[cluster]``.
"""

from __future__ import annotations

import importlib.util
import logging
import os
from collections.abc import Callable
from typing import Any

from grdf.errors import InputError
from grdf.sim.config import SimConfig

NEEDS_RAY = "--backend ray needs Ray, which is not installed: pip install -e '.[cluster]'"


def check_ray() -> None:
    """Raise InputError unless Ray can be imported."""
    if importlib.util.find_spec("ray") is None:
        raise InputError("backend", NEEDS_RAY)


def run_ray(cfg: SimConfig, chunks: list[Any], workers: int,
            on_record: Callable[[dict[str, Any]], None], address: str | None,
            run_chunk: Callable[[SimConfig, Any], list[dict[str, Any]]]) -> None:
    """Run each chunk of jobs as one Ray task, handing each record to ``on_record`` as its
    task finishes."""
    check_ray()
    import ray

    started = not ray.is_initialized()
    if started:
        address = address or os.environ.get("RAY_ADDRESS") or None
        options: dict[str, Any] = {"address": address} if address else {"num_cpus": workers}
        try:
            ray.init(include_dashboard=False, logging_level=logging.ERROR,
                     configure_logging=True, log_to_driver=False, **options)
        except (ConnectionError, RuntimeError, ValueError) as exc:
            raise InputError("address", f"Ray could not start or join a cluster at "
                             f"{address or 'a new local instance'}: {exc}") from None
    task = ray.remote(num_cpus=1)(run_chunk)
    cfg_ref = ray.put(cfg)
    pending = [task.remote(cfg_ref, chunk) for chunk in chunks]
    try:
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            for ref in done:
                for rec in ray.get(ref):
                    on_record(rec)
    finally:
        for ref in pending:
            ray.cancel(ref, force=True)
        if started:
            ray.shutdown()
