"""Run many episodes of several methods in parallel, appending results as they finish.

Episode ``k`` of a run with base seed ``S`` uses seed ``S + k`` for every method (paired
comparison).  Each finished episode is appended as one JSON line to
``DIR/episodes.jsonl`` and flushed at once; a rerun with the same arguments reads that
file, skips what is done, and never writes an episode twice.  A job's result depends
only on (scenario configuration, method, seed), never on the number of workers.
"""

from __future__ import annotations

import json
import math
import multiprocessing as mp
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from tqdm import tqdm

from grdf.baselines.registry import make_controller, method_names
from grdf.errors import ConfigError
from grdf.eval.metrics import episode_metrics
from grdf.sim.config import SimConfig
from grdf.sim.episode import run_episode, summarise
from grdf.sim.simulator import Simulator


@dataclass(frozen=True)
class EvalJob:
    """One episode to run."""

    method: str
    seed: int


def run_job(cfg: SimConfig, job: EvalJob) -> dict[str, Any]:
    """Run one episode and return its JSON record (seed, method, all metrics)."""
    sim = Simulator(cfg)
    ctrl = make_controller(job.method, cfg)
    log = run_episode(sim, ctrl, job.seed)
    rec: dict[str, Any] = {"method": job.method, "seed": job.seed}
    rec.update(episode_metrics(log, cfg.road.lane_width))
    s = summarise(log)
    rec["duration"] = s["duration"]
    rec["hdv_lane_changes_into_platoon_lane"] = s["hdv_lane_changes_into_platoon_lane"]
    rec["digest"] = log.digest()[:16]
    # JSON has no NaN: undefined metrics (e.g. formation time without a split) are null.
    return {k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in rec.items()}


def _worker(args: tuple[SimConfig, EvalJob]) -> dict[str, Any]:
    return run_job(*args)


def read_done(path: Path) -> list[dict[str, Any]]:
    """Records already in ``episodes.jsonl`` (a torn last line is ignored)."""
    if not path.exists():
        return []
    out = []
    for line in path.read_text().splitlines():
        try:
            out.append(json.loads(line))
        except json.JSONDecodeError:
            continue
    return out


def check_methods(methods: list[str]) -> None:
    """Raise ConfigError unless every method name is known."""
    known = method_names()
    for m in methods:
        if m not in known:
            raise ConfigError("method", m, f"one of {', '.join(known)}")


def evaluate(
    cfg: SimConfig,
    methods: list[str],
    episodes: int,
    seed: int,
    workers: int,
    out: Path,
    progress: bool = True,
) -> list[dict[str, Any]]:
    """Run (or resume) the evaluation and return every record, sorted by method and seed."""
    check_methods(methods)
    if episodes < 1:
        raise ConfigError("episodes", episodes, "an integer >= 1")
    if not 1 <= workers <= 64:
        raise ConfigError("workers", workers, "an integer in [1, 64]")
    out.mkdir(parents=True, exist_ok=True)
    cfg_path = out / "config.json"
    cfg_json = cfg.to_json()
    if cfg_path.exists() and json.loads(cfg_path.read_text()).get("sim") != json.loads(cfg_json):
        raise ConfigError("out", str(out), "a directory holding results of this same scenario "
                          "configuration (or a new one)")
    cfg_path.write_text(json.dumps({"sim": json.loads(cfg_json), "methods": methods,
                                    "episodes": episodes, "seed": seed}, indent=2))
    ep_path = out / "episodes.jsonl"
    done = read_done(ep_path)
    # Rewrite the file without a torn tail so appends start on a fresh line.
    if ep_path.exists():
        ep_path.write_text("".join(json.dumps(r) + "\n" for r in done))
    have = {(r["method"], int(r["seed"])) for r in done}
    jobs = [EvalJob(m, seed + k) for m in methods for k in range(episodes)
            if (m, seed + k) not in have]
    records = [r for r in done if r["method"] in methods and seed <= int(r["seed"]) < seed + episodes]
    bar = tqdm(total=len(jobs), desc=f"{cfg.scenario}", unit="ep", disable=not progress,
               dynamic_ncols=True)
    with ep_path.open("a") as fh:
        def write(rec: dict[str, Any]) -> None:
            fh.write(json.dumps(rec) + "\n")
            fh.flush()
            os.fsync(fh.fileno())
            records.append(rec)
            bar.update(1)

        if workers == 1 or len(jobs) <= 1:
            for job in jobs:
                write(run_job(cfg, job))
        else:
            ctx = mp.get_context("spawn")
            with ctx.Pool(workers) as pool:
                for rec in pool.imap_unordered(_worker, [(cfg, j) for j in jobs], chunksize=1):
                    write(rec)
    bar.close()
    records.sort(key=lambda r: (methods.index(r["method"]), int(r["seed"])))
    return records
