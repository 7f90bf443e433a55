"""The decided splits and formation times, from a hand-made decision log."""

from __future__ import annotations

import pytest

from grdf.control.reorganise import DecisionRecord
from grdf.eval.decisions import controller_decisions, decision_summary


def _rec(t: float, config: int, phase: str, physical: int) -> DecisionRecord:
    return DecisionRecord(time=t, step=int(round(t * 15)), configuration=config, name=str(config),
                          phase=phase, physical=physical, joint_action=(0, 0, 0),
                          target_lane=(1, 1, 1), flags=(), solver="enumeration")


def test_splits_and_their_formation_times_by_hand() -> None:
    log = [_rec(0.0, 0, "hold", 0), _rec(0.2, 3, "split", 0), _rec(0.4, 3, "split", 3),
           _rec(2.0, 0, "merge", 3),  # asked back at 2.0 s, road still split
           _rec(3.2, 0, "hold", 0),  # re-formed: 3.2 - 0.2 = 3.0 s
           _rec(5.0, 1, "split", 0), _rec(6.0, 2, "split", 1)]  # a second split, still open
    s = decision_summary(log)
    assert s["decided_splits"] == 2
    assert s["decided_formation_times"] == [pytest.approx(3.0)]
    assert s["decided_open"] == 1
    # compacted where (configuration, phase) changes: 7 decisions -> 6 entries
    assert [e[1:3] for e in s["decisions"]] == [["0", "hold"], ["3", "split"], ["0", "merge"],
                                                ["0", "hold"], ["1", "split"], ["2", "split"]]


def test_controllers_without_a_log_add_nothing() -> None:
    assert controller_decisions(object()) == {}
