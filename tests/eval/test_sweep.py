"""``grdf sweep``: the configurations of each point, and a tiny run end to end."""

from __future__ import annotations

from pathlib import Path

import pytest

from grdf.cli import main
from grdf.eval.sweep import (
    SWEEPS,
    runnable_methods,
    with_braking_severity,
    with_cut_in_pressure,
    with_lanes,
    with_platoon_size,
)
from grdf.sim.scenarios import scenario_config


def test_point_configurations() -> None:
    cut = scenario_config("cut-in")
    four = with_lanes(cut, 4)
    assert four.road.lanes_count == 4 and four.platoon.lane == 2  # left of the merge lane
    assert four.traffic.lanes == (cut.traffic.lanes[0], cut.traffic.lanes[0],
                                  cut.traffic.lanes[1], cut.traffic.lanes[2])
    two = with_lanes(cut, 2)
    assert two.platoon.lane == 0 and two.traffic.lanes == cut.traffic.lanes[1:]
    assert with_platoon_size(cut, 5).platoon.size == 5
    hi = with_cut_in_pressure(cut, 1.5)
    # both scaled by 1.5 (the flow capped at TrafficConfig's 3 veh/s, the density at 150)
    assert hi.traffic.ramp_flow == pytest.approx(min(3.0, 1.5 * cut.traffic.ramp_flow))
    assert hi.traffic.lanes[-1].density == pytest.approx(
        min(150.0, 1.5 * cut.traffic.lanes[-1].density))
    assert hi.traffic.lanes[:-1] == cut.traffic.lanes[:-1]
    hb = with_braking_severity(scenario_config("hard-brake"), 1.5)
    assert hb.hard_brake.decel_range == (7.5, 12.0)  # 5-8 m/s^2 x 1.5, capped at 12


def test_sweep_runs_every_point_and_writes_figures(tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["sweep", "--sweep", "lanes", "--method", "keep-lane", "--episodes", "1",
                 "--duration", "2", "--workers", "1", "--quiet", "--out", str(tmp_path)]) == 0
    for scenario in ("cut-in", "hard-brake"):
        assert (tmp_path / f"sweep_lanes_{scenario}.png").stat().st_size > 20_000
        for lanes in (2, 3, 4):
            assert (tmp_path / "lanes" / scenario / str(lanes) / "episodes.jsonl").exists()
    md = (tmp_path / "SWEEP.md").read_text()
    assert md.count("| keep-lane |") == 6  # (3 lane counts) x (2 cases)
    assert "wall time" in capsys.readouterr().out


def test_a_shipped_policy_runs_only_where_its_spaces_fit() -> None:
    # the shipped policies are for a platoon of 3: Discrete(2^(3-1) = 4) configurations
    cut = scenario_config("cut-in")
    for n, fits in ((2, False), (3, True), (4, False)):
        able, why = runnable_methods(["keep-lane", "grdf", "rrl"], with_platoon_size(cut, n))
        assert able == (["keep-lane", "grdf", "rrl"] if fits else ["keep-lane"])
        assert fits or ("grdf" in why and "configurations" in why["grdf"])
    assert runnable_methods(["grdf"], with_lanes(cut, 4))[0] == ["grdf"]  # lanes: same spaces


def test_the_size_sweep_with_a_shipped_policy_runs_it_where_it_fits(
        tmp_path: Path) -> None:
    # Before, the first point (n = 2) stopped the whole sweep with the policy's ConfigError.
    sizes = SWEEPS[0]
    assert sizes.name == "size" and sizes.values == (2, 3, 4, 5)
    assert main(["sweep", "--sweep", "size", "--method", "keep-lane,grdf", "--episodes", "1",
                 "--duration", "0.5", "--workers", "1", "--quiet", "--out", str(tmp_path)]) == 0
    for scenario in ("cut-in", "hard-brake"):
        for n in (2, 3, 4, 5):
            lines = (tmp_path / "size" / scenario / str(n) / "episodes.jsonl").read_text()
            assert lines.count('"method": "grdf"') == (n == 3)
            assert lines.count('"method": "keep-lane"') == 1
    md = (tmp_path / "SWEEP.md").read_text()
    assert "Not run (cut-in, size): grdf at 2, 4, 5." in md
    assert "Not run (hard-brake, size): grdf at 2, 4, 5." in md


def test_panels_span_the_swept_values_and_an_empty_one_says_so() -> None:
    from grdf.eval.report import summarise_records
    from grdf.eval.sweep import Point, sweep_figure

    sizes = SWEEPS[0]  # no records at any point, but one average speed at n = 3
    pts = [Point(v, summarise_records([], ["keep-lane"], "cut-in")) for v in sizes.values]
    pts[1] = Point(3, {"keep-lane": {**pts[1].summary["keep-lane"],
                                     "avg_speed": {"mean": 24.0, "low": 23.0, "high": 25.0}}})
    fig = sweep_figure(sizes, "cut-in", pts, ["keep-lane"])
    axes = fig.axes
    for ax in axes:  # every panel shows 2..5, with or without data
        lo, hi = ax.get_xlim()
        assert lo < 2.0 and hi > 5.0 and list(ax.get_xticks()) == [2, 3, 4, 5]
    empty = [ax.get_title() for ax in axes if any(t.get_text() == "no episode gave a value"
                                                  for t in ax.texts)]
    assert "average speed [m/s]" not in empty and len(empty) == 5
