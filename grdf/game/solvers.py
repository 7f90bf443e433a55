"""Coalition-level equilibria of the platoon's TU lateral game (Section V, Eq. 19 and 21).

The game: players are the CAVs, each with the actions 0 (keep), 1 (left), 2 (right); the
coalitions are the sub-platoons of the configuration.  A *profit table* lists the feasible
(pruned) joint actions as rows of ``codes`` (A, n) with each CAV's profit in ``profits`` (A, n).
A coalition's value in a row is the sum of its members' profits (Eq. 21).

A row is a **coalition-level equilibrium** when no coalition can raise its own sum by more
than ``tol`` by changing only its own members' actions to another feasible row (the other
coalitions' actions fixed): the TU game's v(S) = max_{a_S} sum_{i in S} u_i(a_S, a_-S) of
Eq. 19 is attained by every coalition at once.  Among the equilibria the solvers return one of
highest total profit.  Ties (totals within ``tol``) go to the smaller ``tie_key`` (the lower
layer passes the number of lane changes, so a tie goes to the calmer joint action), then to
the earlier row.  When no equilibrium exists the row of highest total profit is returned with
``equilibrium=False``.

Two solvers that must agree (tests/game/test_solvers.py, against a brute force over every
coalition and every deviation):

* :func:`solve_enumeration`: the table is scattered into a dense (3,)*n tensor per coalition
  (infeasible joint actions at -inf); a coalition's best response to every profile of the
  others is a ``max`` over its members' axes, so the check is a handful of array operations.
* :func:`solve_milp`: the paper's mixed-integer programme with HiGHS (scipy.optimize.milp):
  a binary z_a selects one joint action (sum z = 1), binary one-hot x_{i,k} = sum_{a: a_i = k}
  z_a give each CAV's action, and each coalition S has one stability constraint
  sum_a z_a (V_S(a) - best_S(a)) >= -tol, where best_S(a) = max V_S(a') over the rows a' that
  agree with a outside S (its best deviation, a group-by max); with sum z = 1 only the
  selected row's coefficient counts, so no big-M is needed and the programme has A + 3n
  variables and C + 3n + 1 constraints (linear in the table).  The objective maximises
  sum_a z_a V(a); without an equilibrium the same programme without the stability rows
  (presolve off: HiGHS's presolve took seconds on 3^8 rows) gives the row of highest total.
  The tie rule is not part of the programme: on exact ties the MILP may return another row of
  the same total.

Tolerance: a deviation gaining at most ``tol`` does not count.  HiGHS checks constraints with
its own feasibility tolerance (1e-7), so the two solvers agree whenever no deviation gain
lies within ~1e-7 above ``tol``.
"""

from __future__ import annotations

import numbers
from collections.abc import Sequence
from functools import lru_cache
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import NDArray

from grdf.errors import ConfigError, check_range

if TYPE_CHECKING:
    import scipy.sparse as sp

__all__ = [
    "N_ACTIONS",
    "TOL",
    "GameSolution",
    "coalition_sums",
    "equilibrium_mask",
    "joint_actions",
    "joint_index",
    "solve_enumeration",
    "solve_milp",
]

N_ACTIONS = 3  # keep, left, right
TOL = 1e-7  # [profit] a deviation must gain more than this to count (HiGHS feasibility tol.)
MAX_PLAYERS = 8  # 3^8 = 6561 joint actions
SMALL_TABLE = 16  # [rows] up to this many, the enumeration runs on Python scalars


class GameSolution(NamedTuple):
    """The solvers' answer: chosen row of the profit table and what it is."""

    row: int  # row of the chosen joint action in the table
    equilibrium: bool  # the row is a coalition-level equilibrium (False: none exists)
    n_equilibria: int  # equilibria in the table (-1: not counted, the MILP)
    total: float  # total profit of the row
    solver: str  # "enumeration" or "milp"


@lru_cache(maxsize=MAX_PLAYERS + 1)
def _joint_actions(n: int) -> NDArray[np.int8]:
    """All 3^n joint actions, row r has digit i (CAV i's action) = (r // 3^i) % 3."""
    r = np.arange(N_ACTIONS**n)
    out: NDArray[np.int8] = ((r[:, None] // (N_ACTIONS ** np.arange(n))[None, :]) % N_ACTIONS).astype(np.int8)
    out.setflags(write=False)
    return out


def joint_actions(n: int) -> NDArray[np.int8]:
    """(3^n, n) read-only table of every joint action; row index = sum_i a_i 3^i."""
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not 1 <= n <= MAX_PLAYERS:
        raise ConfigError("n", n, f"an integer in [1, {MAX_PLAYERS}] players")
    return _joint_actions(int(n))


def joint_index(codes: NDArray[np.integer]) -> NDArray[np.int64]:
    """Row index sum_i a_i 3^i of every joint action in ``codes`` (A, n)."""
    c = np.asarray(codes, dtype=np.int64)
    return c @ (N_ACTIONS ** np.arange(c.shape[1], dtype=np.int64))


def _check_groups(groups: Sequence[Sequence[int]], n: int) -> tuple[tuple[int, ...], ...]:
    """The coalitions as int tuples; :class:`ConfigError` unless they partition 0..n-1."""
    allowed = f"a partition of the players 0..{n - 1} (a sequence of sequences of integers)"
    if isinstance(groups, (str, bytes)) or not isinstance(groups, Sequence | np.ndarray):
        raise ConfigError("groups", groups, allowed)
    try:
        members = [list(grp) for grp in groups]
    except TypeError:
        raise ConfigError("groups", groups, allowed) from None
    if not all(isinstance(v, numbers.Integral) and not isinstance(v, bool) for m in members for v in m):
        raise ConfigError("groups", groups, allowed)
    g = tuple(tuple(int(v) for v in m) for m in members)
    flat = sorted(v for grp in g for v in grp)
    if flat != list(range(n)) or any(len(grp) == 0 for grp in g):
        raise ConfigError("groups", g, allowed)
    return g


def _check_table(
    codes: NDArray[np.integer], profits: NDArray[np.floating], groups: Sequence[Sequence[int]]
) -> tuple[NDArray[np.int64], NDArray[np.float64], tuple[tuple[int, ...], ...]]:
    """Validate a profit table and its coalitions; return them as arrays / tuples."""
    raw = np.asarray(codes)
    if raw.dtype.kind not in "iuf" or (raw.dtype.kind == "f" and not (raw == np.round(raw)).all()):
        what = "non-integer values" if raw.dtype.kind == "f" else f"dtype {raw.dtype}"
        raise ConfigError("codes", what, "integer actions 0 (keep), 1 (left), 2 (right)")
    c = raw.astype(np.int64)
    try:
        u = np.asarray(profits, dtype=np.float64)
    except (TypeError, ValueError):
        raise ConfigError("profits", "not numbers", "finite numbers, one per row and CAV") from None
    if c.ndim != 2 or c.shape[0] < 1 or not 1 <= c.shape[1] <= MAX_PLAYERS:
        raise ConfigError("codes", c.shape, f"shape (A >= 1, n in 1..{MAX_PLAYERS})")
    if u.shape != c.shape:
        raise ConfigError("profits", u.shape, f"the shape of codes {c.shape}")
    if c.min() < 0 or c.max() >= N_ACTIONS:
        raise ConfigError("codes", "out of range", "actions 0 (keep), 1 (left), 2 (right)")
    if not np.isfinite(u).all():
        raise ConfigError("profits", "non-finite", "finite numbers")
    g = _check_groups(groups, c.shape[1])
    if np.unique(joint_index(c)).size != c.shape[0]:
        raise ConfigError("codes", "repeated rows", "distinct joint actions")
    return c, u, g


def _check_tol(tol: float) -> None:
    """:class:`ConfigError` unless ``tol`` is a number in [0, 1e-3] (as GameParams.tol)."""
    check_range("tol", tol, 0.0, 1e-3)


@lru_cache(maxsize=256)
def _member_matrix(groups: tuple[tuple[int, ...], ...], n: int) -> NDArray[np.float64]:
    """(n, C) read-only 0/1 matrix: member i belongs to coalition c."""
    member = np.zeros((n, len(groups)))
    for k, grp in enumerate(groups):
        member[list(grp), k] = 1.0
    member.setflags(write=False)
    return member


def _hashable(groups: Sequence[Sequence[int]]) -> tuple[tuple[int, ...], ...]:
    """Coalitions as a tuple of int tuples (the key of the per-partition tables)."""
    if isinstance(groups, tuple) and all(type(g) is tuple for g in groups):
        return groups  # type: ignore[return-value]
    return tuple(tuple(int(i) for i in grp) for grp in groups)


def coalition_sums(profits: NDArray[np.floating], groups: Sequence[Sequence[int]]) -> NDArray[np.float64]:
    """(A, C): every coalition's sum of its members' profits in every row (Eq. 21)."""
    u = np.asarray(profits, dtype=np.float64)
    return u @ _member_matrix(_hashable(groups), u.shape[1])


@lru_cache(maxsize=256)
def _best_response_layout(groups: tuple[tuple[int, ...], ...], n: int
                          ) -> tuple[tuple[tuple[int, ...], NDArray[np.int64]], ...]:
    """Per coalition: the axes of its members in the (3,)*n tensor and the strides of the
    others' profile in its best-response table v(S) = max over a_S (Eq. 19, sums of Eq. 21;
    see :func:`equilibrium_mask`)."""
    out = []
    for grp in groups:
        # row index sum a_i 3^i in C order: CAV i is axis n - 1 - i of the (3,)*n tensor
        axes = tuple(n - 1 - i for i in grp)
        # CAV i outside the coalition has stride 3^(number of CAVs j < i outside it)
        outside = np.ones(n, dtype=bool)
        outside[list(grp)] = False
        stride = np.where(outside, N_ACTIONS ** (np.cumsum(outside) - outside), 0)
        stride.setflags(write=False)
        out.append((axes, stride))
    return tuple(out)


@lru_cache(maxsize=MAX_PLAYERS + 1)
def _index_weights(n: int) -> NDArray[np.int64]:
    """(n,) read-only 3^i: the joint index of a row is codes @ this."""
    w = N_ACTIONS ** np.arange(n, dtype=np.int64)
    w.setflags(write=False)
    return w


def equilibrium_mask(
    codes: NDArray[np.integer],
    profits: NDArray[np.floating],
    groups: Sequence[Sequence[int]],
    tol: float = TOL,
    check: bool = True,
) -> NDArray[np.bool_]:
    """(A,) True for the rows no coalition can improve on by more than ``tol`` (vectorised).

    ``check=False`` skips validating the table (for callers that build valid ones).
    """
    if check:
        codes, profits, groups = _check_table(codes, profits, groups)
        _check_tol(tol)
    c = np.asarray(codes, dtype=np.int64)
    n = c.shape[1]
    g = _hashable(groups)
    idx = c @ _index_weights(n)
    sums = coalition_sums(profits, g)
    stable = np.ones(c.shape[0], dtype=bool)
    dense = np.full(N_ACTIONS**n, -np.inf)
    shape = (N_ACTIONS,) * n
    for k, (axes, stride) in enumerate(_best_response_layout(g, n)):
        dense[idx] = sums[:, k]
        # the coalition's best response to every profile of the others is a max over its
        # axes; ``c @ stride`` is each row's profile of the others in ``best``
        best = np.maximum.reduce(dense.reshape(shape), axis=axes, keepdims=True).reshape(-1)
        stable &= sums[:, k] >= best[c @ stride] - tol
    return stable


def _pick(candidates: NDArray[np.bool_], total: NDArray[np.float64],
          tie_key: NDArray[np.float64], tol: float) -> int:
    """Row of highest total among candidates; ties (within tol) by tie_key, then row order."""
    t = np.where(candidates, total, -np.inf)
    top = candidates & (t >= np.maximum.reduce(t) - tol)
    key = np.where(top, tie_key, np.inf)
    return int(np.argmax(top & (key == np.minimum.reduce(key))))  # the first such row (one always is)


def _tie_key(tie_key: NDArray[np.floating] | None, a: int, check: bool = False) -> NDArray[np.float64]:
    """The tie-break key as a float (A,) array (zeros when none is given); ``check``: also
    reject what is not a number and NaN (a NaN key matches no minimum)."""
    if tie_key is None:
        return np.zeros(a)
    try:
        k = np.asarray(tie_key, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise ConfigError("tie_key", "not numbers", f"({a},) numbers, not NaN") from None
    if k.shape[0] != a:
        raise ConfigError("tie_key", k.shape, f"shape ({a},)")
    if check and np.isnan(k).any():
        raise ConfigError("tie_key", "NaN", f"({a},) numbers, not NaN")
    return k


def _stable_small(codes: NDArray[np.int64], sums: NDArray[np.float64],
                  groups: tuple[tuple[int, ...], ...], tol: float) -> list[bool]:
    """:func:`equilibrium_mask` in Python scalars for a small table (the same comparisons:
    a coalition's best response to the others' profile of a row is the max of its sum over
    the rows with that profile, Eq. 19)."""
    rows, s = codes.tolist(), sums.tolist()
    n = codes.shape[1]
    stable = [True] * len(rows)
    for k, grp in enumerate(groups):
        outside = [i for i in range(n) if i not in grp]
        profile = [tuple(r[i] for i in outside) for r in rows]
        best: dict[tuple[int, ...], float] = {}
        for key, sr in zip(profile, s, strict=True):
            if key not in best or sr[k] > best[key]:
                best[key] = sr[k]
        for r, key in enumerate(profile):
            if not s[r][k] >= best[key] - tol:
                stable[r] = False
    return stable


def _pick_small(candidates: list[bool], total: list[float], tie_key: list[float], tol: float) -> int:
    """:func:`_pick` in Python scalars (same comparisons, same first row)."""
    rows = [r for r, ok in enumerate(candidates) if ok]
    t_max = max(total[r] for r in rows)
    top = [r for r in rows if total[r] >= t_max - tol]
    k_min = min(tie_key[r] for r in top)
    return next(r for r in top if tie_key[r] == k_min)


def solve_enumeration(
    codes: NDArray[np.integer],
    profits: NDArray[np.floating],
    groups: Sequence[Sequence[int]],
    tie_key: NDArray[np.floating] | None = None,
    tol: float = TOL,
    check: bool = True,
    sums: NDArray[np.float64] | None = None,
) -> GameSolution:
    """Best coalition-level equilibrium by enumerating the table (module docstring); tables
    of at most ``SMALL_TABLE`` rows are checked in Python scalars (same answer, faster).
    ``sums``: the table's :func:`coalition_sums` if the caller has them already."""
    if check:
        codes, profits, groups = _check_table(codes, profits, groups)
        _check_tol(tol)
    u = np.asarray(profits, dtype=np.float64)
    total = np.add.reduce(u, axis=1)
    key = _tie_key(tie_key, u.shape[0], check)
    if u.shape[0] <= SMALL_TABLE:
        g = _hashable(groups)
        if sums is None:
            sums = coalition_sums(u, g)
        small = _stable_small(np.asarray(codes, dtype=np.int64), sums, g, tol)
        count = sum(small)
        row = _pick_small(small if count else [True] * len(small), total.tolist(), key.tolist(),
                          tol)  # fmt: skip
        return GameSolution(row, count > 0, count, float(total[row]), "enumeration")
    stable = equilibrium_mask(codes, profits, groups, tol, check=False)
    count = int(np.count_nonzero(stable))
    found = count > 0
    row = _pick(stable if found else np.ones_like(stable), total, key, tol)
    return GameSolution(row, found, count, float(total[row]), "enumeration")


def _stability_rows(
    codes: NDArray[np.int64], sums: NDArray[np.float64], groups: tuple[tuple[int, ...], ...]
) -> NDArray[np.float64]:
    """(C, A) coefficients V_S(a) - max_{a': a'_-S = a_-S} V_S(a'), one row per coalition S.

    With sum z = 1 the constraint sum_a z_a (V_S(a) - best_S(a)) >= -tol holds exactly when
    the selected row's coalition S cannot gain more than ``tol`` by a deviation (Eq. 19);
    the best response best_S is a group-by max over the rows that agree outside S."""
    n = codes.shape[1]
    weights = N_ACTIONS ** np.arange(n, dtype=np.int64)
    out = np.empty((len(groups), codes.shape[0]))
    for k, grp in enumerate(groups):
        rest = codes.copy()
        rest[:, list(grp)] = 0
        _, profile = np.unique(rest @ weights, return_inverse=True)  # the others' actions
        best = np.full(int(profile.max()) + 1, -np.inf)
        np.maximum.at(best, profile, sums[:, k])
        out[k] = sums[:, k] - best[profile]
    return out


def _milp_select(
    total: NDArray[np.float64],
    one_hot: sp.csr_array,
    stability: NDArray[np.float64] | None,
    tol: float,
    time_limit: float,
) -> tuple[int, int]:
    """Solve max sum z_a total_a s.t. sum z = 1, one-hot links, stability rows; (row, status)."""
    import scipy.sparse as sp  # scipy.optimize loads when a programme is solved
    from scipy.optimize import Bounds, LinearConstraint, milp

    a_rows = total.size
    n_x = one_hot.shape[0]
    # variables: z (A) then x (n * 3); x_{ik} - sum_{a: a_i = k} z_a = 0
    link = sp.hstack([-one_hot, sp.eye(n_x)], format="csr")
    ones = sp.csr_array(np.concatenate([np.ones(a_rows), np.zeros(n_x)])[None, :])
    cons = [LinearConstraint(ones, 1.0, 1.0), LinearConstraint(link, 0.0, 0.0)]
    if stability is not None:
        pad = sp.csr_array((stability.shape[0], n_x))
        rows = sp.hstack([sp.csr_array(stability), pad], format="csr")
        cons.append(LinearConstraint(rows, -tol, np.inf))
    c = np.concatenate([-total, np.zeros(n_x)])
    res = milp(c=c, constraints=cons, integrality=np.ones(c.size),
               bounds=Bounds(np.zeros(c.size), np.ones(c.size)),
               options={"time_limit": time_limit, "mip_rel_gap": 0.0,
                        "presolve": stability is not None})  # fmt: skip
    if res.status != 0 or res.x is None:
        return -1, int(res.status)
    return int(np.argmax(res.x[:a_rows])), 0


def solve_milp(
    codes: NDArray[np.integer],
    profits: NDArray[np.floating],
    groups: Sequence[Sequence[int]],
    tol: float = TOL,
    time_limit: float = 10.0,
) -> GameSolution:
    """Best coalition-level equilibrium by the mixed-integer programme (module docstring)."""
    import scipy.sparse as sp

    c, u, g = _check_table(codes, profits, groups)
    _check_tol(tol)
    check_range("time_limit", time_limit, 0.0, 3600.0, low_open=True)
    a_rows, n = c.shape
    total = u.sum(axis=1)
    # one-hot incidence (n * 3, A): row i*3 + k has a 1 where CAV i plays k
    one_hot = sp.csr_array(
        (np.ones(a_rows * n), ((np.arange(n)[None, :] * N_ACTIONS + c).ravel(),
                               np.repeat(np.arange(a_rows), n))),
        shape=(n * N_ACTIONS, a_rows),
    )  # fmt: skip
    row, status = _milp_select(total, one_hot, _stability_rows(c, coalition_sums(u, g), g),
                               tol, time_limit)  # fmt: skip
    if row >= 0:
        return GameSolution(row, True, -1, float(total[row]), "milp")
    if status != 2:  # 2 = infeasible: no equilibrium; anything else is a solver failure
        raise RuntimeError(f"HiGHS failed on the equilibrium programme (status {status})")
    row, status = _milp_select(total, one_hot, None, tol, time_limit)
    if row < 0:
        raise RuntimeError(f"HiGHS failed on the fallback programme (status {status})")
    return GameSolution(row, False, 0, float(total[row]), "milp")
