"""Traffic figures of a recorded episode, pooled over episodes (the calibration's numbers).

Collisions count over the whole episode; speeds, desired speeds and wrecks count until
the platoon's first collision (a crashed CAV stays on the road and would block its lane
for the rest of the run: that is no longer the scenario).  Speeds are pooled as sums
and counts of vehicle-steps, so that episodes combine exactly.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

import numpy as np

from grdf.sim.batch import SimulatorBatch
from grdf.sim.config import SimConfig
from grdf.sim.crashes import explain_crashes
from grdf.sim.episode import EpisodeLog, run_batch
from grdf.sim.reference import ReferenceController
from grdf.sim.state import HDV

NEAR = 100.0  # [m] "near the platoon": |x - x_leader| below this
Record = dict[str, Any]


def traffic_record(log: EpisodeLog, cfg: SimConfig) -> Record:
    """The traffic figures of one episode (module docstring): per lane (0 = left) the
    HDV speeds within NEAR of the platoon's leader and over the whole window, both
    outside the merge zone; the rightmost lane inside it; speeds and desired speeds of
    all HDVs near the platoon; crashed HDVs near it per step; the HDV-HDV collisions by
    manoeuvre; whether the platoon collided; the cut-ins."""
    a, rc = log.arrays, cfg.road
    lead = log.platoon[0]
    crashes = explain_crashes(log, cfg)
    hit = [c.time for c in crashes if c.parties != "HDV-HDV"]
    until = log.time <= (hit[0] if hit else np.inf)
    hdv = a["active"] & (a["kind"] == HDV) & ~a["crashed"] & until[:, None]
    near = np.abs(a["x"] - a["x"][:, lead][:, None]) < NEAR
    zone = ((a["x"] >= rc.merge_start) & (a["x"] <= rc.merge_end) if rc.ramp
            else np.zeros_like(near))
    rec: Record = {"seed": log.seed}
    for lane in range(rc.lanes_count):
        on = hdv & (a["lane"] == lane) & ~zone
        rec[f"near_{lane}"] = _sum_count(a["speed"], on & near)
        rec[f"window_{lane}"] = _sum_count(a["speed"], on)
    rec["zone_right"] = _sum_count(a["speed"], hdv & zone & (a["lane"] == rc.lanes_count - 1))
    rec["near_all"] = _sum_count(a["speed"], hdv & near)
    rec["desired_near"] = _sum_count(a["target_speed"], hdv & near)
    wrecks = a["active"] & a["crashed"] & (a["kind"] == HDV) & near
    rec["wrecks_near"] = float(wrecks[until].sum(axis=1).mean())
    rec["hdv_crashes"] = [c.manoeuvre for c in crashes if c.parties == "HDV-HDV"]
    rec["platoon_collision"] = any(c.parties != "HDV-HDV" for c in crashes)
    rec["cut_ins"] = sum(e.kind == "cut_in" for e in log.events)
    return rec


def _sum_count(values: np.ndarray, mask: np.ndarray) -> tuple[float, int]:
    return float(values[mask].sum()), int(mask.sum())


def pooled(records: Sequence[Record], key: str) -> float:
    """Vehicle-step weighted mean of a (sum, count) figure over episodes."""
    s = sum(r[key][0] for r in records)
    n = sum(r[key][1] for r in records)
    return s / n if n else float("nan")


def traffic_config(cfg: SimConfig) -> SimConfig:
    """``cfg`` run to its full duration whatever happens to the platoon."""
    return dataclasses.replace(cfg, stop_on_platoon_collision=False)


def measure_traffic(cfg: SimConfig, seeds: Sequence[int], batch: int = 10) -> list[Record]:
    """Traffic records of the built-in reference controller on ``seeds``, every episode
    run to its full duration, ``batch`` episodes per :class:`SimulatorBatch`."""
    cfg = traffic_config(cfg)
    out: list[Record] = []
    for i in range(0, len(seeds), batch):
        chunk = list(seeds[i:i + batch])
        logs = run_batch(SimulatorBatch(cfg, len(chunk)), [ReferenceController() for _ in chunk],
                         chunk)
        out += [traffic_record(log, cfg) for log in logs]
    return out
