"""The benchmarks run end to end on tiny budgets (their figures are not asserted)."""

from __future__ import annotations

import re

import pytest

from grdf.bench import pdi, planner, sim


def test_sim_bench_prints_every_row_and_verdict(capsys: pytest.CaptureFixture[str]) -> None:
    sim.main(["--steps", "6", "--counts", "12", "--scaling", "12", "24", "36", "--repeats", "1",
              "--batch", "2", "--no-gym", "--profile"])
    out = capsys.readouterr().out
    for row in ("highway-env Road + IDMVehicle (manual)", "grdf Simulator, same HDVs",
                "grdf SimulatorBatch, 2 x same HDVs", "least-squares line",
                "grdf Simulator.step phases"):
        assert row in out
    assert len(re.findall(r"grdf / highway-env = [0-9.]+x", out)) == 2  # one road, batch


def test_planner_and_pdi_benches_run(capsys: pytest.CaptureFixture[str]) -> None:
    planner.main(["--calls", "5"])
    pdi.main(["--sizes", "3", "--layouts", "3", "--reps", "1"])
    out = capsys.readouterr().out
    assert "median" in out and "per plan call" in out
    assert "milp" in out and re.search(r"^\s+3\s+\d+\s+\d+", out, re.M)
