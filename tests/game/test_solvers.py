"""The two equilibrium solvers against an independent brute force over coalitions and deviations."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from grdf.errors import ConfigError
from grdf.game import configuration_from_index, n_configurations
from grdf.game.solvers import (
    TOL,
    equilibrium_mask,
    joint_actions,
    solve_enumeration,
    solve_milp,
)


def brute_force(codes: np.ndarray, profits: np.ndarray, groups) -> tuple[list[int], list[float]]:
    """Equilibrium rows and totals by looping over every row, coalition and deviation."""
    table = {tuple(int(a) for a in c): u for c, u in zip(codes, profits)}
    equilibria = []
    for r, (c, u) in enumerate(zip(codes, profits)):
        stable = True
        for grp in groups:
            own = sum(u[i] for i in grp)
            for dev in itertools.product(range(3), repeat=len(grp)):
                alt = list(int(a) for a in c)
                for i, a in zip(grp, dev):
                    alt[i] = a
                alt_u = table.get(tuple(alt))
                if alt_u is not None and sum(alt_u[i] for i in grp) > own + TOL:
                    stable = False
        if stable:
            equilibria.append(r)
    return equilibria, [float(profits[r].sum()) for r in equilibria]


def random_table(seed: int, n: int, density: float, grid: bool):
    """A random feasible subset of the 3^n joint actions with random profits."""
    rng = np.random.default_rng(seed)
    codes = joint_actions(n)
    keep = rng.random(size=len(codes)) < density
    keep[rng.integers(codes.shape[0])] = True
    codes = codes[keep]
    if grid:  # multiples of 1/4 in [-2, 2]: many exact ties
        profits = rng.integers(-8, 9, size=codes.shape) / 4.0
    else:
        profits = rng.normal(0.0, 1.0, size=codes.shape)
    return codes, profits


@settings(max_examples=250, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), n=st.integers(2, 5), cfg=st.integers(0, 15),
       density=st.sampled_from([0.2, 0.5, 0.8, 1.0]), grid=st.booleans())
def test_enumeration_and_milp_agree_with_brute_force(seed, n, cfg, density, grid) -> None:
    groups = configuration_from_index(n, cfg % n_configurations(n))
    codes, profits = random_table(seed, n, density, grid)
    eq, totals = brute_force(codes, profits, groups)
    mask = equilibrium_mask(codes, profits, groups)
    assert sorted(np.flatnonzero(mask).tolist()) == eq
    enum = solve_enumeration(codes, profits, groups)
    milp = solve_milp(codes, profits, groups)
    assert enum.equilibrium == milp.equilibrium == bool(eq)
    assert enum.n_equilibria == len(eq)
    if eq:
        best = max(totals)
        assert enum.row in eq and milp.row in eq
        assert enum.total == pytest.approx(best, abs=1e-9)
        assert milp.total == pytest.approx(best, abs=1e-9)
    else:  # no equilibrium: the highest total of all rows
        best = float(profits.sum(axis=1).max())
        assert enum.total == pytest.approx(best, abs=1e-9)
        assert milp.total == pytest.approx(best, abs=1e-9)
    if not grid:  # no ties: the same joint action
        assert enum.row == milp.row


def test_tie_key_prefers_smaller_key_then_earlier_row() -> None:
    codes = joint_actions(2)
    profits = np.zeros((9, 2))  # every row an equilibrium, all tied
    key = np.array([3, 2, 1, 2, 1, 1, 0, 5, 0], dtype=float)
    assert solve_enumeration(codes, profits, ((0,), (1,)), key).row == 6
    assert solve_enumeration(codes, profits, ((0,), (1,))).row == 0


def test_matching_pennies_has_no_equilibrium_and_is_flagged() -> None:
    # two singleton coalitions with actions {0, 1}: player 0 wants to match, player 1 not
    codes = np.array([[0, 0], [1, 0], [0, 1], [1, 1]])
    u0 = np.array([1.0, -1.0, -1.0, 1.0])
    profits = np.stack([u0, -u0 + np.array([0.0, 0.0, 0.0, 0.5])], axis=1)
    for sol in (solve_enumeration(codes, profits, ((0,), (1,))),
                solve_milp(codes, profits, ((0,), (1,)))):
        assert not sol.equilibrium
        assert sol.row == 3 and sol.total == pytest.approx(0.5)  # 1 - 1 + 0.5
    # the grand coalition always has an equilibrium: its best row
    sol = solve_enumeration(codes, profits, ((0, 1),))
    assert sol.equilibrium and sol.row == 3


def test_bad_tables_are_rejected() -> None:
    codes = joint_actions(2)
    with pytest.raises(ConfigError, match="groups"):
        solve_enumeration(codes, np.zeros((9, 2)), ((0,),))
    with pytest.raises(ConfigError, match="profits"):
        solve_enumeration(codes, np.full((9, 2), np.nan), ((0, 1),))
    with pytest.raises(ConfigError, match="codes"):
        solve_enumeration(np.vstack([codes, codes[:1]]), np.zeros((10, 2)), ((0, 1),))
    with pytest.raises(ConfigError, match="n="):
        joint_actions(9)


@settings(max_examples=200, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), n=st.integers(1, 5), cfg=st.integers(0, 15),
       density=st.sampled_from([0.05, 0.2, 0.5, 1.0]), grid=st.booleans(), keyed=st.booleans())
def test_scalar_and_array_enumeration_are_the_same(seed, n, cfg, density, grid, keyed) -> None:
    """Small tables go through Python scalars, large ones through arrays: same solution."""
    import grdf.game.solvers as solvers

    groups = configuration_from_index(n, cfg % n_configurations(n))
    codes, profits = random_table(seed, n, density, grid)
    key = np.random.default_rng(seed).integers(0, 3, codes.shape[0]).astype(float) if keyed else None
    old = solvers.SMALL_TABLE
    try:
        solvers.SMALL_TABLE = 10**6
        small = solve_enumeration(codes, profits, groups, key)
        solvers.SMALL_TABLE = 0
        large = solve_enumeration(codes, profits, groups, key)
    finally:
        solvers.SMALL_TABLE = old
    assert small == large


def stable_rows_by_deviation(codes: np.ndarray, profits: np.ndarray, groups) -> list[int]:
    """Rows no coalition can improve on: for each row and coalition, scan every other row
    that agrees with it outside the coalition (a deviation) and compare the sums."""
    rows = [tuple(int(a) for a in c) for c in codes]
    stable = []
    for r, c in enumerate(rows):
        ok = True
        for grp in groups:
            own = float(sum(profits[r, i] for i in grp))
            outside = [i for i in range(len(c)) if i not in grp]
            for q, d in enumerate(rows):
                if all(d[i] == c[i] for i in outside) and float(sum(profits[q, i] for i in grp)) > own + TOL:
                    ok = False
        if ok:
            stable.append(r)
    return stable


def check_milp_against_enumeration_and_row_scan(seed: int, n: int, cfg: int, density: float,
                                                grid: bool) -> None:
    """The linear-size MILP: same equilibrium flag and total as the enumeration, a stable row."""
    groups = configuration_from_index(n, cfg % n_configurations(n))
    codes, profits = random_table(seed, n, density, grid)
    stable = stable_rows_by_deviation(codes, profits, groups)
    enum = solve_enumeration(codes, profits, groups)
    milp = solve_milp(codes, profits, groups)
    assert milp.equilibrium == enum.equilibrium == bool(stable)
    assert milp.total == pytest.approx(enum.total, abs=1e-9)
    if stable:
        assert milp.row in stable
        assert milp.total == pytest.approx(max(float(profits[r].sum()) for r in stable), abs=1e-9)


TABLES = dict(seed=st.integers(0, 2**31 - 1), n=st.integers(1, 6), cfg=st.integers(0, 202),
              density=st.sampled_from([0.1, 0.3, 0.7, 1.0]), grid=st.booleans())


@settings(max_examples=40, deadline=None)
@given(**TABLES)
def test_milp_matches_enumeration_and_a_row_scan(seed, n, cfg, density, grid) -> None:
    """40 random tables in the default suite (the row scan is quadratic in the rows)."""
    check_milp_against_enumeration_and_row_scan(seed, n, cfg, density, grid)


@pytest.mark.slow
@settings(max_examples=400, deadline=None)
@given(**TABLES)
def test_milp_matches_enumeration_and_a_row_scan_on_many_tables(seed, n, cfg, density,
                                                                grid) -> None:
    """The same on 400 tables."""
    check_milp_against_enumeration_and_row_scan(seed, n, cfg, density, grid)


def test_milp_solves_eight_cavs_in_one_coalition() -> None:
    """3^8 joint actions in one coalition: the stability rows are linear in the table size
    (the old dense (3^k)^2 blocks made HiGHS fail), and the MILP picks the enumeration's row.
    (Its speed is measured by ``grdf bench game``, not here.)"""
    codes = joint_actions(8)
    rng = np.random.default_rng(0)
    for groups in (((0, 1, 2, 3, 4, 5, 6, 7),), ((0, 1, 2, 3), (4, 5, 6, 7))):
        profits = rng.normal(size=codes.shape)
        milp = solve_milp(codes, profits, groups)
        enum = solve_enumeration(codes, profits, groups)
        assert (milp.row, milp.equilibrium) == (enum.row, enum.equilibrium)


def test_stability_rows_equal_the_worst_deviation_coefficient() -> None:
    """Each coalition's coefficient is the smallest V_S(a) - V_S(a') over the deviations a'
    of row a (the old dense formulation had one constraint per a'): bit for bit."""
    from grdf.game.solvers import _stability_rows, coalition_sums

    for seed in range(20):
        n = 1 + seed % 5
        groups = configuration_from_index(n, seed % n_configurations(n))
        codes, profits = random_table(seed, n, 0.6, seed % 2 == 0)
        sums = coalition_sums(profits, groups)
        got = _stability_rows(codes.astype(np.int64), sums, groups)
        for k, grp in enumerate(groups):
            outside = [i for i in range(n) if i not in grp]
            for a in range(codes.shape[0]):
                same = [q for q in range(codes.shape[0]) if (codes[q, outside] == codes[a, outside]).all()]
                assert got[k, a] == min(sums[a, k] - sums[q, k] for q in same)


@pytest.mark.parametrize(("call", "field"), [
    (lambda c, p, g: solve_enumeration(c, p, g, tol=float("nan")), "tol"),
    (lambda c, p, g: solve_enumeration(c, p, g, tol=-1e-9), "tol"),
    (lambda c, p, g: equilibrium_mask(c, p, g, tol=float("nan")), "tol"),
    (lambda c, p, g: solve_milp(c, p, g, tol=float("nan")), "tol"),
    (lambda c, p, g: solve_milp(c, p, g, tol=-1.0), "tol"),
    (lambda c, p, g: solve_milp(c, p, g, time_limit=0), "time_limit"),
    (lambda c, p, g: solve_milp(c, p, g, time_limit=-1.0), "time_limit"),
    (lambda c, p, g: solve_milp(c, p, g, time_limit=float("nan")), "time_limit"),
    (lambda c, p, g: solve_milp(c, p, g, time_limit="10"), "time_limit"),  # type: ignore[arg-type]
    (lambda c, p, g: solve_enumeration(c, p, g, tie_key=np.full(len(c), np.nan)), "tie_key"),
    (lambda c, p, g: solve_enumeration(c, p, g, tie_key=np.full(len(c), "a")), "tie_key"),
    (lambda c, p, g: solve_enumeration(c + 0.5, p, g), "codes"),
    (lambda c, p, g: solve_enumeration(c.astype(bool), p, g), "codes"),
    (lambda c, p, g: solve_milp(c + 0.5, p, g), "codes"),
    (lambda c, p, g: solve_enumeration(c, p, "ab"), "groups"),  # type: ignore[arg-type]
    (lambda c, p, g: solve_enumeration(c, p, None), "groups"),  # type: ignore[arg-type]
    (lambda c, p, g: solve_enumeration(c, p, ((0.5,), (1,))), "groups"),  # type: ignore[arg-type]
    (lambda c, p, g: solve_milp(c, p, None), "groups"),  # type: ignore[arg-type]
    (lambda c, p, g: solve_enumeration(c, np.full(p.shape, "a"), g), "profits"),
])
def test_bad_solver_arguments_name_the_field(call, field) -> None:
    codes = joint_actions(2)
    profits = np.arange(18.0).reshape(9, 2)
    with pytest.raises(ConfigError, match=f"^{field}="):
        call(codes, profits, ((0,), (1,)))


def test_whole_float_codes_are_accepted() -> None:
    codes = joint_actions(2)
    profits = np.arange(18.0).reshape(9, 2)
    assert solve_enumeration(codes.astype(float), profits, ((0,), (1,))) == solve_enumeration(
        codes, profits, ((0,), (1,)))
