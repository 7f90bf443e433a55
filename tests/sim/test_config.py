"""Bad configuration gives a ConfigError naming the field and the allowed range."""

from __future__ import annotations

import subprocess
import sys

import pytest

from grdf.cli import main
from grdf.errors import ConfigError
from grdf.sim.config import LaneTraffic, PlatoonConfig, RoadConfig, SimConfig, TrafficConfig
from grdf.sim.scenarios import scenario_config


@pytest.mark.parametrize(
    "build, field",
    [
        (lambda: RoadConfig(lanes_count=1), "lanes_count"),
        (lambda: RoadConfig(lanes_count=6), "lanes_count"),
        (lambda: LaneTraffic(density=-1.0), "density"),
        (lambda: PlatoonConfig(size=0), "platoon.size"),
        (lambda: RoadConfig(ramp=True, merge_start=99990.0, merge_length=300.0), "merge_start"),
        (lambda: RoadConfig(ramp=True, ramp_start=500.0, merge_start=200.0), "ramp_start"),
        (lambda: SimConfig(scenario="nope"), "scenario"),
        (lambda: SimConfig(road=RoadConfig(lanes_count=4)), "traffic.lanes"),
        (lambda: SimConfig(platoon=PlatoonConfig(lane=3)), "platoon.lane"),
        (lambda: TrafficConfig(ramp_flow=-0.1), "ramp_flow"),
    ],
)
def test_bad_config_names_field(build, field: str) -> None:
    with pytest.raises(ConfigError) as exc:
        build()
    assert exc.value.field == field
    assert field in str(exc.value)
    assert "allowed" in str(exc.value) or "in [" in str(exc.value) or "one of" in str(exc.value)
    assert isinstance(exc.value, ValueError)


def test_scenario_unknown_override() -> None:
    with pytest.raises(ConfigError, match="colour"):
        scenario_config("free", colour="red")


def test_cli_bad_scenario_exits_2(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["simulate", "--scenario", "rain"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "scenario" in err[0] and "cut-in" in err[0]


def test_cli_bad_number_is_one_line() -> None:
    r = subprocess.run([sys.executable, "-m", "grdf.cli", "simulate", "--duration", "-3"],
                       capture_output=True, text=True)
    assert r.returncode == 2
    assert len(r.stderr.strip().splitlines()) == 1 and "duration" in r.stderr
    assert "Traceback" not in r.stderr
