"""Tests of the Platoon Disposition Index (node graph, Dijkstra, 0-1 programme, figure)."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib.image as mpimg
import networkx as nx
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.colors import to_hex

from grdf.errors import ConfigError
from grdf.pdi import (
    NODE_FREE,
    NODE_OTHER,
    PDIGraph,
    PDIParams,
    build_pdi_graph,
    compute_pdi,
    pdi_dijkstra,
    pdi_figure,
    pdi_milp,
    plot_pdi,
)
from grdf.pdi.batch import pdi_rows

P = PDIParams()
K_L, D = P.k_l, P.length_scale


def _nx_value(g: PDIGraph) -> float:
    """Reference PDI with networkx on the same graph (sum of the legs)."""
    G = nx.DiGraph()
    G.add_nodes_from(range(g.n_nodes))
    G.add_weighted_edges_from(
        zip(g.edge_i.tolist(), g.edge_j.tolist(), g.edge_w.tolist(), strict=True)
    )
    w = g.waypoints.tolist()
    total = 0.0
    for a, b in zip(w[:-1], w[1:], strict=True):
        try:
            total += nx.shortest_path_length(G, a, b, weight="weight")
        except nx.NetworkXNoPath:
            return float("inf")
    return total


def _path_cost(g: PDIGraph, path: tuple[int, ...]) -> float:
    w = {
        (i, j): x
        for i, j, x in zip(g.edge_i.tolist(), g.edge_j.tolist(), g.edge_w.tolist(), strict=True)
    }
    return sum(w[(a, b)] for a, b in zip(path[:-1], path[1:], strict=True))


def test_line_platoon_example() -> None:
    r = compute_pdi([100.0, 90.0, 80.0], [4.0] * 3, None, None, 3)
    assert r.value == pytest.approx(2.0, abs=1e-12)
    g = build_pdi_graph([100.0, 90.0, 80.0], [4.0] * 3, None, None, 3)
    assert r.path == tuple(g.platoon_nodes.tolist()) and r.reason == ""


@settings(max_examples=60, deadline=None)
@given(
    n=st.integers(2, 8),
    lanes=st.integers(1, 5),
    seed=st.integers(0, 2**32 - 1),
    literal=st.booleans(),
)
def test_straight_line_platoon_is_length_over_d(
    n: int, lanes: int, seed: int, literal: bool
) -> None:
    rng = np.random.default_rng(seed)
    lane = int(rng.integers(0, lanes))
    px = 200.0 - np.concatenate([[0.0], np.cumsum(rng.uniform(5.0, 30.0, n - 1))])
    py = np.full(n, lane * 4.0)
    # background traffic only in other lanes or outside the platoon's stretch
    m = 20
    ox = rng.uniform(px[-1] - 60, px[0] + 60, m)
    ol = rng.integers(0, lanes, m)
    outside = (ox > px[0] + 1.0) | (ox < px[-1] - 1.0)
    sel = (ol != lane) | outside
    params = PDIParams(through_members=not literal)
    g = build_pdi_graph(px, py, ox[sel], ol[sel] * 4.0, lanes, 4.0, params)
    want = (px[0] - px[-1]) / D
    for r in (pdi_dijkstra(g), pdi_dijkstra(g, "scipy"), pdi_milp(g)):
        assert r.value == pytest.approx(want, abs=1e-9), r


def test_intruder_between_members_adds_about_2_kl() -> None:
    base = compute_pdi([100.0, 90.0, 80.0], [4.0] * 3, None, None, 3).value
    for method in ("dijkstra", "milp"):
        r = compute_pdi([100.0, 90.0, 80.0], [4.0] * 3, [85.0], [4.0], 3, method=method)
        extra = r.value - base
        assert 1.5 * K_L <= extra <= 2.5 * K_L + 3.0 / D * 10, extra
        assert extra == pytest.approx(20.298, abs=1e-3)  # 2 lane changes + detour


def test_member_in_next_lane_adds_about_2_kl() -> None:
    base = compute_pdi([100.0, 90.0, 80.0], [4.0] * 3, None, None, 3).value
    for method in ("dijkstra", "milp"):
        r = compute_pdi([100.0, 90.0, 80.0], [4.0, 0.0, 4.0], None, None, 3, method=method)
        extra = r.value - base
        assert 1.5 * K_L <= extra <= 2.5 * K_L + 3.0, extra
        assert extra == pytest.approx(20.8, abs=1e-9)  # 2 * (k_l + sqrt(10^2 + 4^2)/D) - 2*10/D
    # the paper-literal start->end path ignores a middle member that left the line
    lit = compute_pdi(
        [100.0, 90.0, 80.0], [4.0, 0.0, 4.0], None, None, 3, params=PDIParams(through_members=False)
    )
    assert lit.value == pytest.approx(base)


def test_rear_member_in_next_lane_adds_about_1_kl() -> None:
    r = compute_pdi([100.0, 90.0, 80.0], [4.0, 4.0, 0.0], None, None, 3)
    assert K_L <= r.value - 2.0 <= K_L + 1.0


def test_unreachable_is_inf_with_reason() -> None:
    # one lane, intruder between the members
    g = build_pdi_graph([100.0, 80.0], [0.0, 0.0], [90.0], [0.0], 1)
    # two lanes, both blocked at x = 90 (a wall)
    g2 = build_pdi_graph([100.0, 80.0], [0.0, 0.0], [90.0, 90.0], [0.0, 4.0], 2)
    for graph in (g, g2):
        for r in (pdi_dijkstra(graph), pdi_dijkstra(graph, "scipy"), pdi_milp(graph)):
            assert r.value == float("inf") and r.reason != "" and r.path == ()
    r = compute_pdi([100.0, 90.0, 80.0], [0.0] * 3, [85.0], [0.0], 1)
    assert r.value == float("inf") and "unreachable" in r.reason


def test_graph_structure() -> None:
    g = build_pdi_graph([100.0, 90.0, 80.0], [4.0] * 3, [85.0, 130.0, 95.0], [4.0, 4.0, 8.0], 3)
    assert g.start == g.platoon_nodes[0] and g.end == g.platoon_nodes[-1]
    np.testing.assert_array_equal(g.node_vehicle[g.platoon_nodes], [0, 1, 2])
    np.testing.assert_array_equal(g.node_x[g.platoon_nodes], [100.0, 90.0, 80.0])
    assert g.node_kind[g.node_vehicle == -1].tolist() == [NODE_FREE] * int(
        (g.node_vehicle == -1).sum()
    )
    infeasible = np.flatnonzero(g.node_kind == NODE_OTHER)
    assert infeasible.size == 2  # the vehicle at x=130 is outside [70, 110]
    assert not np.isin(g.edge_i, infeasible).any() and not np.isin(g.edge_j, infeasible).any()
    # edges directed both ways, weights of Eq. 27, csr agrees with the edge list
    pairs = set(zip(g.edge_i.tolist(), g.edge_j.tolist(), strict=True))
    assert all((j, i) in pairs for i, j in pairs)
    d = np.hypot(g.node_x[g.edge_i] - g.node_x[g.edge_j], g.node_y[g.edge_i] - g.node_y[g.edge_j])
    np.testing.assert_allclose(
        g.edge_w, d / D + K_L * np.abs(g.node_lane[g.edge_i] - g.node_lane[g.edge_j])
    )
    np.testing.assert_allclose(g.csr[g.edge_i, g.edge_j], g.edge_w)
    assert g.csr.nnz == g.n_edges


@settings(max_examples=50, deadline=None)
@given(
    n=st.integers(1, 8),
    lanes=st.integers(1, 5),
    m=st.integers(0, 30),
    seed=st.integers(0, 2**32 - 1),
)
def test_node_spacing_rule(n: int, lanes: int, m: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    px = 100.0 - np.concatenate([[0.0], np.cumsum(rng.uniform(0.0, 45.0, n - 1))])
    py = rng.integers(0, lanes, n) * 4.0
    g = build_pdi_graph(
        px, py, rng.uniform(px[-1] - 30, px[0] + 30, m), rng.integers(0, lanes, m) * 4.0, lanes
    )
    for lane in range(lanes):
        sel = g.node_lane == lane
        xs = np.sort(g.node_x[sel])
        assert xs[0] == pytest.approx(px.min() - P.margin) and xs[-1] == pytest.approx(
            px.max() + P.margin
        )
        gaps = np.diff(xs)
        assert np.all(gaps < P.d_n_max)
        if not np.any(g.node_kind[sel] != NODE_FREE):  # empty lane: all gaps in [d_min, d_max)
            assert np.all(gaps >= P.d_n_min - 1e-9)


def _random_layout(rng: np.random.Generator, n: int, lanes: int, m: int) -> tuple[np.ndarray, ...]:
    px = 150.0 - np.concatenate([[0.0], np.cumsum(rng.uniform(4.0, 35.0, n - 1))])
    py = rng.integers(0, lanes, n) * 4.0 + rng.normal(0.0, 0.5, n)
    ox = rng.uniform(px.min() - 40.0, px.max() + 40.0, m)
    oy = rng.integers(0, lanes, m) * 4.0 + rng.normal(0.0, 0.5, m)
    return px, py, ox, oy


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    n=st.integers(2, 6),
    lanes=st.integers(1, 4),
    m=st.integers(0, 25),
    seed=st.integers(0, 2**32 - 1),
    literal=st.booleans(),
)
def test_dijkstra_milp_networkx_agree(n: int, lanes: int, m: int, seed: int, literal: bool) -> None:
    rng = np.random.default_rng(seed)
    px, py, ox, oy = _random_layout(rng, n, lanes, m)
    g = build_pdi_graph(px, py, ox, oy, lanes, 4.0, PDIParams(through_members=not literal))
    rd, rs, rm = pdi_dijkstra(g), pdi_dijkstra(g, "scipy"), pdi_milp(g)
    ref = _nx_value(g)
    if np.isinf(ref):
        assert all(np.isinf(r.value) and r.reason for r in (rd, rs, rm))
        return
    for r in (rd, rs, rm):
        assert r.reason == ""
        assert r.value == pytest.approx(ref, abs=1e-9)
        assert r.path[0] == g.start and r.path[-1] == g.end
        assert _path_cost(g, r.path) == pytest.approx(r.value, abs=1e-9)
        assert set(g.waypoints.tolist()) <= set(r.path)


def test_single_vehicle_and_errors() -> None:
    assert compute_pdi([50.0], [0.0], None, None, 3).value == 0.0
    assert compute_pdi([50.0], [0.0], None, None, 3, method="milp").value == 0.0
    with pytest.raises(ConfigError, match="method"):
        compute_pdi([50.0], [0.0], None, None, 3, method="astar")  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="d_n_max"):
        PDIParams(d_n_min=12.0, d_n_max=20.0)
    with pytest.raises(ConfigError, match="lanes_count"):
        build_pdi_graph([50.0], [0.0], None, None, 0)
    with pytest.raises(ConfigError, match="platoon_y"):
        build_pdi_graph([50.0, 40.0], [0.0], None, None, 3)


# Hand values (Eq. 27, D = 10 m, k_l = 10, lanes 4 m apart; nodes by the fill rule of
# grdf/pdi/graph.py, lane-change edges to the nearest feasible node of the next lane):
_S41 = math.sqrt(5.0**2 + 4.0**2) / D  # lane change with 5 m along the road
_S_THIRD = math.sqrt((10.0 / 3.0) ** 2 + 4.0**2) / D  # ... with 3.33 m
_S_2THIRDS = math.sqrt((20.0 / 3.0) ** 2 + 4.0**2) / D  # ... with 6.67 m
_READINGS = {
    # name: (platoon_x, platoon_y, others_x, others_y, through_members=True, =False)
    "line, 4 cars": ([0.0, -10.0, -20.0, -30.0], [4.0] * 4, [], [], 3.0, 3.0),
    # intruder at -5: 0 -> (-3.33, lane 2) -> (-10, lane 1) -> -20, both readings
    "intruder, 3 cars": ([0.0, -10.0, -20.0], [4.0] * 3, [-5.0], [4.0],
                         _S_THIRD + _S_2THIRDS + 2 * K_L + 1.0,
                         _S_THIRD + _S_2THIRDS + 2 * K_L + 1.0),
    # 4 cars: the literal path leaves lane 1 at 0 for (-6.67, lane 2) and comes back only at
    # the last member (-23.33 -> -30), skipping members 1 and 2
    "intruder, 4 cars": ([0.0, -10.0, -20.0, -30.0], [4.0] * 4, [-5.0], [4.0],
                         _S_THIRD + _S_2THIRDS + 2 * K_L + 2.0,
                         2 * _S_2THIRDS + 2 * K_L + 5.0 / 3.0),
    # rear member in lane 2 at -20: through member 1 (-10), down lane 1 to -20, across
    # (12.4); literal: across from 0 to (-5, lane 2), then 15 m (12.1403)
    "rear member in lane 2, 3 cars": ([0.0, -10.0, -20.0], [4.0, 4.0, 8.0], [], [],
                                      2.0 + 4.0 / D + K_L, _S41 + K_L + 1.5),
    # rear pair in lane 2 at -20, -30: 1 + (across 5 m + 15 m) + 1; literal skips member 1
    "rear pair in lane 2, 4 cars": ([0.0, -10.0, -20.0, -30.0], [4.0, 4.0, 8.0, 8.0], [], [],
                                    1.0 + _S41 + K_L + 1.5 + 1.0, _S41 + K_L + 2.5),
}


@pytest.mark.parametrize("name", list(_READINGS))
def test_through_members_and_literal_readings_by_hand(name: str) -> None:
    """docs/reading.md: both readings agree for the line platoon and the 3-car intruder,
    not for a 4-car intruder or a rear sub-platoon in the next lane (values by hand)."""
    px, py, ox, oy, through, literal = _READINGS[name]
    for method in ("dijkstra", "milp"):
        t = compute_pdi(px, py, ox, oy, 3, params=P, method=method).value  # type: ignore[arg-type]
        f = compute_pdi(px, py, ox, oy, 3, params=PDIParams(through_members=False),
                        method=method).value  # type: ignore[arg-type]
        assert t == pytest.approx(through, rel=1e-12, abs=1e-12)
        assert f == pytest.approx(literal, rel=1e-12, abs=1e-12)
    agree = name in ("line, 4 cars", "intruder, 3 cars")
    assert (abs(through - literal) < 1e-9) == agree


def test_reading_values_are_the_audit_numbers() -> None:
    """The rounded figures quoted in docs/reading.md and grdf/pdi/graph.py."""
    got = {k: (round(v[4], 4), round(v[5], 4)) for k, v in _READINGS.items()}
    assert got == {"line, 4 cars": (3.0, 3.0), "intruder, 3 cars": (22.2981, 22.2981),
                   "intruder, 4 cars": (23.2981, 23.2216),
                   "rear member in lane 2, 3 cars": (12.4, 12.1403),
                   "rear pair in lane 2, 4 cars": (14.1403, 13.1403)}


@pytest.mark.parametrize("lanes", [2.5, 3.0, "3", None, True])
def test_lanes_count_must_be_an_integer(lanes: object) -> None:
    with pytest.raises(ConfigError, match="^lanes_count="):
        compute_pdi([0.0, -10.0], [4.0, 4.0], None, None, lanes)  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="^lanes_count="):
        pdi_rows([[0.0, -10.0]], [[4.0, 4.0]], np.zeros((1, 0)), np.zeros((1, 0)),
                 lanes)  # type: ignore[arg-type]
    assert compute_pdi([0.0, -10.0], [4.0, 4.0], None, None, np.int64(3)).value == 1.0


@pytest.mark.parametrize(
    ("field", "kw"),
    [("d_n_min", {"d_n_min": math.inf, "d_n_max": math.inf}), ("d_n_max", {"d_n_max": math.inf}),
     ("k_l", {"k_l": math.inf}), ("margin", {"margin": math.inf}),
     ("length_scale", {"length_scale": math.inf}), ("d_n_min", {"d_n_min": None}),
     ("k_l", {"k_l": "10"})],
)
def test_params_reject_inf_and_wrong_types(field: str, kw: dict[str, object]) -> None:
    with pytest.raises(ConfigError, match=f"^{field}="):
        PDIParams(**kw)  # type: ignore[arg-type]


def test_wrong_argument_types_are_config_errors() -> None:
    with pytest.raises(ConfigError, match="^platoon_x="):
        compute_pdi(["a"], ["b"], None, None, 3)
    with pytest.raises(ConfigError, match="^others_x="):
        compute_pdi([0.0], [0.0], ["a"], ["b"], 3)
    with pytest.raises(ConfigError, match="^params="):
        compute_pdi([0.0], [0.0], None, None, 3, params={"k_l": 1.0})  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="^params="):
        pdi_rows([[0.0]], [[0.0]], np.zeros((1, 0)), np.zeros((1, 0)), 3, params=3)  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="^graph="):
        pdi_dijkstra(None)  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="^graph="):
        pdi_milp(None)  # type: ignore[arg-type]


@pytest.mark.parametrize("y, lane", [(-4.0, 0), (-2.5, 0), (10.5, 2), (12.0, 2)])
def test_a_member_beside_the_road_counts_in_its_edge_lane(y: float, lane: int) -> None:
    # 3 lanes of 4 m (centres 0, 4, 8): a member on a shoulder is clipped to the edge lane,
    # so the PDI equals that of the member in the lane: 10 m / D + k_l |dL| away from lane 1
    on_lane = compute_pdi([0.0, -10.0], [4.0, 4.0 * lane], None, None, 3).value
    assert compute_pdi([0.0, -10.0], [4.0, y], None, None, 3).value == on_lane
    assert on_lane == pytest.approx(1.0 + 10.0 * abs(lane - 1), abs=0.5)


@pytest.mark.parametrize("y", [-4.01, 12.01, 100.0, -1e9])
def test_a_member_off_the_road_is_refused_naming_it(y: float) -> None:
    with pytest.raises(ConfigError, match=r"^platoon_y\[1\]=.*in \[-4, 12\] m for 3 lanes"):
        compute_pdi([0.0, -10.0, -20.0], [4.0, y, 4.0], None, None, 3)


@pytest.mark.parametrize("limit", [-1.0, 0.0, math.nan, math.inf, "a", None])
def test_milp_time_limit_must_be_finite_and_positive(limit: object) -> None:
    g = build_pdi_graph([0.0, -10.0, -20.0], [4.0] * 3, None, None, 3)
    with pytest.raises(ConfigError, match="^time_limit="):
        pdi_milp(g, time_limit=limit)  # type: ignore[arg-type]
    assert pdi_milp(g, time_limit=5).value == pytest.approx(2.0)


def _points(ax: Axes, label: str) -> set[tuple[float, float]]:
    """Data positions of the scatter with legend label ``label``, rounded to 1 cm."""
    (col,) = [c for c in ax.collections if c.get_label() == label]
    return {(round(x, 2), round(y, 2)) for x, y in np.asarray(col.get_offsets()).tolist()}


def test_pdi_figure_shows_nodes_path_and_value(tmp_path: Path) -> None:
    # members at 100, 90, 80 m in lane 1, an intruder at 85 m in lane 1 and a car at 95 m in
    # lane 0; window [70, 110] m.  By hand (fill rule): free nodes lane 0 at 70, 82.5, 110
    # (gap 70-95 = 25 m: one node), lane 1 at 70 and 110, lane 2 at 70, 83.33, 96.67, 110
    # (gap 40 m: two).  Shortest detour 90 -> (83.33, lane 2) -> 80: PDI = 1 + 20 +
    # (hypot(6.67, 4) + hypot(3.33, 4)) / 10 = 22.298.
    g = build_pdi_graph([100.0, 90.0, 80.0], [4.0] * 3, [85.0, 95.0], [4.0, 0.0], 3)
    r = pdi_dijkstra(g)
    fig = pdi_figure(g, r, show_weights=True)
    ax = fig.axes[0]
    assert _points(ax, "platoon vehicle") == {(100.0, 4.0), (90.0, 4.0), (80.0, 4.0)}
    assert _points(ax, "infeasible (other)") == {(85.0, 4.0), (95.0, 0.0)}
    assert _points(ax, "free node") == {(70.0, 0.0), (82.5, 0.0), (110.0, 0.0), (70.0, 4.0),
                                        (110.0, 4.0), (70.0, 8.0), (83.33, 8.0), (96.67, 8.0),
                                        (110.0, 8.0)}  # fmt: skip
    colours = {c.get_label(): to_hex(tuple(np.asarray(c.get_facecolor())[0])) for c in ax.collections
               if c.get_label() in ("platoon vehicle", "infeasible (other)", "free node")}
    assert colours == {"platoon vehicle": to_hex("tab:blue"),
                       "infeasible (other)": to_hex("tab:red"), "free node": to_hex("white")}
    (path,) = [ln for ln in ax.lines if ln.get_label() == "shortest path"]
    np.testing.assert_allclose(np.asarray(path.get_xydata()),
                               np.array([[100.0, 4.0], [90.0, 4.0], [250 / 3, 8.0], [80.0, 4.0]]))
    assert ax.get_title().startswith("PDI = 22.298")
    assert sorted(t.get_text() for t in ax.texts if t.get_text() in "012") == ["0", "1", "2"]
    # no edge touches an infeasible node; the weight drawn between members 0 and 1 is 1.0
    (edges,) = [c for c in ax.collections if isinstance(c, LineCollection)]
    ends = {(round(x, 2), round(y, 2)) for seg in edges.get_segments() for x, y in seg}
    assert not ends & {(85.0, 4.0), (95.0, 0.0)}
    assert [t.get_text() for t in ax.texts if t.get_position() == (95.0, 4.0)] == ["1.0"]
    # metres at one scale; the pixels of the leader's node and of the path have their colours
    fig.canvas.draw()
    (x0, y0), (x1, y1) = ax.transData.transform([[80.0, 0.0], [100.0, 8.0]])
    assert abs(x1 - x0) / abs(y1 - y0) == pytest.approx(20.0 / 8.0, rel=1e-6)
    assert isinstance(fig.canvas, FigureCanvasAgg)
    img = np.asarray(fig.canvas.buffer_rgba())

    def pixel(x: float, y: float) -> str:
        px, py = ax.transData.transform((x, y))
        return to_hex(img[int(img.shape[0] - py), int(px)] / 255.0)

    assert pixel(100.0, 4.0) == to_hex("tab:blue") and pixel(97.5, 4.0) == to_hex("tab:orange")
    out = plot_pdi(tmp_path / "pdi.png", g, r, show_weights=True)
    np.testing.assert_array_equal(np.round(mpimg.imread(out) * 255), img)


def test_pdi_figure_of_an_unreachable_end_says_why() -> None:
    g = build_pdi_graph([100.0, 80.0], [0.0, 0.0], [90.0], [0.0], 1)  # one lane, blocked
    r = pdi_dijkstra(g)
    ax = pdi_figure(g, r).axes[0]
    assert ax.get_title().startswith(f"PDI = inf ({r.reason})") and r.reason
    assert not [ln for ln in ax.lines if ln.get_label() == "shortest path"]
