"""The batched PDI (grdf.pdi.batch.pdi_rows) against hand values and the one-graph PDI."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from grdf.errors import ConfigError
from grdf.pdi import PDIParams, build_pdi_graph, pdi_dijkstra
from grdf.pdi.batch import pdi_rows

FAR = -1.0e4  # [m] an "other vehicle" outside every window: ignored (pads rows to one M)


def test_hand_rows_in_one_batch() -> None:
    # row 0: line platoon 10 m apart, 2 legs of 10 m / D = 1 each; row 1: the middle member a
    # lane away: each leg crosses to the free node level with the member it leaves (k_l +
    # 4 m / D) and runs 10 m along the lane (1), 2 (10 + 0.4 + 1) = 22.8; row 2: an intruder at 85 m in
    # the platoon's lane (2 lane changes and the detour, 22.298 as test_pdi measures it);
    # row 3: one lane, the intruder blocks it (inf)
    px = np.array([[100.0, 90.0, 80.0]] * 4)
    py = np.array([[4.0] * 3, [4.0, 0.0, 4.0], [4.0] * 3, [0.0] * 3])
    ox = np.array([[FAR], [FAR], [85.0], [85.0]])
    oy = np.array([[0.0], [0.0], [4.0], [0.0]])
    got = pdi_rows(px[:3], py[:3], ox[:3], oy[:3], 3)
    assert got[0] == pytest.approx(2.0, abs=1e-12)
    assert got[1] == pytest.approx(2.0 * (10.0 + 0.4 + 1.0), abs=1e-9)
    assert got[2] == pytest.approx(2.0 + 20.298, abs=1e-3)
    assert pdi_rows(px[3:], py[3:], ox[3:], oy[3:], 1)[0] == np.inf
    literal = pdi_rows(px[1:2], py[1:2], ox[1:2], oy[1:2], 3, params=PDIParams(through_members=False))
    assert literal[0] == pytest.approx(2.0, abs=1e-12)  # start -> end ignores the middle member


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    rows=st.integers(1, 10),
    n=st.integers(1, 6),
    lanes=st.integers(1, 4),
    m=st.integers(0, 12),
    seed=st.integers(0, 2**32 - 1),
    literal=st.booleans(),
    snap=st.booleans(),
)
def test_every_row_is_its_own_graph_bit_for_bit(rows: int, n: int, lanes: int, m: int, seed: int,
                                                literal: bool, snap: bool) -> None:
    rng = np.random.default_rng(seed)
    px = 300.0 - np.cumsum(rng.uniform(0.0, 25.0, (rows, n)), axis=1)
    if seed % 3 == 0:  # coincident nodes and ties on the 5 m grid
        px = np.round(px / 5.0) * 5.0
    py = rng.integers(0, lanes, (rows, n)) * 4.0 + rng.choice([0.0, 0.3, -1.9, 2.0], (rows, n))
    ox = rng.uniform(200.0, 330.0, (rows, m))
    oy = rng.integers(-1, lanes + 1, (rows, m)) * 4.0 + rng.choice([0.0, 0.5, 2.0], (rows, m))
    if m and seed % 2:
        ox[:, 0] = px[:, 0]  # an other vehicle on a member's spot
    prm = PDIParams(through_members=not literal, snap_to_lane=snap)
    got = pdi_rows(px, py, ox, oy, lanes, 4.0, prm)
    want = [pdi_dijkstra(build_pdi_graph(px[r], py[r], ox[r], oy[r], lanes, 4.0, prm)).value
            for r in range(rows)]  # fmt: skip
    assert np.array(want).tobytes() == got.tobytes()


def test_errors() -> None:
    with pytest.raises(ConfigError, match="platoon_y"):
        pdi_rows([[1.0, 2.0]], [[0.0]], np.zeros((1, 0)), np.zeros((1, 0)), 3)
    with pytest.raises(ConfigError, match="others_y"):
        pdi_rows([[1.0, 2.0]], [[0.0, 0.0]], np.zeros((2, 1)), np.zeros((2, 1)), 3)
    with pytest.raises(ConfigError, match="platoon_x"):
        pdi_rows([[np.nan, 2.0]], [[0.0, 0.0]], np.zeros((1, 0)), np.zeros((1, 0)), 3)
    assert pdi_rows([[5.0]], [[0.0]], np.zeros((1, 0)), np.zeros((1, 0)), 3).tolist() == [0.0]


@pytest.mark.parametrize(("field", "ox", "oy"), [
    ("others_x", [[np.nan]], [[6.0]]), ("others_y", [[95.0]], [[np.nan]]),
    ("others_y", [[95.0]], [[np.inf]]), ("platoon_y", [[95.0]], [[6.0]]),
])
def test_non_finite_positions_name_their_field(field: str, ox: list[list[float]],
                                               oy: list[list[float]]) -> None:
    """NaN in an other vehicle's position is an error in both entry points (it used to drop
    the vehicle silently, a PDI of 12.4 instead of 12.08 m for this layout)."""
    px, py = np.array([[100.0, 90.0, 80.0]]), np.array([[2.0, 2.0, 6.0]])
    if field == "platoon_y":
        py = np.array([[2.0, np.inf, 6.0]])
    with pytest.raises(ConfigError, match=f"^{field}="):
        pdi_rows(px, py, ox, oy, 3)
    with pytest.raises(ConfigError, match=f"^{field}="):
        build_pdi_graph(px[0], py[0], ox[0], oy[0], 3)


def test_an_other_vehicle_at_infinite_x_is_outside_the_window() -> None:
    """x = +-inf is allowed and means the vehicle is not in the graph: the same PDI as none."""
    px, py = np.array([[100.0, 90.0, 80.0]]), np.array([[2.0, 2.0, 6.0]])
    none = pdi_rows(px, py, np.zeros((1, 0)), np.zeros((1, 0)), 3)
    inner = pdi_rows(px, py, [[95.0]], [[6.0]], 3)
    assert inner[0] != none[0]  # the vehicle at 95 m is in the way
    for x in (np.inf, -np.inf):
        assert pdi_rows(px, py, [[x]], [[6.0]], 3).tolist() == none.tolist()
        g = build_pdi_graph(px[0], py[0], [x], [6.0], 3)
        assert pdi_dijkstra(g).value == none[0]
