"""How long ``grdf evaluate`` takes for the issue's comparison (100 episodes per method).

    python benchmarks/evaluate_time.py [--episodes 100] [--workers 2] [--out runs/bench-eval]

Runs, for each scenario, ``grdf evaluate --scenario S --method siplc,suplc,keep-lane``
into a fresh directory and prints the wall time and episodes per second; the target is
under 5 minutes per scenario on 2 cores.
"""

from __future__ import annotations

import argparse
import shutil
import time
from pathlib import Path

from grdf.cli import main as grdf_main


def main(argv: list[str] | None = None) -> None:
    """Time both scenario evaluations."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--episodes", type=int, default=100)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--methods", default="siplc,suplc,keep-lane")
    ap.add_argument("--out", default="runs/bench-eval")
    args = ap.parse_args(argv)
    rows = []
    for scenario in ("cut-in", "hard-brake"):
        out = Path(args.out) / scenario
        shutil.rmtree(out, ignore_errors=True)
        t0 = time.perf_counter()
        grdf_main(["evaluate", "--scenario", scenario, "--method", args.methods,
                   "--episodes", str(args.episodes), "--workers", str(args.workers),
                   "--out", str(out)])
        dt = time.perf_counter() - t0
        n = args.episodes * len(args.methods.split(","))
        rows.append((scenario, n, dt))
    print(f"\n{'scenario':12s} {'episodes':>9s} {'wall [s]':>9s} {'ep/s':>6s}  (target < 300 s)")
    for scenario, n, dt in rows:
        print(f"{scenario:12s} {n:9d} {dt:9.1f} {n / dt:6.2f}")


if __name__ == "__main__":
    main()
