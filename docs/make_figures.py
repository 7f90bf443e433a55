"""Regenerate the README's figures from one seeded cut-in episode: python docs/make_figures.py"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from grdf.baselines.registry import make_controller
from grdf.pdi import PDIParams, build_pdi_graph, pdi_dijkstra, plot_pdi
from grdf.risk import plot_risk_field
from grdf.sim.episode import run_episode
from grdf.sim.reference import ReferenceController
from grdf.sim.scenarios import scenario_config
from grdf.sim.simulator import Simulator
from grdf.viz.episode import scenario_slices_png
from grdf.viz.snapshot import snapshot_png


def main() -> None:
    """Write snapshot, risk-field and PDI figures of one cut-in episode."""
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default=str(Path(__file__).parent / "figures"))
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    out = Path(args.out)
    cfg = scenario_config("cut-in")
    sim = Simulator(cfg)
    log = run_episode(sim, ReferenceController(), seed=args.seed)
    cut = [e for e in log.events if e.kind == "cut_in"]
    t_fig = cut[0].time + 1.0 if cut else log.time[-1] / 2
    k = int(np.argmin(np.abs(log.time - t_fig)))
    frame = {name: arr[k] for name, arr in log.arrays.items()}
    pl = log.platoon
    snapshot_png(out / "snapshot_cut_in.png", cfg.road, frame, pl, sim.v.style == 2,
                 float(log.time[k]))
    act = np.flatnonzero(frame["active"])
    xc = float(frame["x"][pl[0]])
    near = act[np.abs(frame["x"][act] - xc) < 120.0]
    pos = np.stack([frame["x"][near], frame["y"][near]], axis=1)
    vel = np.stack([frame["speed"][near] * np.cos(frame["heading"][near]),
                    frame["speed"][near] * np.sin(frame["heading"][near])], axis=1)
    lead_vel = vel[np.flatnonzero(near == pl[0])[0]]
    plot_risk_field(out / "risk_field.png", pos, vel, np.full(near.size, 5.0),
                    np.full(near.size, 2.0), np.isin(near, pl), cfg.road.lanes_count,
                    cfg.road.lane_width, (xc - 80.0, xc + 80.0), lead_vel,
                    title=f"risk field seen by the leader, t = {log.time[k]:.1f} s")
    others = near[~np.isin(near, pl)]
    graph = build_pdi_graph(frame["x"][pl], frame["y"][pl], frame["x"][others],
                            frame["y"][others], cfg.road.lanes_count, cfg.road.lane_width,
                            PDIParams())
    res = pdi_dijkstra(graph)
    plot_pdi(out / "pdi.png", graph, res, title=f"PDI = {res.value:.2f}, t = {log.time[k]:.1f} s")
    print(f"figures at t = {log.time[k]:.1f} s written to {out}")
    # The paper's scenario slices of the baselines: the first seed where the platoon crashes.
    for method in ("siplc", "suplc"):
        for seed in range(args.seed, args.seed + 50):
            sim_m = Simulator(cfg)
            log_m = run_episode(sim_m, make_controller(method, cfg), seed=seed)
            n = cfg.platoon.size  # CAVs carry the vehicle ids 0..n-1
            if any(e.kind == "collision" and min(e.vid, e.other) < n and min(e.vid, e.other) >= 0
                   for e in log_m.events) and log_m.time[-1] > 8.0:
                break
        scenario_slices_png(out / f"slices_{method}.png", cfg.road, log_m,
                            aggressive=sim_m.v.style == 2)
        print(f"{method}: slices of seed {seed} written")


if __name__ == "__main__":
    main()
