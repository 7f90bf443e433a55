"""The coalition-game benchmark runs end to end on a tiny budget (its figures are not asserted)."""

from __future__ import annotations

import re

import pytest

from grdf.bench import game
from grdf.errors import ConfigError


def test_game_bench_prints_both_regimes(capsys: pytest.CaptureFixture[str]) -> None:
    game.main(["--sizes", "2", "3", "--scenes", "2", "--reps", "1"])
    out = capsys.readouterr().out
    assert out.count("milp/enum") == 2  # free and traffic regimes
    assert re.search(r"^\s+3\s+27\s+\d+", out, re.M)
    assert "grdf-gt" in out and "rrl" in out
    assert game.DESCRIPTION and callable(game.add_arguments) and callable(game.run)
    with pytest.raises(ConfigError, match="sizes"):
        game.main(["--sizes", "9"])
