"""grdf.sim.trajectories: an episode as one CSV row per vehicle and step, read back exactly."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from grdf.cli import main
from grdf.errors import ConfigError
from grdf.sim.episode import EpisodeLog, run_episode
from grdf.sim.reference import ReferenceController
from grdf.sim.scenarios import scenario_config
from grdf.sim.simulator import Simulator
from grdf.sim.trajectories import COLUMNS, write_trajectories


@pytest.fixture(scope="module")
def episode() -> tuple[EpisodeLog, list[str]]:
    cfg = scenario_config("cut-in", duration=3.0)
    log = run_episode(Simulator(cfg), ReferenceController(), seed=4)
    return log, [s.name for s in cfg.traffic.styles]


def _read(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def test_one_row_per_active_vehicle_and_step_with_the_recorded_numbers(
        episode: tuple[EpisodeLog, list[str]], tmp_path: Path) -> None:
    log, styles = episode
    rows = _read(write_trajectories(tmp_path / "t.csv", log, styles))
    a = log.arrays
    assert list(rows[0]) == list(COLUMNS)
    assert len(rows) == int(a["active"].sum())
    # every (step, slot) of the log, looked up by the row's time and id
    step_of = {float(t): k for k, t in enumerate(log.time)}
    for r in rows[:: max(1, len(rows) // 500)]:  # a spread sample of 500 rows
        k = step_of[float(r["time_s"])]
        (slot,) = np.flatnonzero(a["active"][k] & (a["vid"][k] == int(r["id"])))
        assert float(r["x_m"]) == a["x"][k, slot] and float(r["y_m"]) == a["y"][k, slot]
        assert float(r["speed_mps"]) == a["speed"][k, slot]
        assert float(r["heading_rad"]) == a["heading"][k, slot]
        assert float(r["accel_mps2"]) == a["accel"][k, slot]
        assert (int(r["lane"]), int(r["target_lane"])) == (a["lane"][k, slot],
                                                           a["target_lane"][k, slot])
        assert r["crashed"] == str(int(a["crashed"][k, slot]))


def test_the_platoon_rows_are_its_members_in_order(
        episode: tuple[EpisodeLog, list[str]], tmp_path: Path) -> None:
    log, styles = episode
    rows = _read(write_trajectories(tmp_path / "t.csv", log, styles))
    cav = [r for r in rows if r["role"] == "cav"]
    n, steps = log.platoon.size, log.time.size
    assert len(cav) == n * steps and {r["style"] for r in cav} == {""}
    leader_x = [float(r["x_m"]) for r in cav if r["member"] == "0"]
    np.testing.assert_array_equal(leader_x, log.platoon_series("x")[:, 0])
    hdv = [r for r in rows if r["role"] == "hdv"]
    assert {r["member"] for r in hdv} == {"-1"} and {r["style"] for r in hdv} <= set(styles)
    assert len({r["id"] for r in hdv}) > 10  # the cut-in traffic, each car under its own id


def test_an_unrecorded_log_is_refused(episode: tuple[EpisodeLog, list[str]],
                                      tmp_path: Path) -> None:
    log, styles = episode
    bare = EpisodeLog(log.time, {}, [], log.platoon, 4, "x")
    with pytest.raises(ConfigError, match="log"):
        write_trajectories(tmp_path / "t.csv", bare, styles)


def test_grdf_simulate_writes_them(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "sub" / "t.csv"
    assert main(["simulate", "--duration", "1", "--seed", "2", "--trajectories", str(out)]) == 0
    assert f"trajectories written to {out}" in capsys.readouterr().out
    rows = _read(out)
    assert rows and {r["time_s"] for r in rows} >= {"0.0", "1.0"}
    assert main(["simulate", "--trajectories", str(tmp_path / "t.txt")]) == 2


def test_a_reorganising_methods_rows_carry_what_it_decided(tmp_path: Path) -> None:
    from grdf.baselines.registry import make_controller
    from grdf.viz.episode import configuration_at, keep_configurations

    cfg = scenario_config("cut-in", duration=8.0)
    controller = make_controller("grdf", cfg)
    log = keep_configurations(run_episode(Simulator(cfg), controller, seed=3), controller)
    rows = _read(write_trajectories(tmp_path / "t.csv", log, [s.name for s in cfg.traffic.styles]))
    cav = [r for r in rows if r["role"] == "cav"]
    # the picture's label at each time (viz) is what the CSV says for every member
    for r in cav:
        assert f"{r['configuration']} {r['phase']}" == configuration_at(log, float(r["time_s"]))
    assert {r["configuration"] for r in cav} >= {"(0,1,2)", "(0)(1,2)"}  # seed 3 splits at 7.2 s
    assert {(r["configuration"], r["phase"]) for r in rows if r["role"] == "hdv"} == {("", "")}


def test_a_method_that_decides_no_configuration_leaves_the_columns_empty(
        episode: tuple[EpisodeLog, list[str]], tmp_path: Path) -> None:
    log, styles = episode
    rows = _read(write_trajectories(tmp_path / "t.csv", log, styles))
    assert {(r["configuration"], r["phase"]) for r in rows} == {("", "")}
