"""plan_batch: every result bit for bit that of plan() on the same request."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from bits import same_doubles
from hypothesis import given, settings
from hypothesis import strategies as st

from grdf.errors import ConfigError
from grdf.planning import (
    Decision,
    FollowTarget,
    FrenetState,
    LatticeParams,
    PlanResult,
    Surroundings,
    plan,
    plan_batch,
    predict_boxes,
    predict_constant_accel,
)
from grdf.planning.prediction import predict_boxes_stacked

PARAMS = (
    LatticeParams(),
    LatticeParams(w_overshoot=0.0, include_stop=False, reach_fraction=0.0),
    LatticeParams(lateral_offsets=(-0.5, 0.0, 0.5), horizons=(3.0, 6.0), w_headway=0.0),
)


def _assert_identical(got: PlanResult, want: PlanResult) -> None:
    """Every field equal, arrays with the same dtype, shape and bits."""
    for name, a, b in zip(want._fields, got, want):
        if isinstance(b, np.ndarray):
            assert isinstance(a, np.ndarray), name
            assert a.dtype == b.dtype and a.shape == b.shape, name
            assert a.tobytes() == b.tobytes(), name
        else:
            assert type(a) is type(b) and a == b, name


def _request(rng: np.random.Generator, n: int, follow: bool, stop: bool,
             heading: bool) -> tuple[FrenetState, Decision, Surroundings]:  # fmt: skip
    """A random ego state, decision and surroundings on a 3-lane road."""
    s0 = float(rng.uniform(-20.0, 20.0))
    state = FrenetState(s0, float(rng.uniform(0.0, 35.0)), float(rng.uniform(-7.0, 3.0)),
                        float(rng.uniform(-1.0, 9.0)), float(rng.normal(0.0, 0.8)),
                        float(rng.normal(0.0, 0.5)))  # fmt: skip
    x = s0 + rng.uniform(-80.0, 150.0, n)
    vx = rng.uniform(0.0, 35.0, n)
    lead = None
    if follow:
        lead = FollowTarget(s0 + float(rng.uniform(5.0, 60.0)), float(rng.uniform(0.0, 35.0)),
                            float(rng.uniform(-8.0, 2.0)), 10.0)  # fmt: skip
        if n:  # the reference vehicle among the others (the exempt vehicle of the checks)
            x[0], vx[0] = lead.s, lead.speed
    others = Surroundings(
        x, rng.choice([0.0, 4.0, 8.0], n) + rng.normal(0.0, 0.6, n), vx,
        rng.normal(0.0, 0.8, n) * (rng.random(n) < 0.4), rng.uniform(-8.0, 3.0, n),
        rng.uniform(3.0, 12.0, n), rng.uniform(1.5, 2.6, n),
        rng.normal(0.0, 0.2, n) if heading else None,
    )  # fmt: skip
    decision = Decision(float(rng.choice([0.0, 4.0, 8.0])), float(rng.uniform(0.0, 35.0)), lead,
                        s0 + float(rng.uniform(0.0, 120.0)) if stop else None)  # fmt: skip
    return state, decision, others


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    kinds=st.lists(st.tuples(st.integers(0, 25), st.booleans(), st.booleans(), st.booleans()),
                   min_size=1, max_size=5),
    which=st.integers(0, len(PARAMS) - 1),
)
def test_plan_batch_equals_plan_bit_for_bit(
    seed: int, kinds: list[tuple[int, bool, bool, bool]], which: int
) -> None:
    rng = np.random.default_rng(seed)
    reqs = [_request(rng, n, f, s, h) for n, f, s, h in kinds]
    p = PARAMS[which]
    got = plan_batch(reqs, p)
    assert len(got) == len(reqs)
    for req, res in zip(reqs, got):
        _assert_identical(res, plan(*req, p))


def test_plan_batch_mixes_all_outcomes() -> None:
    """One batch holding an empty road, a car braking hard for a stopped one 48 m ahead
    (20 m/s: only the braking profiles are feasible), one too close to stop (emergency) and
    one asked to stop short of where it can: each result is plan()'s."""

    def stopped_car(x: float) -> Surroundings:
        return Surroundings(*(np.array([v]) for v in (x, 4.0, 0.0, 0.0, 0.0, 5.0, 2.0)))

    reqs = [
        (FrenetState(0.0, 25.0, 0.0, 4.0, 0.0, 0.0), Decision(8.0, 25.0), Surroundings.empty()),
        (FrenetState(0.0, 20.0, 0.0, 4.0, 0.0, 0.0), Decision(4.0, 25.0), stopped_car(48.0)),
        (FrenetState(0.0, 20.0, 0.0, 4.0, 0.0, 0.0), Decision(4.0, 25.0), stopped_car(20.0)),
        (FrenetState(0.0, 15.0, 0.0, 4.0, 0.0, 0.0), Decision(4.0, 25.0, stop_s=18.0),
         stopped_car(30.0)),
    ]
    got = plan_batch(reqs)
    assert [r.reason.split(":")[0] for r in got] == [
        "ok", "ok (braking)", "no feasible candidate", "no feasible candidate"]
    assert got[2].emergency and not got[1].emergency
    for req, res in zip(reqs, got):
        _assert_identical(res, plan(*req))
    assert plan_batch([]) == []


def test_plan_batch_checks_inputs() -> None:
    bad = (FrenetState(0.0, float("nan"), 0.0, 4.0, 0.0, 0.0), Decision(4.0, 25.0),
           Surroundings.empty())  # fmt: skip
    with pytest.raises(ConfigError):
        plan_batch([bad])


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), sizes=st.lists(st.integers(0, 6), min_size=1,
                                                       max_size=4), heading=st.booleans())
def test_predict_boxes_stacked_equals_predict_boxes(seed: int, sizes: list[int],
                                                  heading: bool) -> None:
    """Each group's boxes, predicted together, are predict_boxes of the group alone (groups
    with and without drifting or standing tilted cars, and empty ones)."""
    rng = np.random.default_rng(seed)
    n = sum(sizes)
    cat = Surroundings(
        rng.uniform(-50.0, 50.0, n), rng.choice([0.0, 4.0, 8.0], n) + rng.normal(0.0, 0.5, n),
        rng.uniform(0.0, 30.0, n) * (rng.random(n) < 0.8),
        rng.normal(0.0, 1.0, n) * (rng.random(n) < 0.3), rng.uniform(-6.0, 2.0, n),
        rng.uniform(3.0, 12.0, n), rng.uniform(1.5, 2.6, n),
        rng.normal(0.0, 0.3, n) * (rng.random(n) < 0.3) if heading else None,
    )  # fmt: skip
    t = np.arange(41) * 0.2
    x_pred = predict_constant_accel(cat.x, cat.vx, cat.ax, t)[0]
    bounds = np.cumsum([0, *sizes]).tolist()
    got = predict_boxes_stacked(cat, t, LatticeParams(), x_pred, bounds)[0]
    for (lo, hi), boxes in zip(zip(bounds[:-1], bounds[1:]), got):
        alone = predict_boxes(cat.select(np.arange(lo, hi)), t, LatticeParams(), x_pred[:, lo:hi])
        for name, a, b in zip(alone._fields, boxes, alone):
            assert a is not None and b is not None, name
            assert a.shape == b.shape and a.tobytes() == b.tobytes(), name


def _near_pairs_per_group(boxes: list, s: np.ndarray, d: np.ndarray, s_d: np.ndarray,
                          bounds: list[int], p: LatticeParams) -> list:
    """near_pairs_stacked on the groups' boxes side by side, split back into (k, n) per
    group (n counted within the group)."""
    from grdf.planning.prediction import Boxes, near_pairs_stacked

    n_veh = [b.cx.shape[1] for b in boxes]
    cat = Boxes(*(np.concatenate([np.broadcast_to(getattr(b, f), b.cx.shape) for b in boxes],
                                 axis=1) for f in ("cx", "cy", "hx", "hy")))  # fmt: skip
    owner = np.repeat(np.arange(len(boxes)), n_veh)
    k, col, counts = near_pairs_stacked(cat, owner, s, d, s_d, bounds, np.arange(len(boxes)),
                                        len(boxes), p)  # fmt: skip
    first = np.cumsum([0] + n_veh[:-1])
    out, lo = [], 0
    for b, m in enumerate(counts.tolist()):
        out.append((k[lo : lo + m], col[lo : lo + m] - first[b]))
        lo += m
    return out


def test_near_pairs_stacked_equals_near_pairs_per_group() -> None:
    from grdf.planning.prediction import Boxes, near_pairs

    rng = np.random.default_rng(4)
    p, k = LatticeParams(), 41
    groups = []
    for n_c, n_v, full in ((3, 5, False), (1, 1, True), (17, 9, True), (6, 2, False)):
        s = rng.uniform(0.0, 80.0, (n_c, k)).cumsum(axis=1) / k
        d = rng.uniform(-1.0, 9.0, (n_c, k))
        s_d = rng.uniform(-1.0, 35.0, (n_c, k))
        cx = rng.uniform(-10.0, 120.0, (k, n_v))
        cy = rng.uniform(-2.0, 10.0, (k, n_v))
        hx = rng.uniform(1.0, 6.0, (k, n_v) if full else n_v)
        hy = rng.uniform(0.7, 1.5, (k, n_v) if full else n_v)
        groups.append((Boxes(cx, cy, hx, hy), s, d, s_d))
    bounds = np.cumsum([0] + [g[1].shape[0] for g in groups]).tolist()
    s_all, d_all, v_all = (np.concatenate([g[i] for g in groups]) for i in (1, 2, 3))
    got = _near_pairs_per_group([g[0] for g in groups], s_all, d_all, v_all, bounds, p)
    for (boxes, s, d, s_d), (kk, nn) in zip(groups, got):
        want_k, want_n = near_pairs(boxes, s, d, s_d, p)
        assert 0 < want_k.size < k * boxes.cx.shape[1] or boxes.cx.shape[1] == 1
        assert kk.tobytes() == want_k.tobytes() and nn.tobytes() == want_n.tobytes()


def test_collision_terms_batch_equals_collision_terms_per_check() -> None:
    from grdf.planning.checks import (
        Stacked,
        collision_terms,
        collision_terms_batch,
        ego_extents,
        ego_in_lane,
        make_pairs,
    )
    from grdf.planning.prediction import Boxes, near_pairs

    rng = np.random.default_rng(9)
    p, k = LatticeParams(), 41
    t = np.linspace(0.0, 8.0, k)
    items, n_hits = [], 0
    for n_c, n_v, v0, lanes in ((5, 6, 20.0, True), (1, 3, 0.5, False), (12, 8, 8.0, True),
                                (3, 4, 25.0, False), (2, 0, 15.0, False)):  # fmt: skip
        s_d = np.clip(v0 + rng.normal(0.0, 3.0, (n_c, 1)) * t / 8.0, 0.0, None)
        s_d[:, 0] = v0
        s = np.cumsum(s_d, axis=1) * (t[1] - t[0])
        d = 4.0 + rng.normal(0.0, 1.5, (n_c, 1)) * t / 8.0
        d_d = np.gradient(d, t, axis=1)
        x0 = rng.uniform(-20.0, 60.0, n_v)
        vx = rng.uniform(0.0, 30.0, n_v)
        cx = x0 + vx * t[:, None]
        y0 = rng.choice([0.0, 4.0, 8.0], n_v) + rng.normal(0.0, 0.5, n_v)
        v_end = vx.copy()
        if n_v:  # vehicle 0 ahead in the ego's lane, stopped at the end (terminal check)
            x0[0], vx[0], y0[0], v_end[0] = 30.0, max(v0 - 6.0, 0.0), 4.0, 0.0
            cx[:, 0] = x0[0] + vx[0] * t
        if n_c == 12:  # the exempt reference 0 close ahead hides 1 from the headway cost
            x0[:2], vx[:2], y0[:2] = (10.0, 16.0), v0, 4.0
            cx[:, :2] = x0[:2] + vx[:2] * t[:, None]
        cy = np.broadcast_to(y0, (k, n_v)).copy()
        boxes = Boxes(cx, cy, np.full(n_v, 2.5), np.full(n_v, 1.0), v_end)
        kk, nn = near_pairs(boxes, s, d, s_d, p) if n_v else (np.zeros(0, int),) * 2
        behind = x0 < s[0, 0] if lanes else None
        exempt = (np.arange(n_v) == 0) if n_c == 12 else None
        pr = make_pairs(boxes, kk, nn, behind, exempt)
        in_lane = ego_in_lane(d, p) if behind is not None and pr.behind.size else None
        items.append((ego_extents(s, d, s_d, d_d, p), s_d, in_lane, pr))
    got = collision_terms_batch(items, p)
    flags = np.concatenate([np.ones(it[1].shape, dtype=bool) if it[2] is None else it[2]
                            for it in items])  # (rows without lane flags: any value)
    e0, e1, e2, e3 = (np.concatenate([it[0][i] for it in items]) for i in range(4))
    stacked = Stacked((e0, e1, e2, e3), np.concatenate([it[1] for it in items]), flags)
    for a_res, b_res in zip(collision_terms_batch(items, p, stacked), got):
        for a, b in zip(a_res, b_res):
            assert same_doubles(a, b)
    for item, res in zip(items, got):
        want = collision_terms(*item, p)
        n_hits += int(want[0].sum())
        for a, b in zip(res, want):
            assert same_doubles(a, b)
    assert 0 < n_hits < sum(it[1].shape[0] for it in items)  # some collide, not all


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n_groups=st.integers(1, 4), n_k=st.integers(1, 6),
       with_v_end=st.booleans(), with_exempt=st.booleans())
def test_make_pairs_stacked_equals_make_pairs_per_group(
    seed: int, n_groups: int, n_k: int, with_v_end: bool, with_exempt: bool
) -> None:
    """The pairs of several groups gathered at once are, group by group, make_pairs' own
    (field by field, bit for bit), whether a group's half extents vary over the samples
    or not, with and without speeds and reference (exempt) flags."""
    from grdf.planning.checks import make_pairs, make_pairs_stacked
    from grdf.planning.prediction import Boxes

    rng = np.random.default_rng(seed)
    n_veh = rng.integers(1, 6, n_groups)
    groups, ks, cols, counts = [], [], [], []
    first = 0
    for n in n_veh.tolist():
        full = bool(rng.integers(2))
        shape = (n_k, n) if full else (n,)
        boxes = Boxes(rng.uniform(-5, 60, (n_k, n)), rng.uniform(-2, 9, (n_k, n)),
                      rng.uniform(1, 6, shape), rng.uniform(0.7, 1.5, shape),
                      rng.uniform(0, 30, n) if with_v_end else None)  # fmt: skip
        k, nn = np.divmod((rng.random((n_k, n)) < 0.5).ravel().nonzero()[0], n)
        groups.append((boxes, k, nn))
        ks.append(k)
        cols.append(nn + first)
        counts.append(k.size)
        first += n
    cx, cy, hx, hy = (np.concatenate([np.broadcast_to(getattr(g[0], f), (n_k, n))
                                      for g, n in zip(groups, n_veh)], axis=1)
                      for f in ("cx", "cy", "hx", "hy"))  # fmt: skip
    v_end = np.concatenate([g[0].v_end for g in groups]) if with_v_end else None
    cat = Boxes(cx, cy, hx, hy, v_end)
    behind = rng.random(first) < 0.4
    exempt = rng.random(first) < 0.3 if with_exempt else None
    has_ex = rng.random(n_groups) < 0.7
    got = make_pairs_stacked(cat, np.concatenate(ks).astype(int),
                             np.concatenate(cols).astype(int), np.array(counts), n_veh,
                             behind, exempt, has_ex)  # fmt: skip
    lo = np.concatenate([[0], np.cumsum(n_veh)])
    for g, ((boxes, k, nn), pairs) in enumerate(zip(groups, got)):
        own = slice(lo[g], lo[g + 1])
        ex = exempt[own] if exempt is not None and has_ex[g] else None
        want = make_pairs(boxes, k, nn, behind[own], ex)
        for name, a, b in zip(want._fields, pairs, want):
            if isinstance(b, np.ndarray):
                assert isinstance(a, np.ndarray), name
                assert a.shape == b.shape and np.array_equal(a, b), name
                assert a.astype(b.dtype).tobytes() == b.tobytes(), name
            else:
                assert a == b, name


def _checking(req: tuple[FrenetState, Decision, Surroundings], p: LatticeParams
              ) -> tuple[Any, np.ndarray] | None:  # fmt: skip
    """plan()'s collision checks of one request once set up (_check_setup), and its base
    costs; None when there is nothing to check."""
    from grdf.planning import lattice as la

    state, actual = la._start_states(req[0], p)
    g = la._grid(tuple(p.horizons), float(p.dt))
    st_ = la._setting(state, req[1], req[2], g, p)
    rows, jerk = la._sample_rows(state, st_, g)
    li, mi, _ = la._combinations(rows, la._longitudinal_ok(rows, jerk, req[1], p))
    calm = la._calm_rows(rows, p)
    li, mi = la._keep_lateral_ok(rows, li, mi, calm, p)
    li, mi = la._keep_on_road(rows, li, mi, state.d, p)
    ctx = la._check_context(state, req[1], st_, p)
    base, must = la._polynomial_costs(rows, li, mi, state, req[1], st_, p)
    if not li.size or ctx.empty:
        return None
    cs, cd, csd = rows.pos[mi], rows.pos[li], rows.vel[mi]
    paths = la._Paths(cs, cd, csd, la.ego_extents(cs, cd, csd, rows.vel[li], p))
    chk = la._check_setup(paths, base, must, ctx)
    return (chk, base) if isinstance(chk, la._Checking) else None


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n_req=st.integers(1, 6), batch=st.integers(1, 12))
def test_check_rounds_equals_check_loop_per_request(seed: int, n_req: int, batch: int) -> None:
    """The batches of several requests' checks scored round by round together are, request
    by request, _check_loop's own (totals and checked flags, bit for bit)."""
    from grdf.planning.batch import check_rounds
    from grdf.planning.lattice import _check_inputs_of, _check_loop

    rng = np.random.default_rng(seed)
    p = LatticeParams(check_batch=batch)
    reqs = [_request(rng, int(rng.integers(1, 20)), bool(rng.integers(2)),
                     bool(rng.integers(2)), bool(rng.integers(2))) for _ in range(n_req)]  # fmt: skip
    setups = {b: s for b, s in enumerate(_checking(r, p) for r in reqs) if s is not None}

    def inputs(keys: list[int], batches: list[np.ndarray]) -> tuple[list[Any], None]:
        return [(*_check_inputs_of(setups[b][0], bt), setups[b][0].pr)
                for b, bt in zip(keys, batches)], None  # fmt: skip

    got = check_rounds({b: (s[0].order, s[0].batch, s[1]) for b, s in setups.items()},
                       inputs, p)  # fmt: skip
    assert sorted(got) == sorted(setups)
    for b, (chk, base) in setups.items():
        want = _check_loop(chk, base, p)
        for a, w in zip(got[b], want):
            assert a.dtype == w.dtype and a.shape == w.shape and a.tobytes() == w.tobytes()


def _segments_ref(items: list[Any], f: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The segments of checks._headway as it built them check by check (np.tile)."""
    starts = np.concatenate([np.repeat(f.cand_start[c0 : c0 + n], it[3].starts.size)
                             + np.tile(it[3].starts, n)
                             for it, c0, n in zip(items, np.cumsum([0] + f.n_c[:-1]), f.n_c)])
    rows = np.repeat(np.arange(len(f.cand_start)),
                     np.repeat([it[3].starts.size for it in items], f.n_c))
    k_seg = np.concatenate([np.tile(it[3].k_starts, n) for it, n in zip(items, f.n_c)])
    return rows, starts, k_seg


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n_checks=st.integers(1, 5), n_k=st.integers(1, 6))
def test_segments_equal_check_by_check(seed: int, n_checks: int, n_k: int) -> None:
    """The headway segments of several checks, stacked at once, are those built check by
    check (candidate rows, first entries, samples; values and dtypes)."""
    from grdf.planning.checks import _flat_entries, _segments, make_pairs
    from grdf.planning.prediction import Boxes

    rng = np.random.default_rng(seed)
    items: list[Any] = []
    for _ in range(n_checks):
        n, n_c = int(rng.integers(1, 5)), int(rng.integers(1, 4))
        boxes = Boxes(*(rng.uniform(0, 9, (n_k, n)) for _ in range(4)))
        hit = rng.random((n_k, n)) < 0.5
        hit.flat[int(rng.integers(hit.size))] = True  # (every check has pairs)
        k, nn = np.divmod(hit.ravel().nonzero()[0], n)
        ext = tuple(np.zeros((n_c, n_k)) for _ in range(4))
        items.append((ext, np.zeros((n_c, n_k)), None, make_pairs(boxes, k, nn, None, None)))
    f = _flat_entries(items)
    for a, b in zip(_segments(items, f), _segments_ref(items, f)):
        assert a.dtype == b.dtype and a.tobytes() == b.tobytes()


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n_req=st.integers(1, 5), n_k=st.integers(1, 6))
def test_batch_inputs_equal_per_request_inputs(seed: int, n_req: int, n_k: int) -> None:
    """The check inputs of several requests' batches made at once are, request by request,
    those of _check_setup / _check_inputs_of (ego extents of all its candidates, aligned
    with the road when none moves laterally, lane flags, then the batch's rows)."""
    from grdf.planning.batch import _batch_inputs, _CandPaths
    from grdf.planning.checks import ego_extents, ego_in_lane, make_pairs
    from grdf.planning.lattice import _check_inputs_of, _Checking, _Paths
    from grdf.planning.prediction import Boxes

    rng = np.random.default_rng(seed)
    p = LatticeParams(ego_length=4.7, rear_overhang=1.1)  # (aligned != turned in the last bit)
    n_c = rng.integers(1, 6, n_req)
    bounds = np.concatenate([[0], np.cumsum(n_c)]).tolist()
    c = int(bounds[-1])
    s = rng.uniform(-10, 90, (c, n_k))
    d = rng.uniform(-2, 10, (c, n_k))
    s_d, d_d = rng.uniform(-0.5, 30, (c, n_k)), rng.normal(0, 1, (c, n_k))
    moving = rng.random(n_req) < 0.5
    for b in range(n_req):
        if not moving[b]:
            d_d[bounds[b] : bounds[b + 1]] = 0.0
    pairs = []
    for _ in range(n_req):
        n = int(rng.integers(1, 4))
        boxes = Boxes(*(rng.uniform(0, 9, (n_k, n)) for _ in range(4)))
        k, nn = np.divmod(np.arange(n_k * n), n)
        pairs.append(make_pairs(boxes, k, nn, rng.random(n) < 0.5, None))
    keys = sorted(rng.choice(n_req, int(rng.integers(1, n_req + 1)), replace=False).tolist())
    # (a batch of all candidates is the first, in order: _check_inputs_of takes them as is)
    batches = [rng.permutation(int(n_c[b]))[: int(rng.integers(1, n_c[b] + 1))] for b in keys]
    batches = [np.sort(bt) if bt.size == n_c[b] else bt for b, bt in zip(keys, batches)]
    got, stacked = _batch_inputs(_CandPaths(s, d, s_d, d_d, moving), bounds, pairs, keys,
                                 batches, p)  # fmt: skip
    for x, y in zip((*stacked.ext, stacked.s_d), zip(*((*it[0], it[1]) for it in got))):
        assert x.tobytes() == np.concatenate(y).tobytes()  # (the items side by side)
    for b, bt, item in zip(keys, batches, got):
        lo, hi = bounds[b], bounds[b + 1]
        ext = ego_extents(s[lo:hi], d[lo:hi], s_d[lo:hi], d_d[lo:hi], p, not moving[b])
        in_lane = ego_in_lane(d[lo:hi], p) if pairs[b].behind.size else None
        chk = _Checking(_Paths(s[lo:hi], d[lo:hi], s_d[lo:hi], ext), pairs[b], in_lane,
                        np.arange(hi - lo), bt)  # fmt: skip
        want = (*_check_inputs_of(chk, bt), pairs[b])
        assert item[3] is want[3]
        assert (item[2] is None) == (want[2] is None)
        arrays = [(*item[0], item[1]), (*want[0], want[1])]
        if item[2] is not None and want[2] is not None:
            arrays = [(*arrays[0], item[2]), (*arrays[1], want[2])]
        for x, y in zip(*arrays):
            assert x.dtype == y.dtype and x.shape == y.shape and x.tobytes() == y.tobytes()


@settings(max_examples=100, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), sizes=st.lists(st.integers(0, 7), min_size=1,
                                                        max_size=6))
def test_cheapest_all_equals_cheapest_per_request(seed: int, sizes: list[int]) -> None:
    """Feasible counts, follow flags and the first cheapest candidate of every request at
    once are those _cheapest / _finish take per request (ties and inf included)."""
    from grdf.planning.batch import cheapest_all

    rng = np.random.default_rng(seed)
    bounds = np.concatenate([[0], np.cumsum(sizes)]).astype(int).tolist()
    total = rng.choice([0.5, 1.0, 1.0 + 2**-52, 2.0, np.inf], bounds[-1])
    is_follow = rng.random(bounds[-1]) < 0.4
    got = cheapest_all(total, is_follow, bounds)
    assert got is not None
    for b, (lo, hi) in enumerate(zip(bounds[:-1], bounds[1:])):
        seg = total[lo:hi]
        n_feasible = int(np.isfinite(seg).sum())
        assert int(got[0][b]) == n_feasible
        assert bool(got[1][b]) == bool(np.any(np.isfinite(seg) & is_follow[lo:hi]))
        if n_feasible:
            assert int(got[2][b]) == lo + int(np.argmin(seg))
    assert cheapest_all(np.array([1.0, np.nan]), np.zeros(2, dtype=bool), [0, 2]) is None


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1),
       kinds=st.lists(st.tuples(st.integers(0, 8), st.booleans(), st.booleans()), min_size=1,
                      max_size=5))  # fmt: skip
def test_kept_and_columns_equal_per_request(seed: int, kinds: list[tuple[int, bool, bool]]
                                            ) -> None:  # fmt: skip
    """The vehicles each request keeps (drop_followers) and the prediction columns (its
    vehicles, then its follow target, as _predict_all) made for all requests at once are
    those made request by request (values and dtypes; with and without headings)."""
    from grdf.planning.batch import _columns, _kept
    from grdf.planning.lattice import _start_states
    from grdf.planning.prediction import drop_followers

    rng = np.random.default_rng(seed)
    p = LatticeParams()
    reqs = [_request(rng, n, f, False, h) for n, f, h in kinds]
    for r in reqs[: 1 + len(reqs) // 2]:  # followers close behind in the ego's lane
        r[2].x[: r[2].x.size // 2] = r[0].s - 3.0
        r[2].y[: r[2].x.size // 2] = r[0].d
    starts = [_start_states(r[0], p)[0] for r in reqs]
    kept = _kept(reqs, starts, p)
    want = [drop_followers(s, r[2], p) for s, r in zip(starts, reqs)]
    assert kept.n.tolist() == [w.x.size for w in want]
    for got_b, want_b in zip(kept.per, want):
        for a, b in zip(got_b, want_b):
            assert (a is None) == (b is None)
            if a is not None:
                assert a.tobytes() == np.asarray(b, dtype=float).tobytes()
    (x, vx, ax), bounds, inner = _columns(kept, [r[1] for r in reqs])
    cols: list[list[np.ndarray]] = [[], [], []]
    for (_, decision, _), o in zip(reqs, want):
        f = decision.follow
        for col, a, fa in zip(cols, (o.x, o.vx, o.ax), ("s", "speed", "accel")):
            col.append(np.asarray(a) if f is None else np.append(a, getattr(f, fa)))
    for got_c, want_c in zip((x, vx, ax), cols):
        w = np.concatenate(want_c)
        assert got_c.dtype == w.dtype and got_c.tobytes() == w.tobytes()
    assert bounds == np.cumsum([0] + [c.size for c in cols[0]]).tolist()
    assert x[inner].tobytes() == np.concatenate([np.asarray(o.x) for o in want]).tobytes()


@settings(max_examples=200, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n_req=st.integers(1, 5), batch=st.integers(1, 4))
def test_check_rounds_equals_check_loop_on_any_terms(seed: int, n_req: int, batch: int) -> None:
    """check_rounds against _check_loop per request with made-up collision terms (fixed
    per candidate: collisions, risks and headways in any order, so a later batch's totals
    may exceed an earlier best), through both functions' own code."""
    from types import SimpleNamespace

    import grdf.planning.batch as pb
    import grdf.planning.lattice as la

    rng = np.random.default_rng(seed)
    p = LatticeParams(check_batch=batch)
    n_c = rng.integers(0, 30, n_req)
    bases = [np.round(rng.uniform(0, 3, n), 1) for n in n_c]  # (ties)
    terms = [(rng.random(n) < 0.3, rng.uniform(0, 1, n), rng.uniform(0, 2, n)) for n in n_c]
    chks = {}
    for b, base in enumerate(bases):
        order = np.argsort(base, kind="stable")
        first = rng.random(base.size) < 0.1
        first[order[:batch]] = True
        chks[b] = SimpleNamespace(order=order, batch=first.nonzero()[0], pr=b)

    def fake_batch(items: list[Any], _p: LatticeParams, _st: Any = None) -> list[Any]:
        return [tuple(a[bt] for a in terms[b]) for b, bt in items]

    def fake_terms(b: int, bt: np.ndarray, _l: Any, _pr: Any, _p: LatticeParams) -> Any:
        return tuple(a[bt] for a in terms[b])

    def fake_inputs(keys: list[int], bts: list[np.ndarray]) -> tuple[list[Any], None]:
        return list(zip(keys, bts)), None

    mp = pytest.MonkeyPatch()
    try:
        mp.setattr(pb, "collision_terms_batch", fake_batch)
        mp.setattr(la, "_check_inputs_of", lambda chk, bt: (chk.pr, bt, None))
        mp.setattr(la, "collision_terms", fake_terms)
        got = pb.check_rounds({b: (c.order, c.batch, bases[b]) for b, c in chks.items()},
                              fake_inputs, p)  # fmt: skip
        want = {b: la._check_loop(c, bases[b], p) for b, c in chks.items()}  # type: ignore[arg-type]
    finally:
        mp.undo()
    for b in chks:
        for a, w in zip(got[b], want[b]):
            assert a.dtype == w.dtype and a.shape == w.shape and a.tobytes() == w.tobytes()


@settings(max_examples=40, deadline=None)
@given(n_h=st.integers(1, 5), n_l=st.integers(1, 6), seed=st.integers(0, 2**32 - 1))
def test_pattern_lat_gathers_the_tiled_end_positions(n_h: int, n_l: int, seed: int) -> None:
    """The lateral rows' end positions gathered by the cached pattern are np.tile's
    (as _sample_rows builds them)."""
    from grdf.planning.batch import _pattern

    lat_d = np.random.default_rng(seed).uniform(-2.0, 10.0, n_l)
    pt = _pattern(tuple(float(h) for h in range(1, n_h + 1)), n_l, 2, 3)
    got, want = lat_d[pt.lat], np.tile(lat_d, n_h)
    assert got.dtype == want.dtype and got.tobytes() == want.tobytes()


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), sizes=st.lists(st.integers(1, 5), min_size=1,
                                                        max_size=12))
def test_exempt_minima_with_the_others_give_segment_minima(seed: int, sizes: list[int]
                                                           ) -> None:  # fmt: skip
    """The least gap of each segment's exempt entries, with that of its other entries, is
    the segment's minimum (np.minimum.reduceat over all entries), inf and NaN included."""
    from grdf.planning.checks import _exempt_minima, _Flat

    rng = np.random.default_rng(seed)
    n_e = sum(sizes)
    gap = rng.choice([-1.0, 0.5, 2.0, np.inf, np.nan], n_e, p=[0.2, 0.3, 0.3, 0.15, 0.05])
    pair = rng.integers(0, 6, n_e)
    exempt = rng.random(6) < 0.4
    starts = np.cumsum([0] + sizes[:-1])
    f = _Flat(np.zeros(n_e, dtype=int), pair, pair, pair, starts, [1], [6])
    other = np.minimum.reduceat(np.where(exempt[pair], np.inf, gap), starts)
    with np.errstate(invalid="ignore"):  # (NaN)
        got = np.minimum(other, _exempt_minima(exempt, f, gap, starts))
    want = np.minimum.reduceat(gap, starts)
    assert got.tobytes() == want.tobytes()
