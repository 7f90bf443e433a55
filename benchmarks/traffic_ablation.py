"""One driver-model fix off at a time: what each does to the traffic (docs/calibration.md).

Runs the traffic measurement of ``grdf bench traffic`` (grdf.sim.measure.measure_traffic,
reference controller, every episode to its full duration) on seeds 0..N-1 of a scenario
with the default DriverModel and with each of its extensions switched back to
highway-env's behaviour, and prints HDV-HDV collisions per episode (by manoeuvre), crashed
cars near the platoon, the HDV speed near the platoon over the desired speed and the
cut-in pressure.

    python benchmarks/traffic_ablation.py [--scenario cut-in] [--seeds 30] [--batch 10]
"""

from __future__ import annotations

import dataclasses
from collections import Counter
from typing import Any

import numpy as np

from grdf.cliargs import Parser, integer
from grdf.sim.config import SCENARIOS, DriverModel, SimConfig
from grdf.sim.measure import measure_traffic, pooled
from grdf.sim.scenarios import scenario_config

HE = DriverModel.highway_env()
VARIANTS: dict[str, dict[str, Any]] = {
    "default": {},
    "no blinker": {"blinker": False},
    "no gap acceptance": {"gap_acceptance": False},
    "no settling": {"settle_offset": HE.settle_offset},
    "heading up to pi/4": {"max_heading": HE.max_heading},
    "wrecks stay (a = -v)": {"wreck_clear_time": HE.wreck_clear_time, "wreck_skid": False},
}
# highway-env's model except its 6 m/s^2 braking clip (the styles' forced decelerations of
# 8 m/s^2 may not exceed the braking limit: SimConfig refuses them).
VARIANTS["all five off"] = {k: v for changes in list(VARIANTS.values()) for k, v in changes.items()}


def variant(cfg: SimConfig, changes: dict[str, Any]) -> SimConfig:
    """``cfg`` with the driver model's fields ``changes`` replaced."""
    return dataclasses.replace(cfg, drivers=dataclasses.replace(cfg.drivers, **changes))


def main(argv: list[str] | None = None) -> None:
    """Print one row per variant."""
    ap = Parser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", choices=SCENARIOS, default="cut-in", help="scenario")
    ap.add_argument("--seeds", type=integer(1, 10_000), default=30, help="[-] seeds 0..N-1")
    ap.add_argument("--batch", type=integer(1, 256), default=10,
                    help="[-] episodes per SimulatorBatch")
    args = ap.parse_args(argv)
    base = scenario_config(args.scenario)
    print(f"{args.scenario}, seeds 0-{args.seeds - 1}, reference controller, 40 s episodes")
    print("| driver model | HDV-HDV collisions / episode | by manoeuvre | crashed cars within "
          "100 m | HDV speed near / desired | cut-in pressure |\n|---|---|---|---|---|---|")
    for name, changes in VARIANTS.items():
        recs = measure_traffic(variant(base, changes), range(args.seeds), batch=args.batch)
        crashes = [len(r["hdv_crashes"]) for r in recs]
        kinds = Counter(m for r in recs for m in r["hdv_crashes"])
        ratio = pooled(recs, "near_all") / pooled(recs, "desired_near")
        print(f"| {name} | {np.mean(crashes):.2f} | "
              f"{', '.join(f'{k} {v}' for k, v in kinds.most_common()) or '-'} | "
              f"{np.mean([r['wrecks_near'] for r in recs]):.2f} | {ratio:.2f} | "
              f"{np.mean([r['cut_ins'] > 0 for r in recs]):.2f} |", flush=True)


if __name__ == "__main__":
    main()
