"""The benchmarks run end to end on tiny budgets and their reports agree with themselves.

Timings are not asserted (speed lives in benchmarks, not in unit tests), but the figures a
report derives from them are: rates from times, speed-ups from rates, the verdict from the
table, shares of the profile, solver agreement, and the same-traffic cross-check.
"""

from __future__ import annotations

import re

import pytest

from grdf.bench import pdi, planner, sim

ROW = re.compile(r"^\s*(\d+)\s{2}(.+?)\s{2,}(\d+)\s+(\d+)\s*(?:([\d.]+)x)?\s*$")


def _rel(printed: float, decimals: int) -> float:
    """Relative rounding error allowed for a value printed with ``decimals`` decimals."""
    return 0.5 * 10.0**-decimals / max(abs(printed), 1e-12)


def test_sim_bench_figures_agree_with_each_other(capsys: pytest.CaptureFixture[str]) -> None:
    sim.main(["--steps", "6", "--counts", "12", "--scaling", "12", "24", "36", "--repeats", "1",
              "--batch", "2", "--no-gym", "--profile"])
    out = capsys.readouterr().out
    rows = {m[2].strip(): m for m in (ROW.match(line) for line in out.splitlines()) if m}
    he = rows["highway-env Road + IDMVehicle (manual)"]
    grdf_rows = ("grdf Simulator, same HDVs", "grdf SimulatorBatch, 2 x same HDVs")
    assert set(grdf_rows) <= set(rows)
    vps_he = float(he[4])
    for name, m in rows.items():
        n, us, vps = float(m[1]), float(m[3]), float(m[4])
        if "ReferenceController" not in name:  # (that row prints a rounded mean count)
            # vehicle-steps per second = vehicles / step time
            assert vps == pytest.approx(n * 1e6 / us, rel=_rel(us, 0) + _rel(vps, 0))
        if name.startswith("grdf"):  # speed-up = its rate over highway-env's
            assert float(m[5]) == pytest.approx(vps / vps_he, abs=0.05 + 1e-3 * vps / vps_he)
    # the verdicts quote the table's speed-ups
    verdicts = re.findall(r"grdf / highway-env = ([0-9.]+)x", out)
    assert [float(v) for v in verdicts] == [float(rows[r][5]) for r in grdf_rows]
    # same traffic in both simulators, no lane change: the same IDM trajectories (the
    # highway-env cross-check: 2.3e-13 m), so they end within the printed rounding
    same = re.search(r"median \|x_grdf - x_highway-env\| after .* s ([\d.]+) m, max ([\d.]+) m; "
                     r"grdf lane changes (\d+)", out)  # fmt: skip
    assert same is not None
    if int(same[3]) == 0:
        assert float(same[1]) <= 0.005 and float(same[2]) <= 0.05
    # scaling table: us per vehicle-step and vehicle-steps per second from the step time
    scale = re.findall(r"^\s*(\d+)\s+(\d+)-(\d+)-(\d+)\s+[\d.]+\s+\d+m\s+(\d+)\s+([\d.]+)\s+(\d+)$",
                       out, re.M)  # fmt: skip
    assert [int(s[0]) for s in scale] == [12, 24, 36]
    for _, lo, mean, hi, us, us_veh, vps in scale:
        assert int(lo) <= int(mean) <= int(hi)
        assert float(us_veh) == pytest.approx(float(us) / float(mean), rel=0.5 / float(mean)
                                              + _rel(float(us), 0) + _rel(float(us_veh), 2))
        assert float(vps) == pytest.approx(1e6 / float(us_veh), rel=_rel(float(us_veh), 2)
                                           + _rel(float(vps), 0))  # fmt: skip
    # profile: each phase's share is its time over the printed total, and they add up
    total = float(re.search(r"\(total (\d+) us/step\)", out)[1])  # type: ignore[index]
    phases = re.findall(r"^\s{2}(\S.*?)\s+([\d.]+) us/step\s+([\d.]+) %$", out, re.M)
    assert len(phases) >= 5
    # rounding: share printed to 0.05 %, us to 0.05 us, the total to 0.5 us (so the share
    # can be off by up to share * 0.5 / total <= 50 / total from the total alone)
    for _, us, share in phases:
        assert float(share) == pytest.approx(100 * float(us) / total,
                                             abs=0.05 + (0.5 + 0.05) * 100 / total)
    assert sum(float(s) for *_, s in phases) == pytest.approx(100.0, abs=0.1 * len(phases))


def test_planner_and_pdi_bench_figures(capsys: pytest.CaptureFixture[str]) -> None:
    planner.main(["--calls", "5"])
    pdi.main(["--sizes", "3", "--layouts", "3", "--reps", "1"])
    out = capsys.readouterr().out
    calls = re.findall(r"^\s*(\d+) vehicles: median ([\d.]+) ms, p99 ([\d.]+) ms per plan call",
                       out, re.M)  # fmt: skip
    assert [int(c[0]) for c in calls] == [10, 40, 100]
    assert all(float(p99) >= float(med) for _, med, p99 in calls)
    emerg = re.findall(r"\((\d+) of (\d+) layouts gave the emergency trajectory\)", out)
    assert len(emerg) == 3 and all(int(k) <= int(n) == 5 for k, n in emerg)
    # PDI table: the three solvers agree on every layout (mismatch 0), and the ratios are
    # those of the printed medians
    (row,) = re.findall(r"^\s+3\s+(\d+)\s+(\d+)" + r"\s+([\d.]+)" * 8 + r"\s+(\d+)$", out, re.M)
    nodes, edges, build, heap, _, _, milp, total, milp_heap, ratio, mismatch = map(float, row)
    assert mismatch == 0 and nodes >= 3 and edges > 0
    assert milp_heap == pytest.approx(milp / heap, abs=0.5 + (milp / heap) * (_rel(milp, 0)
                                                                              + _rel(heap, 1)))
    assert ratio == pytest.approx((build + milp) / total, abs=0.05 + 0.01 * ratio)
