"""Run many episodes of several methods in parallel, appending results as they finish.

Episode ``k`` of a run with base seed ``S`` uses seed ``S + k`` for every method (paired
comparison).  Each finished episode is appended as one JSON line to
``DIR/episodes.jsonl`` and flushed at once; a rerun with the same arguments reads that
file, skips what is done, and never writes an episode twice.  A job's result depends
only on (scenario configuration, method, seed), never on the number of workers.

Ctrl-C stops the run after the episodes written so far: the pool's workers ignore SIGINT
(the main process ends them), and :class:`grdf.errors.Interrupted` says how many episodes
are saved and how to resume.
"""

from __future__ import annotations

import contextlib
import json
import math
import multiprocessing as mp
import os
import signal
import threading
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from tqdm import tqdm

from grdf.baselines.registry import (
    is_method,
    make_controller,
    method_names,
    method_refusal,
    policy_method,
)
from grdf.errors import ConfigError, Interrupted, is_interrupt
from grdf.eval.decisions import controller_decisions
from grdf.eval.metrics import METRICS, episode_metrics
from grdf.eval.ray_backend import check_ray, run_ray
from grdf.eval.state import EPISODES, check_config, read_records, record_line, write_config
from grdf.run_files import hold_run_dir
from grdf.sim.batch import SimulatorBatch
from grdf.sim.config import SimConfig
from grdf.sim.episode import EpisodeLog, run_batch, run_episode, summarise
from grdf.sim.simulator import Simulator

MAX_EPISODES = 10_000  # [-] per method and run: 10 000 x 40 s episodes is ~1 day on 2 cores
MAX_WORKERS = 64  # [-] worker processes (or local Ray CPUs)
BACKENDS = ("local", "ray")
RECORD_FIELDS = (*METRICS, "duration", "digest")  # every episode record has these
# Episodes of one method stepped together in one SimulatorBatch, their controllers planned
# and tracked together (act_together): the fixed cost of a simulation step and of a planner
# call is shared.  16 took 9 % less CPU than 8 (GRDF, cut-in, 16 episodes, the two sizes
# alternating in one process, 2026-12-23); more would make the unit of work, and what a
# Ctrl-C loses, coarser (100 episodes: 7 batches per method and case for 2 workers).
BATCH = 16  # [-]


@dataclass(frozen=True)
class EvalJob:
    """One episode to run."""

    method: str
    seed: int


def episode_record(job: EvalJob, log: EpisodeLog, lane_width: float,
                   controller: object = None) -> dict[str, Any]:
    """The JSON record of one finished episode (seed, method, all metrics, digest, and what
    the method decided when it logs its decisions: grdf.eval.decisions)."""
    rec: dict[str, Any] = {"method": job.method, "seed": job.seed}
    rec.update(episode_metrics(log, lane_width))
    rec.update(controller_decisions(controller))
    s = summarise(log)
    rec["duration"] = s["duration"]
    rec["hdv_lane_changes_into_platoon_lane"] = s["hdv_lane_changes_into_platoon_lane"]
    rec["digest"] = log.digest()[:16]
    # JSON has no NaN: undefined metrics (e.g. formation time without a split) are null.
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
            for k, v in rec.items()}


def run_job(cfg: SimConfig, job: EvalJob) -> dict[str, Any]:
    """Run one episode alone and return its record."""
    controller = make_controller(job.method, cfg)
    log = run_episode(Simulator(cfg), controller, job.seed)
    return episode_record(job, log, cfg.road.lane_width, controller)


def run_chunk(cfg: SimConfig, jobs: Sequence[EvalJob]) -> list[dict[str, Any]]:
    """Run episodes of one method side by side in one SimulatorBatch (each bit for bit its
    lone run, so the records equal :func:`run_job`'s) and return their records."""
    if len({j.method for j in jobs}) != 1:
        raise ConfigError("jobs", [j.method for j in jobs], "episodes of one method")
    from grdf.control.together import act_together  # (the command line's help needs no planner)

    controllers = [make_controller(j.method, cfg) for j in jobs]
    logs = run_batch(SimulatorBatch(cfg, len(jobs)), controllers, [j.seed for j in jobs],
                     act_all=act_together)
    return [episode_record(j, log, cfg.road.lane_width, c)
            for j, log, c in zip(jobs, logs, controllers)]


def chunks(jobs: Sequence[EvalJob], size: int = BATCH) -> list[tuple[EvalJob, ...]]:
    """``jobs`` in runs of at most ``size`` consecutive jobs of one method."""
    out: list[tuple[EvalJob, ...]] = []
    for job in jobs:
        if out and len(out[-1]) < size and out[-1][0].method == job.method:
            out[-1] = (*out[-1], job)
        else:
            out.append((job,))
    return out


def check_methods(methods: list[str]) -> None:
    """Raise ConfigError unless every method name is known and none repeats."""
    known = method_names()
    if not methods:
        raise ConfigError("method", "", f"one or more of {', '.join(known)}")
    for m in methods:
        if not is_method(m):
            raise ConfigError("method", m, method_refusal(m))
    if len(set(methods)) != len(methods):
        raise ConfigError("method", ",".join(methods), "each method once")


def _in_main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


@contextlib.contextmanager
def _interrupt_once() -> Iterator[None]:
    """Within: the first SIGINT raises KeyboardInterrupt, later ones are ignored (so the
    clean-up after the first is not torn by a second)."""
    if not _in_main_thread():
        yield
        return

    def handler(signum: int, frame: object) -> None:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGINT, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def _ignore_sigint() -> None:
    """Pool initializer: a worker leaves Ctrl-C to the main process."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def spawn_pool(workers: int) -> Any:
    """A spawn pool whose workers start with SIGINT ignored: the disposition is inherited
    across exec, and Python then installs no KeyboardInterrupt handler in them."""
    ctx = mp.get_context("spawn")
    if not _in_main_thread():
        return ctx.Pool(workers, initializer=_ignore_sigint)
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        return ctx.Pool(workers, initializer=_ignore_sigint)
    finally:
        signal.signal(signal.SIGINT, previous)


def _worker(args: tuple[SimConfig, tuple[EvalJob, ...]]) -> list[dict[str, Any]]:
    return run_chunk(*args)


def run_local(cfg: SimConfig, jobs: list[EvalJob], workers: int,
              on_record: Callable[[dict[str, Any]], None]) -> None:
    """Run ``jobs`` in batches of one method (:func:`chunks`), in this process (one worker)
    or a spawn pool, handing each record to ``on_record`` as its batch finishes."""
    work = chunks(jobs)
    if workers == 1 or len(work) <= 1:
        for chunk in work:
            for rec in run_chunk(cfg, chunk):
                on_record(rec)
        return
    with spawn_pool(min(workers, len(work))) as pool:
        for recs in pool.imap_unordered(_worker, [(cfg, c) for c in work], chunksize=1):
            for rec in recs:
                on_record(rec)


def run_jobs(cfg: SimConfig, jobs: list[EvalJob], workers: int,
             on_record: Callable[[dict[str, Any]], None], backend: str = "local",
             address: str | None = None) -> None:
    """Run ``jobs`` on ``backend`` (``local``: this process or a spawn pool; ``ray``: Ray
    tasks), handing each record to ``on_record`` as it finishes."""
    if backend == "ray":
        run_ray(cfg, chunks(jobs), workers, on_record, address, run_chunk)
    else:
        run_local(cfg, jobs, workers, on_record)


def _append_records(cfg: SimConfig, jobs: list[EvalJob], workers: int, out: Path,
                    progress: bool, on_record: Callable[[dict[str, Any]], None],
                    backend: str, address: str | None) -> None:
    """Run ``jobs``, appending each record to ``out/episodes.jsonl`` (flushed and synced)
    as it finishes; the file is closed, whole lines only, when this returns or raises."""
    with (out / EPISODES).open("a") as fh, \
            tqdm(total=len(jobs), desc=f"{cfg.scenario}", unit="ep", disable=not progress,
                 dynamic_ncols=True) as bar:
        def write(rec: dict[str, Any]) -> None:
            fh.write(record_line(rec))
            fh.flush()
            os.fsync(fh.fileno())
            on_record(rec)
            bar.update(1)

        run_jobs(cfg, jobs, workers, write, backend, address)


def check_state(cfg: SimConfig, out: Path) -> list[dict[str, Any]]:
    """The records already in ``out`` if it holds a run of ``cfg`` (or none), else
    InputError; creates ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    check_config(out, json.loads(cfg.to_json()))
    return read_records(out, RECORD_FIELDS)


def evaluate(
    cfg: SimConfig,
    methods: list[str],
    episodes: int,
    seed: int,
    workers: int,
    out: str | Path,
    progress: bool = True,
    backend: str = "local",
    address: str | None = None,
) -> list[dict[str, Any]]:
    """Run (or resume) the evaluation into the directory ``out`` and return every record,
    sorted by method and seed.

    Everything is checked before the first episode runs: the arguments, and the state in
    ``out`` (see :mod:`grdf.eval.state`).
    """
    check_methods(methods)
    for m in methods:  # a method@policy's files are read and checked before any episode
        if policy_method(m) is not None:
            make_controller(m, cfg)
    if not 1 <= episodes <= MAX_EPISODES:
        raise ConfigError("episodes", episodes, f"an integer in [1, {MAX_EPISODES}]")
    if not 1 <= workers <= MAX_WORKERS:
        raise ConfigError("workers", workers, f"an integer in [1, {MAX_WORKERS}]")
    if seed < 0:
        raise ConfigError("seed", seed, "a non-negative integer")
    if backend not in BACKENDS:
        raise ConfigError("backend", backend, f"one of {', '.join(BACKENDS)}")
    if backend == "ray":
        check_ray(address)
    with hold_run_dir(Path(out)):
        return _evaluate_held(cfg, methods, episodes, seed, workers, Path(out), progress,
                              backend, address)


def _evaluate_held(cfg: SimConfig, methods: list[str], episodes: int, seed: int, workers: int,
                   out: Path, progress: bool, backend: str,
                   address: str | None) -> list[dict[str, Any]]:
    """:func:`evaluate` once its arguments are checked and ``out``'s lock is held."""
    done = check_state(cfg, out)
    sim = json.loads(cfg.to_json())
    write_config(out, sim, {"methods": methods, "episodes": episodes, "seed": seed})
    have = {(r["method"], int(r["seed"])) for r in done}
    jobs = [EvalJob(m, seed + k) for m in methods for k in range(episodes)
            if (m, seed + k) not in have]
    records = [r for r in done if r["method"] in methods and seed <= r["seed"] < seed + episodes]
    with _interrupt_once():
        try:
            _append_records(cfg, jobs, workers, out, progress, records.append, backend, address)
        except (KeyboardInterrupt, SystemError) as exc:  # (SystemError: Ctrl-C in a numba loop)
            if not is_interrupt(exc):
                raise
            saved = len(read_records(out, RECORD_FIELDS))
            raise Interrupted(f"interrupted: {saved} episodes saved in {out}; run the same "
                              "command to resume") from None
    records.sort(key=lambda r: (methods.index(r["method"]), int(r["seed"])))
    return records
