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
import socket
from collections.abc import Callable
from typing import Any

from grdf.errors import InputError
from grdf.sim.config import SimConfig

NEEDS_RAY = "--backend ray needs Ray, which is not installed: pip install -e '.[cluster]'"
CONNECT_TIMEOUT = 5.0  # [s] for the reachability check of a cluster address
LEFT_TO_RAY = ("auto", "local")  # addresses Ray resolves itself
PORTS = {"": 6379, "ray://": 10001}  # Ray's default ports: the head's GCS, the Ray Client


def check_ray(address: str | None = None) -> None:
    """Raise InputError unless Ray can be imported and ``address`` (if any) answers."""
    if importlib.util.find_spec("ray") is None:
        raise InputError("backend", NEEDS_RAY)
    check_address(address)


def cluster_address(address: str | None) -> str | None:
    """The address Ray will join: ``address``, else ``$RAY_ADDRESS``, else None (a new local
    Ray)."""
    return address or os.environ.get("RAY_ADDRESS") or None


def host_and_port(address: str, where: str = "--address") -> tuple[str, int]:
    """(host, port) of ``host[:port]`` or ``ray://host[:port]``, Ray's default port when
    none is given; InputError naming ``where`` the address came from for anything else."""
    scheme = "ray://" if address.startswith("ray://") else ""
    rest = address[len(scheme):]
    host, sep, port = rest.rpartition(":")
    if not sep:
        host, port = rest, str(PORTS[scheme])
    host = host.strip("[]")  # [::1]:6379
    if not host or not port.isdigit() or not 0 < int(port) < 65536 or "/" in host:
        raise InputError("address", f"{where} {address!r} is not a Ray cluster address: "
                         "host:port, ray://host:port, auto or local")
    return host, int(port)


def check_address(address: str | None) -> None:
    """Raise InputError unless the cluster address accepts a TCP connection within
    CONNECT_TIMEOUT (Ray itself would wait minutes on an address where nothing listens)."""
    where = "--address" if address else "RAY_ADDRESS"
    address = cluster_address(address)
    if address is None or address in LEFT_TO_RAY:
        return
    host, port = host_and_port(address, where)
    try:
        socket.create_connection((host, port), timeout=CONNECT_TIMEOUT).close()
    except OSError as exc:
        raise InputError("address", f"{where} {address}: no Ray cluster answers there "
                         f"({exc.strerror or exc}); start one with 'ray start --head', or "
                         "leave out --address (and RAY_ADDRESS) for a local Ray") from None


def run_ray(cfg: SimConfig, chunks: list[Any], workers: int,
            on_record: Callable[[dict[str, Any]], None], address: str | None,
            run_chunk: Callable[[SimConfig, Any], list[dict[str, Any]]]) -> None:
    """Run each chunk of jobs as one Ray task, handing each record to ``on_record`` as its
    task finishes."""
    check_ray(address)
    import ray

    started = not ray.is_initialized()
    if started:
        address = cluster_address(address)
        options: dict[str, Any] = {"address": address} if address else {"num_cpus": workers}
        try:
            ray.init(include_dashboard=False, logging_level=logging.ERROR,
                     configure_logging=True, log_to_driver=False, **options)
        except (ConnectionError, RuntimeError, ValueError) as exc:
            raise InputError("address", f"--address: Ray could not start or join a cluster at "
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
