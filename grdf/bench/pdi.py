"""Benchmark of the PDI solvers: Dijkstra (heap / scipy) against the 0-1 programme (HiGHS).

Random layouts from a seeded Generator: an n-vehicle platoon (n = 3, 5, 8 by default) around
the middle lane of a 3-lane road (each member changes lane with probability 0.3, spacing
8-15 m) and 40 surrounding vehicles spread over +-150 m around it.  Every layout is timed
``--reps`` times per operation; the table shows medians in microseconds of

* build      : build_pdi_graph (node fill + edges + CSR row pointers)
* dij-heap   : pdi_dijkstra(graph) (default backend, pure-Python heap, early stop)
* +csr       : building the scipy CSR matrix (lazy, only the scipy backend needs it)
* dij-scipy  : pdi_dijkstra(graph, 'scipy') (scipy.sparse.csgraph.dijkstra, CSR prebuilt)
* milp       : pdi_milp(graph) (Eq. 28-29 via scipy.optimize.milp / HiGHS)
* build+dij  : compute_pdi(..., method='dijkstra') end to end
* milp/heap  : solver against solver on the same graph
* (b+milp)/(b+dij) : end to end, graph building included on both sides

Usage: python benchmarks/pdi.py [--sizes 3 5 8] [--layouts 200] [--reps 5] [--literal]
"""

from __future__ import annotations

import argparse

import numpy as np

from grdf.bench import standalone
from grdf.bench.timing import time_us
from grdf.cliargs import Distinct, integer, seed
from grdf.pdi import PDIGraph, PDIParams, build_pdi_graph, compute_pdi, pdi_dijkstra, pdi_milp

LANES = 3
LANE_WIDTH = 4.0


def random_layout(
    rng: np.random.Generator, n: int, n_others: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """One random platoon + background layout (platoon order: leader first)."""
    px = 500.0 - np.concatenate([[0.0], np.cumsum(rng.uniform(8.0, 15.0, n - 1))])
    lane = np.where(rng.random(n) < 0.3, rng.integers(0, LANES, n), 1)
    py = lane * LANE_WIDTH + rng.normal(0.0, 0.3, n)
    ox = rng.uniform(px[-1] - 150.0, px[0] + 150.0, n_others)
    oy = rng.integers(0, LANES, n_others) * LANE_WIDTH + rng.normal(0.0, 0.3, n_others)
    return px, py, ox, oy


def time_layout(
    px: np.ndarray, py: np.ndarray, ox: np.ndarray, oy: np.ndarray, reps: int, params: PDIParams
) -> tuple[dict[str, list[float]], PDIGraph]:
    """Timings [us] of every operation on one layout, and its graph."""

    def build() -> PDIGraph:
        return build_pdi_graph(px, py, ox, oy, LANES, LANE_WIDTH, params)

    g = build()
    t = {
        "build": time_us(build, reps),
        "heap": time_us(lambda: pdi_dijkstra(g), reps),
        "csr": time_us(lambda: build().csr, reps),
    }
    t["csr"] = [c - b for c, b in zip(t["csr"], t["build"], strict=True)]
    _ = g.csr  # built once; the scipy timing below is the solve alone
    t["scipy"] = time_us(lambda: pdi_dijkstra(g, "scipy"), reps)
    t["milp"] = time_us(lambda: pdi_milp(g), max(1, reps // 2))
    t["total"] = time_us(
        lambda: compute_pdi(px, py, ox, oy, LANES, LANE_WIDTH, params, "dijkstra"), reps
    )
    return t, g


def bench(
    n: int, layouts: int, reps: int, n_others: int, seed: int, params: PDIParams
) -> dict[str, float]:
    """Median timings [us] and graph sizes for platoon size ``n``."""
    rng = np.random.default_rng(seed + n)
    acc: dict[str, list[float]] = {}
    nodes, edges, mismatch = [], [], 0
    for _ in range(layouts):
        px, py, ox, oy = random_layout(rng, n, n_others)
        t, g = time_layout(px, py, ox, oy, reps, params)
        for k, v in t.items():
            acc.setdefault(k, []).extend(v)
        nodes.append(g.n_nodes)
        edges.append(g.n_edges)
        a, b = pdi_dijkstra(g).value, pdi_milp(g).value
        if not (a == b or abs(a - b) <= 1e-9):
            mismatch += 1
    med = {k: float(np.median(v)) for k, v in acc.items()}
    med["nodes"] = float(np.median(nodes))
    med["edges"] = float(np.median(edges))
    med["mismatch"] = float(mismatch)
    return med


DESCRIPTION = __doc__


def add_arguments(ap: argparse.ArgumentParser) -> None:
    """The benchmark's options."""
    ap.add_argument("--sizes", type=integer(1, 10), nargs="+", action=Distinct, default=[3, 5, 8],
                    help="[-] platoon sizes, each in 1..10")
    ap.add_argument("--layouts", type=integer(1, 100_000), default=200,
                    help="[-] random layouts per size, 1..100000")
    ap.add_argument("--reps", type=integer(1, 1000), default=5,
                    help="[-] timed calls per layout and operation, 1..1000")
    ap.add_argument("--others", type=integer(0, 500), default=40,
                    help="[-] surrounding vehicles, 0..500")
    ap.add_argument("--seed", type=seed, default=0, help="[-] layout generator seed")
    ap.add_argument("--literal", action="store_true", help="paper-literal start->end path")


def main(argv: list[str] | None = None) -> None:
    """Run the benchmark from its own command line."""
    standalone(__name__, argv)


def run(args: argparse.Namespace) -> None:
    """Run the benchmark and print the table."""
    params = PDIParams(through_members=not args.literal)

    print(
        f"PDI benchmark: {LANES} lanes, {args.others} surrounding vehicles, "
        f"{args.layouts} layouts x {args.reps} reps, through_members={params.through_members}"
    )
    hdr = (
        f"{'n':>3} {'nodes':>6} {'edges':>6} {'build':>8} {'dij-heap':>9} {'+csr':>6}"
        f" {'dij-scipy':>10} {'milp':>8} {'build+dij':>10} {'milp/heap':>10}"
        f" {'(b+milp)/(b+dij)':>17} {'mismatch':>9}"
    )
    print(hdr + "\n" + "-" * len(hdr) + "   (medians, microseconds)")
    for n in args.sizes:
        r = bench(n, args.layouts, args.reps, args.others, args.seed, params)
        ratio_total = (r["build"] + r["milp"]) / r["total"]
        print(
            f"{n:>3} {r['nodes']:>6.0f} {r['edges']:>6.0f} {r['build']:>8.1f} {r['heap']:>9.1f}"
            f" {r['csr']:>6.1f} {r['scipy']:>10.1f} {r['milp']:>8.0f} {r['total']:>10.1f}"
            f" {r['milp'] / r['heap']:>10.0f} {ratio_total:>17.1f} {r['mismatch']:>9.0f}"
        )


if __name__ == "__main__":
    main()
