"""Typed, frozen, validated configuration of the simulator and its scenarios.

Every parameter carries its unit in the comment.  Defaults for the "normal" driver
are highway-env's ``IDMVehicle`` constants, so that grdf's traffic can be compared
with that simulator (SPEC, "Road, vehicles, traffic").
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from grdf.errors import ConfigError, a_, check_bool_fields, check_int, check_range, is_real

SCENARIOS = ("cut-in", "hard-brake", "free")
# The label of every other configuration: SimConfig's defaults are not the free scenario's
# traffic (scenario_config("free") is), so they must not carry its name.
CUSTOM = "custom"
MAX_DURATION = 3600.0  # [s] the longest episode any config or option accepts
STYLE_COUNT = 3  # [-] driving styles: defensive, normal, aggressive (index 2 = aggressive)


def check_pair(field: str, value: object, low: float, high: float) -> None:
    """Raise :class:`ConfigError` unless ``value`` is a (low, high) pair of finite numbers
    with ``low <= value[0] <= value[1] <= high``."""
    allowed = f"a pair (low, high) with {low:g} <= low <= high <= {high:g}"
    if not isinstance(value, (tuple, list)) or len(value) != 2:
        raise ConfigError(field, value, allowed)
    lo, hi = value
    if not (is_real(lo) and is_real(hi) and low <= lo <= hi <= high):  # NaN fails too
        raise ConfigError(field, value, allowed)


def check_weights(field: str, value: object, count: int) -> None:
    """Raise :class:`ConfigError` unless ``value`` is ``count`` finite non-negative numbers
    with a positive sum."""
    allowed = f"{count} finite non-negative weights with a positive sum"
    if not isinstance(value, (tuple, list)) or len(value) != count:
        raise ConfigError(field, value, allowed)
    if not all(is_real(w) and 0.0 <= w < float("inf") for w in value) or sum(value) <= 0:
        raise ConfigError(field, value, allowed)


def check_instance(field: str, value: object, cls: type, count: int | None = None) -> None:
    """Raise :class:`ConfigError` unless ``value`` is a ``cls`` (``count``: a tuple of that
    many ``cls``, or of at least one if ``count`` is 0)."""
    if count is None:
        if not isinstance(value, cls):
            raise ConfigError(field, value, a_(cls.__name__))
        return
    ok = (isinstance(value, tuple) and all(isinstance(x, cls) for x in value)
          and (len(value) == count if count else len(value) >= 1))
    if not ok:  # the value shown by its entries' types, not their long reprs
        shown = (tuple(type(x).__name__ for x in value) if isinstance(value, (tuple, list))
                 else value)
        what = f"{count}" if count else "one or more"
        raise ConfigError(field, shown, f"a tuple of {what} {cls.__name__}")


@dataclass(frozen=True)
class RoadConfig:
    """Straight highway, optionally with an on-ramp joining the rightmost lane."""

    lanes_count: int = 3  # [-] main-road lanes, 2..5
    lane_width: float = 4.0  # [m] highway-env's default
    speed_limit: float = 40.0  # [m/s] caps every driver's desired speed (IDM clip)
    ramp: bool = False  # an acceleration lane to the right of the rightmost lane
    ramp_start: float = 0.0  # [m] where the ramp lane begins (x)
    merge_start: float = 250.0  # [m] start of the merge zone (x)
    merge_length: float = 300.0  # [m] length of the merge zone; its end blocks the ramp
    road_length: float = 1.0e5  # [m] the highway itself; merge zone must lie on it

    def __post_init__(self) -> None:
        check_bool_fields(self)
        check_int("lanes_count", self.lanes_count, 2, 5)
        check_range("lane_width", self.lane_width, 2.5, 6.0)
        check_range("speed_limit", self.speed_limit, 0.0, 70.0, low_open=True)
        check_range("road_length", self.road_length, 100.0, None)
        if self.ramp:  # 0 <= ramp_start <= merge_start <= road_length - merge_length
            check_range("merge_length", self.merge_length, 20.0, self.road_length)
            check_range("merge_start", self.merge_start, 0.0,
                        self.road_length - self.merge_length)
            check_range("ramp_start", self.ramp_start, 0.0, self.merge_start)

    @property
    def merge_end(self) -> float:
        """[m] x where the merge zone (and the ramp lane) ends."""
        return self.merge_start + self.merge_length

    @property
    def ramp_lane(self) -> int:
        """Index of the ramp lane (one to the right of the rightmost main lane)."""
        return self.lanes_count


@dataclass(frozen=True)
class DriverStyle:
    """IDM + MOBIL parameters of one driving style (means; see ``spread``)."""

    name: str = "normal"
    comfort_acc_max: float = 3.0  # [m/s^2] IDM a (highway-env COMFORT_ACC_MAX)
    comfort_acc_min: float = -5.0  # [m/s^2] IDM -b (highway-env COMFORT_ACC_MIN)
    jam_distance: float = 5.0  # [m] IDM s0, bumper to bumper (highway-env 5 m + length)
    # highway-env measures IDM gaps centre to centre: s + 5 m against s* + 5 m for its 5 m
    # cars (grdf.sim.idm).  That keeps the braking bounded as the gap vanishes (at s = 0
    # only a [1 - ((s0 + 5) / 5)^2]), harmless with its s0 = 5 m but not with a short s0:
    # such drivers creep into the car ahead in a queue.  0 = Treiber's IDM on the bumper
    # gap (with the book's floor on s*, grdf.sim.idm), collision-free in car following.
    gap_offset: float = 5.0  # [m]
    time_headway: float = 1.5  # [s] IDM T (highway-env TIME_WANTED)
    delta: float = 4.0  # [-] IDM exponent; drawn in delta_range per vehicle
    delta_range: tuple[float, float] = (3.5, 4.5)  # [-] highway-env DELTA_RANGE
    politeness: float = 0.0  # [-] MOBIL p
    min_acc_gain: float = 0.2  # [m/s^2] MOBIL a_thr
    max_braking_imposed: float = 2.0  # [m/s^2] MOBIL b_safe
    lane_change_delay: float = 1.0  # [s] between MOBIL decisions
    desired_speed_factor: float = 1.0  # [-] desired speed = factor * lane's mean speed draw
    spread: float = 0.0  # [-] relative std of a, T, s0 between drivers of this style
    # Forced lane change (Hidas 2005): when MOBIL's safety test fails, a driver held below
    # forced_below x its desired speed still goes if both bumper gaps are at least
    # forced_gap and the new follower, braking from the moment the driver signals, keeps
    # forced_gap braking no harder than forced_decel (0 = never forces).
    forced_decel: float = 0.0  # [m/s^2]
    forced_below: float = 0.7  # [-] of the desired speed
    forced_gap: float = 1.0  # [m] bumper gap
    # ... and only once held there this long (impatience grows with the time spent
    # waiting: Hidas 2005's forced merging, SUMO's lcImpatience).
    forced_patience: float = 3.0  # [s]

    def __post_init__(self) -> None:
        check_range(f"{self.name}.comfort_acc_max", self.comfort_acc_max, 0.0, 10.0, low_open=True)
        check_range(f"{self.name}.comfort_acc_min", self.comfort_acc_min, -12.0, 0.0, high_open=True)
        check_range(f"{self.name}.jam_distance", self.jam_distance, 0.0, 20.0)
        check_range(f"{self.name}.gap_offset", self.gap_offset, 0.0, 20.0)
        check_range(f"{self.name}.time_headway", self.time_headway, 0.0, 5.0, low_open=True)
        check_range(f"{self.name}.delta", self.delta, 1.0, 10.0)
        check_range(f"{self.name}.politeness", self.politeness, 0.0, 1.0)
        # a large threshold is a driver who never changes lane (tests/sim/test_drivers.py)
        check_range(f"{self.name}.min_acc_gain", self.min_acc_gain, 0.0, None)
        check_range(f"{self.name}.max_braking_imposed", self.max_braking_imposed, 0.0, 12.0)
        check_range(f"{self.name}.lane_change_delay", self.lane_change_delay, 0.0, 10.0, low_open=True)
        check_range(f"{self.name}.desired_speed_factor", self.desired_speed_factor, 0.3, 2.0)
        check_range(f"{self.name}.spread", self.spread, 0.0, 0.5)
        check_range(f"{self.name}.forced_decel", self.forced_decel, 0.0, 12.0)
        check_range(f"{self.name}.forced_below", self.forced_below, 0.0, 1.0)
        check_range(f"{self.name}.forced_gap", self.forced_gap, 0.0, 20.0)
        check_range(f"{self.name}.forced_patience", self.forced_patience, 0.0, 60.0)
        check_pair(f"{self.name}.delta_range", self.delta_range, 1.0, 10.0)


# Three documented styles.  "normal" is highway-env's IDMVehicle.  "aggressive" follows
# closely (T = 0.6 s, s0 = 1.5 m), accepts any positive gain and imposes up to 4 m/s^2 of
# braking on its new follower (MOBIL b_safe, below what any follower can brake), judging
# that follower with its own short headway, and forces a change after waiting
# (forced_decel 8 m/s^2, Hidas 2005), which is what lets it squeeze in front of / into a
# platoon.  "defensive" keeps long gaps and changes lanes only for a large gain.
NORMAL = DriverStyle()
AGGRESSIVE = DriverStyle(
    name="aggressive", comfort_acc_max=4.0, comfort_acc_min=-6.0, jam_distance=1.5,
    gap_offset=0.0,
    time_headway=0.6, politeness=0.0, min_acc_gain=0.0, max_braking_imposed=4.0,
    lane_change_delay=0.5, desired_speed_factor=1.15, spread=0.1, forced_decel=8.0,
)
DEFENSIVE = DriverStyle(
    name="defensive", comfort_acc_max=2.0, comfort_acc_min=-4.0, jam_distance=7.0,
    gap_offset=0.0,
    time_headway=2.0, politeness=0.5, min_acc_gain=0.5, max_braking_imposed=1.0,
    lane_change_delay=2.0, desired_speed_factor=0.9, spread=0.1,
)


@dataclass(frozen=True)
class DriverModel:
    """Where grdf's human drivers go beyond highway-env's ``IDMVehicle`` (see
    :mod:`grdf.sim.drivers`); :meth:`highway_env` switches every extension off."""

    # Emergency braking on a dry road reaches 8-9 m/s^2 (tyre friction ~0.9 g); IDM's b is
    # each style's *comfortable* deceleration.  highway-env clips every command at 6.
    emergency_decel: float = 9.0  # [m/s^2] b_max, limit of every HDV command
    # ACC model coolness (Kesting et al. 2010 use 0.99): blends IDM with the CAH so that a
    # car cutting in at a short gap but no closing speed is met with comfortable braking.
    # Off by default (IDM alone, as highway-env): with the blinker and gap acceptance it
    # changed the HDV crash rate of cut-in by nothing measurable (0.08 against 0.06 per
    # episode, seeds 0-99) and cost a tenth of the simulator's step.
    coolness: float = 0.0  # [-]
    # A car committed to a lane change counts in its target lane at once, so its new
    # follower yields from that moment (LC2013's informed follower); highway-env's
    # follower reacts only once the changer is within 1 m of its lane.
    blinker: bool = True
    # Gap acceptance on predicted positions for every lane change: both bumper gaps at
    # least min_change_gap, and each party able to stop closing in at <= emergency_decel.
    gap_acceptance: bool = True
    min_change_gap: float = 1.0  # [m]
    # A driver considers a new lane change only once settled within settle_offset of its
    # lane's centre; highway-env's MOBIL runs as soon as the lane line is crossed, so a
    # car merging from the ramp can sweep on across the next lane in one manoeuvre.
    settle_offset: float = 0.5  # [m] (inf = anywhere)
    # Heading reference limit of the lane-change steering.  highway-env allows pi/4, which
    # its lateral speed command (4 m / 0.6 s) reaches below about 9 m/s: a slow car then
    # turns across at 45 degrees and sweeps its tail into the follower in its old lane.
    # 0.25 rad is above what the command asks at highway speeds (0.27 rad at 25 m/s only
    # in the first instant) and gives a 2-3 s lane change in slow traffic.
    max_heading: float = 0.25  # [rad]
    # Crashed HDVs are taken off the road after this time (SUMO removes or teleports
    # collided vehicles); the collision stays in the event log.  inf = never.
    wreck_clear_time: float = 5.0  # [s]
    # A crashed car skids to a stop at emergency_decel (wheels locked); highway-env stops
    # it with a = -v, 25 m/s^2 at 25 m/s, faster than any follower can brake.
    wreck_skid: bool = True

    def __post_init__(self) -> None:
        check_bool_fields(self, "drivers.")
        check_range("drivers.emergency_decel", self.emergency_decel, 1.0, 12.0)
        check_range("drivers.coolness", self.coolness, 0.0, 1.0)
        check_range("drivers.min_change_gap", self.min_change_gap, 0.0, 20.0)
        check_range("drivers.settle_offset", self.settle_offset, 0.0, None, low_open=True,
                    allow_inf=True)
        check_range("drivers.max_heading", self.max_heading, 0.0, np.pi / 4, low_open=True)
        check_range("drivers.wreck_clear_time", self.wreck_clear_time, 0.0, None, low_open=True,
                    allow_inf=True)

    @classmethod
    def highway_env(cls) -> DriverModel:
        """highway-env's ``IDMVehicle`` as it is: 6 m/s^2 clip, IDM alone, no blinker, no
        gap acceptance beyond MOBIL, MOBIL anywhere in the lane,
        lane changes at up to 45 degrees, wrecks stay and stop with a = -v."""
        return cls(emergency_decel=6.0, coolness=0.0, blinker=False,
                   gap_acceptance=False, settle_offset=float("inf"), max_heading=np.pi / 4,
                   wreck_clear_time=float("inf"), wreck_skid=False)


@dataclass(frozen=True)
class LaneTraffic:
    """Background flow of one main lane: density and speed distribution."""

    density: float = 20.0  # [veh/km]
    speed_mean: float = 25.0  # [m/s] of the desired speeds drawn for this lane
    speed_std: float = 2.0  # [m/s]
    style_weights: tuple[float, float, float] | None = None  # overrides TrafficConfig's

    def __post_init__(self) -> None:
        check_range("density", self.density, 0.0, 150.0)
        if self.style_weights is not None:
            check_weights("style_weights", self.style_weights, STYLE_COUNT)
        check_range("speed_mean", self.speed_mean, 0.0, 45.0)
        check_range("speed_std", self.speed_std, 0.0, 10.0)


@dataclass(frozen=True)
class TrafficConfig:
    """Random background traffic around the platoon (HDVs)."""

    lanes: tuple[LaneTraffic, ...] = (LaneTraffic(), LaneTraffic(), LaneTraffic())
    style_weights: tuple[float, float, float] = (0.2, 0.6, 0.2)  # defensive, normal, aggressive
    styles: tuple[DriverStyle, DriverStyle, DriverStyle] = (DEFENSIVE, NORMAL, AGGRESSIVE)
    ramp_flow: float = 0.0  # [veh/s] Poisson arrivals at the ramp start
    ramp_speed: float = 12.0  # [m/s] entry speed of ramp vehicles
    ramp_aggressive_share: float = 0.5  # [-] share of aggressive drivers on the ramp
    window_behind: float = 150.0  # [m] traffic kept behind the platoon's leader
    window_ahead: float = 300.0  # [m] traffic kept ahead of the platoon's leader
    spawn_gap: float = 10.0  # [m] bumper gap a newcomer needs to both neighbours at a window edge
    capacity: int = 160  # [-] vehicle slots (HDVs + CAVs)

    def __post_init__(self) -> None:
        check_instance("traffic.lanes", self.lanes, LaneTraffic, 0)
        # (defensive, normal, aggressive): the ramp's draw and the pictures use index 2
        check_instance("traffic.styles", self.styles, DriverStyle, STYLE_COUNT)
        check_weights("style_weights", self.style_weights, STYLE_COUNT)
        check_range("ramp_flow", self.ramp_flow, 0.0, 3.0)
        check_range("ramp_speed", self.ramp_speed, 0.0, 40.0)
        check_range("ramp_aggressive_share", self.ramp_aggressive_share, 0.0, 1.0)
        check_range("window_behind", self.window_behind, 30.0, 2000.0)
        check_range("window_ahead", self.window_ahead, 50.0, 2000.0)
        check_range("spawn_gap", self.spawn_gap, 6.0, 200.0)
        check_int("capacity", self.capacity, 8, 20000)


@dataclass(frozen=True)
class PlatoonConfig:
    """The platoon of CAVs: size, start, spacing and vehicle geometry."""

    size: int = 3  # [-] CAVs, 1..8 (the paper uses 3)
    lane: int = 1  # [-] start lane (middle of three)
    start_x: float = 100.0  # [m] leader's rear axle at t = 0
    speed: float = 25.0  # [m/s] start and reference speed
    spacing: float = 10.0  # [m] between rear axles (5 m bumper gap), d_target
    length: float = 5.0  # [m]
    width: float = 2.0  # [m]
    wheelbase: float = 3.0  # [m] kinematic bicycle
    rear_overhang: float = 1.0  # [m] rear bumper to rear axle
    max_accel: float = 3.0  # [m/s^2] actuator limit
    max_decel: float = 8.0  # [m/s^2] actuator limit (positive number)
    max_steering: float = 0.5  # [rad] front-wheel angle limit
    clear_ahead: float = 60.0  # [m] no HDV this close ahead of the leader at t = 0

    def __post_init__(self) -> None:
        check_int("platoon.size", self.size, 1, 8)
        check_int("platoon.lane", self.lane, 0, 4)  # below lanes_count: SimConfig checks
        check_range("platoon.speed", self.speed, 0.0, 45.0)
        check_range("platoon.length", self.length, 2.0, 20.0)  # before what depends on it
        check_range("platoon.spacing", self.spacing, self.length, 100.0, low_open=True)
        check_range("platoon.width", self.width, 1.0, 3.5)
        check_range("platoon.wheelbase", self.wheelbase, 1.0, self.length)
        check_range("platoon.rear_overhang", self.rear_overhang, 0.0, self.length - self.wheelbase)
        check_range("platoon.max_accel", self.max_accel, 0.0, 10.0, low_open=True)
        check_range("platoon.max_decel", self.max_decel, 0.0, 12.0, low_open=True)
        check_range("platoon.max_steering", self.max_steering, 0.0, 1.2, low_open=True)
        check_range("platoon.start_x", self.start_x, 0.0, None)
        check_range("platoon.clear_ahead", self.clear_ahead, 0.0, 2000.0)


@dataclass(frozen=True)
class HardBrakeConfig:
    """Case 2: the vehicle directly ahead of the leader brakes hard at a random time."""

    enabled: bool = False
    time_range: tuple[float, float] = (4.0, 10.0)  # [s] when the braking starts
    decel_range: tuple[float, float] = (5.0, 8.0)  # [m/s^2] deceleration drawn
    final_speed_range: tuple[float, float] = (0.0, 8.0)  # [m/s] speed it brakes down to
    gap: float = 30.0  # [m] bumper gap of that vehicle ahead of the leader at t = 0

    def __post_init__(self) -> None:
        check_bool_fields(self, "hard_brake.")
        check_pair("hard_brake.time_range", self.time_range, 0.0, 1000.0)
        check_pair("hard_brake.decel_range", self.decel_range, 0.5, 12.0)
        check_pair("hard_brake.final_speed_range", self.final_speed_range, 0.0, 40.0)
        check_range("hard_brake.gap", self.gap, 5.0, 200.0)


@dataclass(frozen=True)
class SimConfig:
    """Everything one episode needs."""

    scenario: str = CUSTOM  # a label: scenario_config(name) builds the scenario itself
    road: RoadConfig = field(default_factory=RoadConfig)
    traffic: TrafficConfig = field(default_factory=TrafficConfig)
    platoon: PlatoonConfig = field(default_factory=PlatoonConfig)
    hard_brake: HardBrakeConfig = field(default_factory=HardBrakeConfig)
    drivers: DriverModel = field(default_factory=DriverModel)
    # highway-env's default rate; below 2 Hz the drivers' explicit Euler steering loop is
    # unstable whatever its gains (see grdf.sim.drivers.steering_cascade).
    frequency: float = 15.0  # [Hz] simulation rate
    duration: float = 40.0  # [s] episode length
    stop_on_platoon_collision: bool = True  # end the episode at the platoon's first crash

    def __post_init__(self) -> None:
        check_bool_fields(self)
        if self.scenario not in (*SCENARIOS, CUSTOM):
            raise ConfigError("scenario", self.scenario, f"one of {', '.join(SCENARIOS)} "
                              f"(built by scenario_config), or {CUSTOM}")
        for name, cls in (("road", RoadConfig), ("traffic", TrafficConfig),
                          ("platoon", PlatoonConfig), ("hard_brake", HardBrakeConfig),
                          ("drivers", DriverModel)):
            check_instance(name, getattr(self, name), cls)
        check_range("frequency", self.frequency, 2.0, 200.0)
        check_range("duration", self.duration, 0.0, MAX_DURATION, low_open=True)
        if self.duration < 1.0 / self.frequency:  # round(duration * frequency) would be 0 steps
            raise ConfigError("duration", self.duration, f"at least one simulation step, "
                              f"1 / frequency = {1.0 / self.frequency:g} s (up to {MAX_DURATION:g} s)")
        if len(self.traffic.lanes) != self.road.lanes_count:
            raise ConfigError("traffic.lanes", len(self.traffic.lanes),
                              f"exactly lanes_count={self.road.lanes_count} entries")
        if self.platoon.lane >= self.road.lanes_count:
            raise ConfigError("platoon.lane", self.platoon.lane,
                              f"an integer in [0, {self.road.lanes_count - 1}]")
        hb_top = self.hard_brake.final_speed_range[1]
        if self.hard_brake.enabled and hb_top > self.platoon.speed:  # it must brake, not speed up
            raise ConfigError("hard_brake.final_speed_range", self.hard_brake.final_speed_range,
                              f"speeds in [0, platoon.speed = {self.platoon.speed:g}] m/s")
        if self.traffic.capacity < self.platoon.size + 1:
            raise ConfigError("capacity", self.traffic.capacity, ">= platoon.size + 1")
        b_max = self.drivers.emergency_decel
        for s in self.traffic.styles:  # nobody counts on a follower braking beyond b_max
            for name in ("max_braking_imposed", "forced_decel"):
                if getattr(s, name) > b_max:
                    raise ConfigError(f"{s.name}.{name}", getattr(s, name),
                                      f"at most drivers.emergency_decel = {b_max:g} m/s^2")

    @property
    def dt(self) -> float:
        """[s] simulation step."""
        return 1.0 / self.frequency

    @property
    def steps(self) -> int:
        """Number of simulation steps in an episode."""
        return int(round(self.duration * self.frequency))

    def to_dict(self) -> dict[str, Any]:
        """The resolved configuration as plain JSON-able data."""
        return dataclasses.asdict(self)

    def to_json(self) -> str:
        """The resolved configuration as JSON text."""
        return json.dumps(self.to_dict(), indent=2, sort_keys=True)
