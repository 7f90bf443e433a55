"""Benchmark of the coalition-game lower layer: profits + solve, enumeration against the MILP.

Random roads from :func:`grdf.game.scene.random_scene` (seeded): an n-CAV platoon in the
middle lane of a 3-lane road with ``--others`` HDVs around it, and a random configuration.
Two regimes: ``free`` (``--free-others`` HDVs, default 0: almost every one of the 3^n joint
actions is feasible, the worst case for the game's size) and ``traffic`` (``--others``
HDVs: pruning removes most lane changes).  Each scene is timed ``--reps`` times per
operation; the table shows median and 99th percentile in microseconds of

* rows      : feasible joint actions after pruning (median)
* table     : prediction + pruning + profits (``game_table``), from the leader's view
* enum      : the enumeration solver on that table (``solve_enumeration``)
* milp      : the HiGHS programme on the same table (``solve_milp``)
* decide    : the whole ``GameLowerLayer.decide`` (channel, view, table, solve, references)
* milp/enum : solver against solver on the same tables (median ratio)

and, per regime, the whole decision of GRDF-GT (PDI formation term, merging configuration)
and of RRL's rules at n = 3.  Targets (issue 10): decide <= 1 ms median at n = 3,
milp/enum >= 20 at n = 3.  The two solvers' totals are compared on every table
(``mismatch``: tables where they differ).

Usage: grdf bench game [--sizes 2 3 4 5 6 8] [--scenes 40] [--reps 5] [--others 16]
(or python -m grdf.bench.game with the same options)
"""

from __future__ import annotations

import argparse

import numpy as np

from grdf.bench.timing import time_us
from grdf.errors import check_range
from grdf.game.configurations import configuration_from_index, n_configurations
from grdf.game.lower_layer import GameLowerLayer, game_params_for, game_table, make_lower_layer
from grdf.game.scene import random_scene
from grdf.game.solvers import solve_enumeration, solve_milp
from grdf.sim.config import SimConfig
from grdf.sim.interface import ControlInput

CFG = SimConfig()


def _ready(layer: object, inp: ControlInput) -> None:
    """Reset a lower layer on a scene and send the scene's messages."""
    layer.reset(inp, np.random.default_rng(0))  # type: ignore[attr-defined]
    layer.observe(inp)  # type: ignore[attr-defined]


def time_scene(inp: ControlInput, c: int, reps: int, milp: bool) -> dict[str, list[float]]:
    """Timings [us] of every operation on one scene and configuration ``c``."""
    n = int(inp.platoon.size)
    params = game_params_for(CFG)
    layer = GameLowerLayer(params)
    _ready(layer, inp)
    view = layer.inbox.view(inp, configuration_from_index(n, c))
    g = game_table(view, c, params)
    codes, u, groups = g.pruning.codes, g.table.profits, g.wanted
    key = g.new_change.sum(axis=1)
    out = {
        "rows": [float(codes.shape[0])],
        "table": time_us(lambda: game_table(view, c, params), reps),
        "enum": time_us(lambda: solve_enumeration(codes, u, groups, key, check=False), reps),
        "decide": time_us(lambda: layer.decide(inp, c), reps),
    }
    if milp:
        out["milp"] = time_us(lambda: solve_milp(codes, u, groups), max(1, reps // 2))
        e, m = solve_enumeration(codes, u, groups, key), solve_milp(codes, u, groups)
        out["mismatch"] = [float(abs(e.total - m.total) > 1e-6)]
    return out


def bench_size(n: int, scenes: int, reps: int, n_others: int, seed: int,
               milp: bool) -> dict[str, list[float]]:
    """Timings [us] of every operation over ``scenes`` random scenes of an n-CAV platoon."""
    rng = np.random.default_rng([seed, n, n_others])
    acc: dict[str, list[float]] = {"mismatch": []}
    for _ in range(scenes):
        inp = random_scene(rng, n, n_others)
        c = int(rng.integers(n_configurations(n)))
        for k, v in time_scene(inp, c, reps, milp).items():
            acc.setdefault(k, []).extend(v)
    return acc


def time_kinds(inp: ControlInput, reps: int) -> dict[str, list[float]]:
    """Whole-decision timings [us] of the three lower layers on one scene, configuration 0."""
    out = {}
    for kind in ("grdf", "grdf-gt", "rrl"):
        layer = make_lower_layer(kind, CFG)
        _ready(layer, inp)
        out[kind] = time_us(lambda: layer.decide(inp, 0), reps)  # noqa: B023 (used at once)
    return out


def bench_kinds(scenes: int, reps: int, n_others: int, seed: int) -> dict[str, list[float]]:
    """Whole-decision timings [us] of GRDF (J_tr), GRDF-GT (PDI) and RRL at n = 3, merging."""
    rng = np.random.default_rng([seed, 99, n_others])
    acc: dict[str, list[float]] = {}
    for _ in range(scenes):
        for kind, v in time_kinds(random_scene(rng, 3, n_others, spread=0.5), reps).items():
            acc.setdefault(kind, []).extend(v)
    return acc


def _stat(v: list[float]) -> str:
    """'median / p99' of a list of timings."""
    return f"{np.median(v):8.0f} {np.percentile(v, 99):7.0f}"


def _print_regime(name: str, sizes: list[int], args: argparse.Namespace, n_others: int) -> None:
    """One table: every size in one regime."""
    print(f"\n{name}: {n_others} HDVs, {args.scenes} scenes x {args.reps} reps "
          "(median p99, microseconds)")
    hdr = (f"{'n':>3} {'3^n':>5} {'rows':>6} {'table':>16} {'enum':>16} {'milp':>16}"
           f" {'decide':>16} {'milp/enum':>10} {'mismatch':>9}")
    print(hdr + "\n" + "-" * len(hdr))
    for n in sizes:
        milp = n <= args.milp_max
        r = bench_size(n, args.scenes, args.reps, n_others, args.seed, milp)
        ratio = np.median(r["milp"]) / np.median(r["enum"]) if milp else float("nan")
        milp_s = _stat(r["milp"]) if milp else f"{'-':>16}"
        print(f"{n:>3} {3**n:>5} {np.median(r['rows']):>6.0f} {_stat(r['table'])} "
              f"{_stat(r['enum'])} {milp_s} {_stat(r['decide'])} {ratio:>10.1f}"
              f" {int(sum(r['mismatch'])):>9}")
    k = bench_kinds(args.scenes, args.reps, n_others, args.seed)
    print("    n = 3, configuration (0,1,2) on split roads, whole decision: "
          + ", ".join(f"{kind} {np.median(v):.0f} us (p99 {np.percentile(v, 99):.0f})"
                      for kind, v in k.items()))


DESCRIPTION = __doc__


def add_arguments(ap: argparse.ArgumentParser) -> None:
    """The benchmark's options (checked again in :func:`run`)."""
    ap.add_argument("--sizes", type=int, nargs="+", default=[2, 3, 4, 5, 6, 8],
                    help="[-] platoon sizes, each in 1..8")
    ap.add_argument("--scenes", type=int, default=40,
                    help="[-] random scenes per size and regime, 1..100000")
    ap.add_argument("--reps", type=int, default=5,
                    help="[-] timed calls per scene and operation, 1..1000")
    ap.add_argument("--others", type=int, default=16, help="[-] HDVs in the traffic regime, 0..200")
    ap.add_argument("--free-others", type=int, default=0,
                    help="[-] HDVs in the free regime, 0..200")
    ap.add_argument("--milp-max", type=int, default=8, help="[-] largest n timed with the MILP")
    ap.add_argument("--seed", type=int, default=0, help="[-] scene generator seed")


def run(args: argparse.Namespace) -> None:
    """Run the benchmark and print the tables."""
    for n in args.sizes:
        check_range("sizes", n, 1, 8)
    check_range("scenes", args.scenes, 1, 100_000)
    check_range("reps", args.reps, 1, 1000)
    check_range("others", args.others, 0, 200)
    check_range("free_others", args.free_others, 0, 200)
    print("coalition-game lower layer (grdf.game): GRDF decision = prediction + pruning + "
          "profits + equilibrium")
    _print_regime("free", args.sizes, args, args.free_others)
    _print_regime("traffic", args.sizes, args, args.others)


def main(argv: list[str] | None = None) -> None:
    """Run the benchmark from its own command line (``python -m grdf.bench.game``)."""
    ap = argparse.ArgumentParser(description=DESCRIPTION,
                                 formatter_class=argparse.RawTextHelpFormatter)
    add_arguments(ap)
    run(ap.parse_args(argv))


if __name__ == "__main__":
    main()
