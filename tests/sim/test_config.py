"""Bad configuration gives a ConfigError naming the field and the allowed range."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from grdf.cli import main
from grdf.errors import ConfigError
from grdf.sim.config import (
    NORMAL,
    HardBrakeConfig,
    LaneTraffic,
    PlatoonConfig,
    RoadConfig,
    SimConfig,
    TrafficConfig,
    check_pair,
)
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


NAN, INF = float("nan"), float("inf")


def _traffic(**kw: object) -> TrafficConfig:
    return TrafficConfig(**kw)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    "build, field",
    [
        # style weights: NaN, inf, negative, all zero, wrong count, not a sequence
        *[(lambda w=w: _traffic(style_weights=w), "style_weights") for w in (
            (NAN, 1.0, 1.0), (1.0, INF, 1.0), (-1.0, 1.0, 1.0), (0.0, 0.0, 0.0), (1.0, 1.0),
            (1.0, 1.0, 1.0, 1.0), 1.0, None, "abc")],
        *[(lambda w=w: LaneTraffic(style_weights=w),  # type: ignore[arg-type]
           "style_weights") for w in (
            (NAN, 1.0, 1.0), (1.0, INF, 1.0), (-1.0, 1.0, 1.0), (0.0, 0.0, 0.0), (1.0,), 2.0)],
        # three styles (defensive, normal, aggressive), as many as weights
        *[(lambda st=st: _traffic(styles=st), "traffic.styles") for st in (
            (), (NORMAL,), (NORMAL,) * 4, None, "x", 3, (NORMAL, NORMAL, 1.0))],
        *[(lambda la=la: _traffic(lanes=la), "traffic.lanes") for la in ((), None, "x", 3)],
        # IDM delta and MOBIL threshold
        *[(lambda d=d: dataclasses.replace(NORMAL, delta=d), "normal.delta")
          for d in (NAN, INF, 0.0, -1.0, 0.5, 11.0, "abc", None)],
        *[(lambda g=g: dataclasses.replace(NORMAL, min_acc_gain=g), "normal.min_acc_gain")
          for g in (NAN, INF, -INF, -1.0, "abc", None)],
        # range pairs of the wrong arity or type
        *[(lambda r=r: dataclasses.replace(NORMAL, delta_range=r), "normal.delta_range")
          for r in ((1.0,), (1.0, 2.0, 3.0), 5.0, None, "ab", (NAN, 4.0), (4.0, 3.0))],
        *[(lambda r=r: HardBrakeConfig(time_range=r), "hard_brake.time_range")
          for r in (5, (1.0,), None, "ab", (1.0, INF))],
        (lambda: HardBrakeConfig(decel_range=(1.0, 2.0, 3.0)),  # type: ignore[arg-type]
         "hard_brake.decel_range"),
        (lambda: HardBrakeConfig(final_speed_range=3.0),  # type: ignore[arg-type]
         "hard_brake.final_speed_range"),
        # the braking car brakes down to a speed at most the platoon's (25 m/s by default)
        (lambda: SimConfig(hard_brake=HardBrakeConfig(enabled=True, final_speed_range=(30.0, 40.0))),
         "hard_brake.final_speed_range"),
        (lambda: SimConfig(platoon=PlatoonConfig(speed=5.0),
                           hard_brake=HardBrakeConfig(enabled=True)), "hard_brake.final_speed_range"),
        # the platoon: an integer lane, a finite non-negative clearance
        *[(lambda la=la: PlatoonConfig(lane=la), "platoon.lane")
          for la in (1.5, True, NAN, "1", None, -1)],
        *[(lambda c=c: PlatoonConfig(clear_ahead=c), "platoon.clear_ahead")
          for c in (NAN, -INF, INF, -1.0, "abc", None)],
        # the field that is wrong is the one named
        (lambda: RoadConfig(ramp=True, merge_start=-1.0), "merge_start"),
        (lambda: RoadConfig(ramp=True, merge_length=1e9), "merge_length"),
        (lambda: RoadConfig(ramp=True, merge_length="abc"),  # type: ignore[arg-type]
         "merge_length"),
        *[(lambda x=x: PlatoonConfig(length=x), "platoon.length") for x in (NAN, INF, 1e9, "abc")],
        # integers only where a count is meant
        *[(lambda n=n: RoadConfig(lanes_count=n), "lanes_count") for n in (3.0, True, "3")],
        *[(lambda n=n: _traffic(capacity=n), "capacity") for n in (160.0, True)],
        *[(lambda n=n: PlatoonConfig(size=n), "platoon.size") for n in (3.0, True)],
        # sub-configurations of the right type
        *[(lambda f=f, x=x: SimConfig(**{f: x}), f)  # type: ignore[arg-type]
          for f in ("road", "traffic", "platoon", "hard_brake", "drivers") for x in (None, (), 3)],
    ],
)
def test_bad_config_value_names_its_field(build, field: str) -> None:
    with pytest.raises(ConfigError) as exc:
        build()
    assert exc.value.field == field, str(exc.value)
    assert "\n" not in str(exc.value)


def test_good_values_at_the_edges_are_accepted() -> None:
    """What the new checks allow: zero weights but one, an aggressive driver's zero gain,
    a pair of equal bounds, np integers, a ramp from 0 with the merge at the road's end."""
    TrafficConfig(style_weights=(0.0, 1.0, 0.0))
    LaneTraffic(style_weights=[0.0, 0.0, 2.0])  # type: ignore[arg-type]
    dataclasses.replace(NORMAL, min_acc_gain=0.0, delta=1.0,
                        delta_range=[4.0, 4.0])  # type: ignore[arg-type]
    PlatoonConfig(lane=np.int64(2), size=np.int64(3), clear_ahead=0.0)  # type: ignore[arg-type]
    RoadConfig(ramp=True, ramp_start=0.0, merge_start=0.0, merge_length=1e5, road_length=1e5)
    HardBrakeConfig(time_range=(5.0, 5.0))


def test_duration_at_least_one_step() -> None:
    with pytest.raises(ConfigError, match="duration.*one simulation step") as exc:
        SimConfig(duration=0.01)
    assert exc.value.field == "duration"
    with pytest.raises(ConfigError, match="duration"):
        scenario_config("hard-brake", duration=0.5 / 15.0)
    cfg = SimConfig(duration=1.0 / 15.0)
    assert cfg.steps == 1
    assert SimConfig(frequency=2.0, duration=0.5).steps == 1


def test_cli_duration_below_one_step_is_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["simulate", "--scenario", "free", "--duration", "0.01"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "duration" in err[0] and "one simulation step" in err[0]


def _accepts(build: Any) -> bool:
    try:
        build()
    except ConfigError:
        return False
    return True


@settings(max_examples=300, deadline=None)
@given(lo=st.floats(-5.0, 15.0), hi=st.floats(-5.0, 15.0))
def test_check_pair_accepts_what_the_old_test_accepted(lo: float, hi: float) -> None:
    """Finite pairs: accepted exactly when ``1 <= lo <= hi <= 10`` (the old inline test)."""
    assert _accepts(lambda: check_pair("f", (lo, hi), 1.0, 10.0)) == (1.0 <= lo <= hi <= 10.0)


@settings(max_examples=300, deadline=None)
@given(ramp_start=st.floats(-10.0, 1e3), merge_start=st.floats(-10.0, 1e3),
       merge_length=st.floats(0.0, 1e3), road_length=st.floats(100.0, 2e3))
def test_ramp_checks_accept_what_the_old_order_accepted(
        ramp_start: float, merge_start: float, merge_length: float, road_length: float) -> None:
    """The merge-zone checks, reordered to blame the right field, accept the same roads."""
    old = (merge_length >= 20.0 and 0.0 <= ramp_start <= merge_start
           and ramp_start <= merge_start <= road_length - merge_length)
    assert _accepts(lambda: RoadConfig(
        ramp=True, ramp_start=ramp_start, merge_start=merge_start, merge_length=merge_length,
        road_length=road_length)) == old


@settings(max_examples=300, deadline=None)
@given(w=st.lists(st.floats(-1.0, 5.0), min_size=3, max_size=3))
def test_check_weights_accepts_what_the_old_test_accepted(w: list[float]) -> None:
    """Three finite weights: accepted exactly when none is negative and the sum positive."""
    assert _accepts(lambda: TrafficConfig(style_weights=tuple(w))) == (  # type: ignore[arg-type]
        min(w) >= 0 and sum(w) > 0)


def test_only_a_scenario_built_by_scenario_config_carries_its_name() -> None:
    # SimConfig's defaults are denser traffic than the free scenario's, so they are "custom"
    assert SimConfig().scenario == "custom"
    assert dataclasses.replace(SimConfig(), scenario="free") != scenario_config("free")
    for name in ("cut-in", "hard-brake", "free"):
        assert scenario_config(name).scenario == name
    with pytest.raises(ConfigError, match="^scenario='rain'.*or custom"):
        SimConfig(scenario="rain")
