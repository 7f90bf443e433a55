"""Fuzz the simulator at scale: random valid configurations x short episodes.

Every episode draws its configuration from its own seed (grdf.sim.fuzz.random_draw) and
must keep the simulator's invariants (no exception, nothing non-finite, no live vehicle
off the road or turned beyond pi/2).  Prints the count and every finding with the line
that reproduces it.

    python benchmarks/fuzz.py [--episodes 10000] [--workers 2] [--first-seed 0]
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import time
from collections import Counter

import numpy as np

from grdf.sim.fuzz import check_episode, config_from_draw, describe, random_draw


def one(seed: int) -> tuple[int, list[str], str]:
    """(seed, findings, configuration) of the episode drawn from ``seed``."""
    draw = random_draw(np.random.default_rng(seed))
    return seed, check_episode(config_from_draw(draw), seed), describe(draw)


def main(argv: list[str] | None = None) -> None:
    """Run the episodes and print the findings."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--episodes", type=int, default=10_000)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--first-seed", type=int, default=0)
    args = ap.parse_args(argv)
    if args.episodes < 1 or args.workers < 1 or args.first_seed < 0:
        ap.error("--episodes and --workers must be >= 1, --first-seed >= 0")
    seeds = range(args.first_seed, args.first_seed + args.episodes)
    t0 = time.perf_counter()
    with mp.get_context("spawn").Pool(args.workers) as pool:
        results = pool.map(one, seeds, chunksize=16)
    bad = [(s, f, d) for s, f, d in results if f]
    print(f"{len(results)} random configurations (seeds {seeds.start}-{seeds.stop - 1}) in "
          f"{time.perf_counter() - t0:.0f} s: {len(bad)} with a finding")
    kinds = Counter(f[0].split(":")[1 if f[0].startswith("t =") else 0].strip().split(" ")[0]
                    for _, f, _ in bad)
    for kind, n in kinds.most_common():
        print(f"  {n:5d}  {kind}")
    for s, f, d in bad[:20]:
        print(f"seed {s}: {'; '.join(f)}\n  {d}")


if __name__ == "__main__":
    main()
