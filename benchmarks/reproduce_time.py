"""How long ``grdf reproduce`` takes: the issue's target is 10 minutes on this 2-core machine
for 100 episodes x 6 methods x 2 cases.

    python benchmarks/reproduce_time.py [--episodes 100] [--workers 2] [--out runs/bench-reproduce]

Runs ``grdf reproduce`` into a fresh directory and prints the wall time, the episodes that
ran (only the methods that exist run; the others are missing) and the time per episode, and
what 1200 episodes would take at that rate.  It also prints the CPU time of this process
and its (finished) worker processes: on a machine shared with other jobs the wall time
grows with the load, CPU time / workers is what an idle machine would need.
"""

from __future__ import annotations

import argparse
import resource
import shutil
import time
from pathlib import Path

from grdf.cli import main as grdf_main

TARGET = 600.0  # [s] the budget for 100 episodes x 6 methods x 2 cases
FULL = 100 * 6 * 2  # [-] episodes of that budget


def cpu_seconds() -> float:
    """User + system CPU seconds of this process and its finished children."""
    own, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def main(argv: list[str] | None = None) -> None:
    """Time one fresh ``grdf reproduce`` run."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--episodes", type=int, default=100)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", default="runs/bench-reproduce")
    args = ap.parse_args(argv)
    out = Path(args.out)
    shutil.rmtree(out, ignore_errors=True)
    t0, c0 = time.perf_counter(), cpu_seconds()
    code = grdf_main(["reproduce", "--episodes", str(args.episodes), "--workers",
                      str(args.workers), "--out", str(out), "--quiet"])
    wall, cpu = time.perf_counter() - t0, cpu_seconds() - c0
    if code != 0:
        raise SystemExit(code)
    n = sum(len((out / s / "episodes.jsonl").read_text().splitlines())
            for s in ("cut-in", "hard-brake"))
    print(f"\ngrdf reproduce --episodes {args.episodes} --workers {args.workers}: {wall:.0f} s "
          f"wall for {n} episodes ({wall / n:.2f} s per episode, report and figures included)")
    print(f"at this rate {FULL} episodes (100 x 6 methods x 2 cases) take {wall / n * FULL:.0f} s "
          f"(target <= {TARGET:.0f} s; methods not built yet may be slower or faster)")
    idle = cpu / args.workers
    print(f"CPU time {cpu:.0f} s ({cpu / n:.2f} s per episode): on an idle machine about "
          f"{idle:.0f} s wall, {idle / n * FULL:.0f} s for {FULL} episodes")


if __name__ == "__main__":
    main()
