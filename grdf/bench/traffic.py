"""How credible the background traffic is, and what it does to the platoon.

For every scenario (``cut-in``, ``hard-brake``, ``free``) over seeds 0..N-1:

- **traffic** (the built-in ``reference`` controller, every episode run to its full
  duration, batched): HDV-HDV collisions per episode with their breakdown by manoeuvre
  (:mod:`grdf.sim.crashes`); until the platoon's first collision, HDV mean speed per lane
  within 100 m of the platoon's leader and over the whole traffic window (outside the
  merge zone), the rightmost lane's mean speed inside the merge zone, the HDVs' mean
  desired speed near the platoon and crashed cars within 100 m at any moment; the
  cut-in pressure (share of episodes with a cut-in into the platoon);
- **methods** (``keep-lane``, ``siplc``, ``suplc`` as ``grdf evaluate`` runs them, ending
  at the platoon's first collision): collision rate (Wilson 95 % interval), mean
  platoon speed, the platoon collisions by kind, and, for each collision, whether the
  lane on the platoon's far side had room for the member that crashed 2 s before
  (the baselines' one-car gap rule): a collision that moving would have avoided.

    grdf bench traffic [--seeds 100] [--workers 2] [--scenarios cut-in free]
                       [--methods keep-lane siplc suplc] [--batch 10] [--out DIR]

With ``--out`` every episode's record is appended to ``DIR/<scenario>/episodes.jsonl`` as
it ends (beside the scenario's ``config.json``, :mod:`grdf.eval.state`), and the tables go
to ``DIR/TRAFFIC.md`` as well; rerunning the command there runs only the episodes missing
(a larger ``--seeds`` adds episodes; another configuration is refused).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
from collections import Counter
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from grdf.baselines.registry import make_controller
from grdf.baselines.trigger import GapParams, gap_is_safe
from grdf.bench import standalone
from grdf.cliargs import Distinct, add_duration_option, integer, out_dir, prepare_out_dir
from grdf.eval.runner import spawn_pool
from grdf.eval.state import EPISODES, check_config, read_records, record_line, write_config
from grdf.eval.stats import t_interval, wilson_interval
from grdf.run_files import hold_run_dir, write_text_replacing
from grdf.sim.config import SCENARIOS, SimConfig
from grdf.sim.crashes import Crash, explain_crashes, frame_vehicles
from grdf.sim.episode import EpisodeLog, run_episode
from grdf.sim.interface import ControlInput
from grdf.sim.measure import measure_traffic, pooled
from grdf.sim.scenarios import scenario_for
from grdf.sim.simulator import Simulator

ROOM_BEFORE = 2.0  # [s] how long before a collision the escape lane is checked
METHODS = ("keep-lane", "siplc", "suplc")
Record = dict[str, Any]


# ------------------------------------------------------------------ per episode
def collision_kind(c: Crash) -> str:
    """The platoon collision kinds of the README table."""
    if c.rear.kind == c.front.kind == "CAV":
        return "CAV-CAV"
    if c.manoeuvre == "into wreck":
        return "into a wreck"
    if c.manoeuvre in ("two changers into one lane", "both changing"):
        return "both changing lane"
    if c.manoeuvre == "side impact, changer turning":
        turning = c.rear if c.striker == c.rear.vid else c.front
        return f"side impact, {turning.kind} turning"
    cut = " cutting in" if c.manoeuvre == "new follower into changer" else ""
    cut = " changing lane" if c.manoeuvre == "changer into new leader" else cut
    if c.manoeuvre == "changer into new leader":
        return f"{c.rear.kind}{cut} rear-ends {c.front.kind}"
    return f"{c.rear.kind} rear-ends {c.front.kind}{cut}"


def had_room(log: EpisodeLog, cfg: SimConfig, c: Crash) -> bool:
    """Whether, ROOM_BEFORE s before collision ``c``, the lane beside the crashing
    member away from the other party had room for it (the baselines' one-car gap)."""
    a = log.arrays
    k = max(int(round((c.time - ROOM_BEFORE) * cfg.frequency)), 0)
    cav = c.rear if c.rear.kind == "CAV" else c.front
    other = c.front if cav is c.rear else c.rear
    slots = np.flatnonzero((a["vid"][k] == cav.vid) & a["active"][k])
    if slots.size == 0:
        return False
    s = int(slots[0])
    lane = int(a["lane"][k, s])
    away = lane - 1 if other.lane >= lane else lane + 1
    if not 0 <= away < cfg.road.lanes_count:
        away = lane + 1 if away < 0 else lane - 1
    inp = _control_input(frame_vehicles(a, k, cfg), log.platoon, cfg)
    x, v = float(inp.x[s]), float(inp.speed[s])
    return gap_is_safe(inp, away, x, x, v, GapParams())


def _control_input(fr: Any, platoon: np.ndarray, cfg: SimConfig) -> ControlInput:
    return ControlInput(
        time=0.0, step=0, dt=cfg.dt, x=fr.x, y=fr.y, heading=fr.heading, speed=fr.speed,
        accel=fr.accel, steering=fr.steering, length=fr.length, width=fr.width, lane=fr.lane,
        target_lane=fr.target_lane, active=fr.active, crashed=fr.crashed, platoon=platoon,
        lanes_count=cfg.road.lanes_count, lane_width=cfg.road.lane_width,
        rear_overhang=cfg.platoon.rear_overhang, wheelbase=cfg.platoon.wheelbase, vid=fr.vid)


def method_record(log: EpisodeLog, cfg: SimConfig) -> Record:
    """Platoon outcome of one evaluated episode."""
    crashes = [c for c in explain_crashes(log, cfg) if c.parties != "HDV-HDV"]
    first = crashes[:1]
    return {
        "seed": log.seed, "collision": bool(crashes),
        "speed": float(log.arrays["speed"][:, log.platoon].mean()),
        "kinds": [collision_kind(c) for c in first],
        "room": [had_room(log, cfg, c) for c in first],
        "cut_ins": sum(e.kind == "cut_in" for e in log.events),
    }


# -------------------------------------------------------------------- running
TRAFFIC = "traffic"  # the "method" of a traffic record (the reference controller, to 40 s)
Job = tuple[str, str, tuple[int, ...], float | None]  # (scenario, method, seeds, duration)


def _job(job: Job) -> list[Record]:
    """The records of one job: a batch of traffic episodes or one method episode."""
    scenario, method, seeds, duration = job
    cfg = scenario_for(scenario, duration)
    if method == TRAFFIC:
        return [r | {"method": TRAFFIC} for r in measure_traffic(cfg, seeds, batch=len(seeds))]
    (seed,) = seeds
    log = run_episode(Simulator(cfg), make_controller(method, cfg), seed)
    return [method_record(log, cfg) | {"method": method}]


def plan_jobs(scenario: str, methods: Sequence[str], seeds: Sequence[int], batch: int,
              duration: float | None, have: set[tuple[str, int]],
              traffic: bool = True) -> list[Job]:
    """The jobs still to run: traffic episodes (if ``traffic``) in batches of ``batch``
    seeds, then one job per (method, seed), leaving out the (method, seed) pairs in
    ``have``."""
    todo = [s for s in seeds if traffic and (TRAFFIC, s) not in have]
    jobs: list[Job] = [(scenario, TRAFFIC, tuple(todo[i:i + batch]), duration)
                       for i in range(0, len(todo), batch)]
    return jobs + [(scenario, m, (s,), duration) for m in methods for s in seeds
                   if (m, s) not in have]


def stream(jobs: Sequence[Job], workers: int) -> Iterator[list[Record]]:
    """Each job's records as it finishes, on ``workers`` processes (any order)."""
    if workers <= 1 or len(jobs) <= 1:
        yield from map(_job, jobs)
        return
    with spawn_pool(min(workers, len(jobs))) as pool:  # workers leave Ctrl-C to this process
        yield from pool.imap_unordered(_job, jobs, chunksize=1)


def _saved_records(out: Path | None, cfg: SimConfig) -> list[Record]:
    """The records already in ``out`` (none without ``out``), after checking that it
    holds a run of ``cfg`` (:mod:`grdf.eval.state`); records this run's configuration."""
    if out is None:
        return []
    out.mkdir(parents=True, exist_ok=True)
    sim = json.loads(cfg.to_json())
    check_config(out, sim)
    done = read_records(out, ())
    write_config(out, sim, {"bench": "traffic"})
    return done


def run_scenario(scenario: str, methods: Sequence[str], seeds: Sequence[int], *,
                 workers: int = 1, batch: int = 10, duration: float | None = None,
                 out: str | Path | None = None, progress: bool = False,
                 traffic: bool = True) -> list[Record]:
    """Traffic (if ``traffic``) and method records of ``seeds`` in one scenario. With
    ``out``, every record is appended to ``out/episodes.jsonl`` as it finishes, and a rerun
    runs only what is missing there."""
    where = None if out is None else Path(out)
    with hold_run_dir(where):
        return _run_scenario_held(scenario, methods, seeds, workers, batch, duration, where,
                                  progress, traffic)


def _run_scenario_held(scenario: str, methods: Sequence[str], seeds: Sequence[int],
                       workers: int, batch: int, duration: float | None, out: Path | None,
                       progress: bool, traffic: bool) -> list[Record]:
    """:func:`run_scenario` while it holds ``out``'s lock (if any)."""
    done = _saved_records(out, scenario_for(scenario, duration))
    jobs = plan_jobs(scenario, methods, seeds, batch, duration,
                     {(r["method"], int(r["seed"])) for r in done}, traffic)
    new: list[Record] = []
    with contextlib.ExitStack() as stack:
        fh = stack.enter_context((out / EPISODES).open("a")) if out is not None else None
        bar = stack.enter_context(tqdm(total=sum(len(j[2]) for j in jobs), unit="ep",
                                       desc=scenario, disable=not progress))
        for recs in stream(jobs, workers):
            for rec in recs:
                if fh is not None:
                    fh.write(record_line(rec))
                    fh.flush()
                    os.fsync(fh.fileno())
            new += recs
            bar.update(len(recs))
    wanted = set(seeds)
    return [r for r in done + new if int(r["seed"]) in wanted
            and ((traffic and r["method"] == TRAFFIC) or r["method"] in methods)]


def of_method(records: Sequence[Record], method: str) -> list[Record]:
    """The records of ``method`` (or TRAFFIC), in seed order."""
    return sorted((r for r in records if r["method"] == method), key=lambda r: int(r["seed"]))


# ---------------------------------------------------------------- statistics
def wilson(k: int, n: int) -> tuple[float, float]:
    """Wilson score 95 % interval of a proportion k / n (:func:`grdf.eval.stats.wilson_interval`)."""
    w = wilson_interval(k, n)
    return w.low, w.high


def mean_ci(values: Sequence[float]) -> tuple[float, float]:
    """Mean and Student-t 95 % half-width over episodes (:func:`grdf.eval.stats.t_interval`;
    NaN half-width with fewer than two)."""
    t = t_interval(values)
    return t.mean, (t.high - t.low) / 2


# ------------------------------------------------------------------- tables
def traffic_rows(scenario: str, recs: Sequence[Record], lanes: int) -> list[tuple[str, str]]:
    """(figure, value) rows of the traffic table for one scenario."""
    n = len(recs)
    hh, hh_ci = mean_ci([len(r["hdv_crashes"]) for r in recs])
    kinds = Counter(m for r in recs for m in r["hdv_crashes"])
    rows = [("HDV-HDV collisions / episode", f"{hh:.3f} ± {hh_ci:.3f}"
             + (f" ({', '.join(f'{k} {v}' for k, v in kinds.most_common())})" if kinds else ""))]
    near = [f"{pooled(recs, f'near_{k}'):.1f}" for k in range(lanes)]
    window = [f"{pooled(recs, f'window_{k}'):.1f}" for k in range(lanes)]
    rows.append(("HDV speed per lane (0 = left) within 100 m of the platoon [m/s]",
                 " / ".join(near)))
    rows.append(("HDV speed per lane, whole window, outside the merge zone [m/s]",
                 " / ".join(window)))
    if not math.isnan(pooled(recs, "zone_right")):
        rows.append(("rightmost lane in the merge zone [m/s]", f"{pooled(recs, 'zone_right'):.1f}"))
    ratio = pooled(recs, "near_all") / pooled(recs, "desired_near")
    rows.append(("HDV speed near the platoon / their desired speed",
                 f"{pooled(recs, 'near_all'):.1f} / {pooled(recs, 'desired_near'):.1f} = {ratio:.2f}"))
    wr, wr_ci = mean_ci([r["wrecks_near"] for r in recs])
    rows.append(("crashed cars within 100 m at any moment", f"{wr:.3f} ± {wr_ci:.3f}"))
    k = sum(r["cut_ins"] > 0 for r in recs)
    lo, hi = wilson(k, n)
    rows.append(("cut-in pressure (episodes with a cut-in)",
                 f"{k / n:.2f} [{lo:.2f}, {hi:.2f}]; {sum(r['cut_ins'] for r in recs) / n:.1f}"
                 " cut-ins / episode"))
    kp = sum(r["platoon_collision"] for r in recs)
    lo, hi = wilson(kp, n)
    rows.append(("platoon collision rate, reference controller",
                 f"{kp / n:.2f} [{lo:.2f}, {hi:.2f}]"))
    return rows


def method_rows(recs: Sequence[Record], methods: Sequence[str]) -> list[list[str]]:
    """One row per method: collision rate, speed, kinds, room to move."""
    rows = []
    for m in methods:
        rs = [r for r in recs if r["method"] == m]
        n, k = len(rs), sum(r["collision"] for r in rs)
        lo, hi = wilson(k, n)
        sp, sp_ci = mean_ci([r["speed"] for r in rs])
        kinds = Counter(x for r in rs for x in r["kinds"])
        room = [x for r in rs for x in r["room"]]
        rows.append([m, f"{k / n:.2f} [{lo:.2f}, {hi:.2f}]", f"{sp:.1f} ± {sp_ci:.1f}",
                     ", ".join(f"{kk} {v}" for kk, v in kinds.most_common()) or "-",
                     f"{sum(room)} of {len(room)}" if room else "-"])
    return rows


DESCRIPTION = __doc__


def add_arguments(ap: argparse.ArgumentParser) -> None:
    """The benchmark's options."""
    ap.add_argument("--seeds", type=integer(1, 100_000), default=100,
                    help="[-] episodes per scenario and method: seeds 0..N-1, 1..100000")
    ap.add_argument("--workers", type=integer(1, 64), default=2, help="[-] processes, 1..64")
    ap.add_argument("--batch", type=integer(1, 256), default=10,
                    help="[-] traffic episodes per SimulatorBatch, 1..256")
    ap.add_argument("--scenarios", nargs="+", action=Distinct, default=list(SCENARIOS),
                    choices=SCENARIOS, help="scenarios to measure")
    ap.add_argument("--methods", nargs="*", action=Distinct, default=list(METHODS),
                    choices=METHODS, help="platoon methods (none: traffic only)")
    add_duration_option(ap)
    ap.add_argument("--out", type=out_dir, default=None,
                    help="directory for the records (DIR/<scenario>/episodes.jsonl, written "
                    "as each episode ends) and TRAFFIC.md; rerunning the same command "
                    "there resumes (default: print only)")
    ap.add_argument("--quiet", action="store_true", help="no progress bar")


def main(argv: list[str] | None = None) -> None:
    """Run the benchmark from its own command line."""
    standalone(__name__, argv)


def scenario_tables(scenario: str, records: Sequence[Record], methods: Sequence[str],
                    cfg: SimConfig, seeds: int) -> list[str]:
    """The Markdown lines of one scenario's traffic and platoon tables."""
    lines = [f"## {scenario}: traffic (reference controller, {cfg.duration:g} s, seeds "
             f"0-{seeds - 1})", "", "| figure | value |", "|---|---|"]
    lines += [f"| {fig} | {val} |" for fig, val in
              traffic_rows(scenario, of_method(records, TRAFFIC), cfg.road.lanes_count)]
    if methods:
        lines += ["", f"## {scenario}: platoon (episodes end at the first platoon collision)",
                  "", "| method | collision rate [Wilson 95 %] | platoon speed [m/s] | "
                  "collisions by kind | room to move 2 s before |", "|---|---|---|---|---|"]
        lines += ["| " + " | ".join(row) + " |" for row in method_rows(records, methods)]
    return lines + [""]


def run(args: argparse.Namespace) -> None:
    """Run (or resume) and print the traffic and method tables; with --out, also write them
    to DIR/TRAFFIC.md."""
    out = prepare_out_dir(args.out, "--out") if args.out is not None else None
    with hold_run_dir(out):
        _run_held(args, out)


def _run_held(args: argparse.Namespace, out: Path | None) -> None:
    """:func:`run` while it holds ``out``'s lock (if any)."""
    seeds = list(range(args.seeds))
    doc: list[str] = []
    for sc in args.scenarios:
        recs = run_scenario(sc, args.methods, seeds, workers=args.workers, batch=args.batch,
                            duration=args.duration, out=None if out is None else out / sc,
                            progress=not args.quiet)
        lines = scenario_tables(sc, recs, args.methods, scenario_for(sc, args.duration), args.seeds)
        print("\n" + "\n".join(lines), flush=True)
        doc += lines
    if out is not None:
        write_text_replacing(out / "TRAFFIC.md", "# grdf bench traffic\n\n" + "\n".join(doc))


if __name__ == "__main__":
    main()
