"""The README's scenario figures: cut-in pressure and the reference controller's
collision rates, over seeds 0-99 (episodes run in SimulatorBatch batches).

    python benchmarks/scenario_figures.py [--seeds 100] [--batch 20]
"""

from __future__ import annotations

import argparse

from tqdm import tqdm

from grdf.sim.batch import SimulatorBatch
from grdf.sim.episode import EpisodeLog, run_batch, summarise
from grdf.sim.reference import ReferenceController
from grdf.sim.scenarios import scenario_config


def run_seeds(scenario: str, seeds: int, batch: int) -> list[EpisodeLog]:
    """Logs of the reference controller on seeds 0 .. seeds-1."""
    cfg = scenario_config(scenario)
    logs: list[EpisodeLog] = []
    with tqdm(total=seeds, desc=scenario, unit="episode") as bar:
        for start in range(0, seeds, batch):
            chunk = list(range(start, min(start + batch, seeds)))
            logs += run_batch(SimulatorBatch(cfg, len(chunk)),
                              [ReferenceController() for _ in chunk], chunk)
            bar.update(len(chunk))
    return logs


def main(argv: list[str] | None = None) -> None:
    """Print the scenario figures table."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=100)
    ap.add_argument("--batch", type=int, default=20, help="episodes per SimulatorBatch")
    args = ap.parse_args(argv)
    n = args.seeds
    cut = run_seeds("cut-in", n, args.batch)
    events = [[e for e in log.events if e.kind == "cut_in"] for log in cut]
    share = sum(bool(ev) for ev in events) / n
    total = sum(len(ev) for ev in events)
    between = sum(e.detail.startswith("between") for ev in events for e in ev)
    crash_cut = sum(summarise(log)["platoon_collisions"] > 0 for log in cut) / n
    hb = run_seeds("hard-brake", n, args.batch)
    crash_hb = sum(summarise(log)["platoon_collisions"] > 0 for log in hb) / n
    print(f"\nseeds 0-{n - 1}, reference controller")
    print("| scenario | figure | value |\n|---|---|---|")
    print(f"| cut-in | share of episodes with a cut-in | {share:.2f}; {total} cut-ins, "
          f"{between} of them between members |")
    print(f"| cut-in | platoon collision rate | {crash_cut:.2f} |")
    print(f"| hard-brake | platoon collision rate | {crash_hb:.2f} |")


if __name__ == "__main__":
    main()
