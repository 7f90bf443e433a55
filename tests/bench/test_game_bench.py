"""The coalition-game benchmark runs end to end on a tiny budget (its figures are not asserted)."""

from __future__ import annotations

import re

import pytest

from grdf.bench import BENCHMARKS, run
from grdf.errors import ConfigError


def test_game_bench_runs_through_the_dispatcher(capsys: pytest.CaptureFixture[str]) -> None:
    assert "game" in BENCHMARKS
    run("game", ["--sizes", "2", "3", "--scenes", "2", "--reps", "1"])
    out = capsys.readouterr().out
    assert out.count("milp/enum") == 2  # free and traffic regimes
    assert re.search(r"^\s+3\s+27\s+\d+", out, re.M)
    assert "grdf-gt" in out and "rrl" in out
    with pytest.raises(ConfigError, match="benchmark"):
        run("gamez", [])
