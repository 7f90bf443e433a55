"""Snapshots, scenario slices and animations render."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from grdf.cli import main
from grdf.sim.episode import run_episode
from grdf.sim.reference import ReferenceController
from grdf.sim.scenarios import scenario_config
from grdf.sim.simulator import Simulator
from grdf.viz.episode import animation_gif, scenario_slices_png, slice_times


def test_simulate_writes_snapshot_and_slices(tmp_path: Path) -> None:
    png, sl = tmp_path / "a.png", tmp_path / "s.png"
    assert main(["simulate", "--scenario", "cut-in", "--duration", "4", "--png", str(png),
                 "--slices", str(sl)]) == 0
    assert png.stat().st_size > 10_000 and sl.stat().st_size > 20_000


def test_slices_include_events_and_gif(tmp_path: Path) -> None:
    cfg = scenario_config("hard-brake", duration=6.0)
    log = run_episode(Simulator(cfg), ReferenceController(), seed=2)
    t = slice_times(log, 3)
    assert t[0] == 0.0 and np.isclose(t[-1], log.time[-1]) and np.all(np.diff(t) > 0)
    assert scenario_slices_png(tmp_path / "s.png", cfg.road, log, t).stat().st_size > 10_000
    gif = animation_gif(tmp_path / "a.gif", cfg.road, log, fps=4)
    assert gif.read_bytes()[:3] == b"GIF" and gif.stat().st_size > 10_000
