"""A Ctrl-C that lands while a compiled loop calls back into Python reaches us as a
SystemError caused by the KeyboardInterrupt (numba's "returned a result with an exception
set"): the commands treat it as the Ctrl-C it is (one line, exit 130, the run's results
kept), and any other SystemError still surfaces."""

from __future__ import annotations

from pathlib import Path

import numba
import numpy as np
import pytest

import grdf.eval.runner as runner
from grdf import cli
from grdf.errors import is_interrupt


def _wrapped_interrupt() -> SystemError:
    """The exception numba raises when a callback is interrupted."""
    try:
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt as inner:
            raise SystemError("<function _numba_unpickle> returned a result with an "
                              "exception set") from inner
    except SystemError as exc:
        return exc


def test_is_interrupt_reads_the_chain() -> None:
    assert is_interrupt(KeyboardInterrupt())
    assert is_interrupt(_wrapped_interrupt())
    outer = RuntimeError("while stepping")
    outer.__context__ = _wrapped_interrupt()
    assert is_interrupt(outer)
    assert not is_interrupt(SystemError("a real one")) and not is_interrupt(None)
    loop = ValueError("a")
    loop.__context__ = ValueError("b")
    loop.__context__.__context__ = loop  # a cycle ends the walk
    assert not is_interrupt(loop)


def test_numba_wraps_an_interrupted_callback_in_a_system_error() -> None:
    """The mechanism itself: a KeyboardInterrupt raised in Python code that compiled code
    calls is what the chain holds."""

    def callback() -> None:
        raise KeyboardInterrupt

    @numba.njit
    def loop(x: np.ndarray) -> float:
        with numba.objmode():
            callback()
        return float(x.sum())

    with pytest.raises(BaseException) as info:
        loop(np.ones(3))
    assert is_interrupt(info.value)


def test_evaluate_interrupted_in_a_loop_is_one_line_and_exit_130(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:  # fmt: skip
    def interrupted(*args: object, **kwargs: object) -> None:
        raise _wrapped_interrupt()

    monkeypatch.setattr(runner, "_append_records", interrupted)
    code = cli.main(["evaluate", "--scenario", "cut-in", "--method", "keep-lane",
                     "--episodes", "2", "--workers", "1", "--out", str(tmp_path / "run"),
                     "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == cli.EXIT_INTERRUPTED == 130
    assert len(err) == 1 and err[0].startswith("interrupted: 0 episodes saved")


def test_a_system_error_of_its_own_still_surfaces(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:  # fmt: skip
    def broken(*args: object, **kwargs: object) -> None:
        raise SystemError("a genuine one")

    monkeypatch.setattr(runner, "_append_records", broken)
    with pytest.raises(SystemError, match="genuine"):
        cli.main(["evaluate", "--scenario", "cut-in", "--method", "keep-lane", "--episodes",
                  "2", "--workers", "1", "--out", str(tmp_path / "run"), "--quiet"])


def test_train_interrupted_in_a_loop_keeps_its_checkpoint_message(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:  # fmt: skip
    pytest.importorskip("torch")
    import grdf.rl.train as rl_train

    def interrupted(*args: object, **kwargs: object) -> None:
        raise _wrapped_interrupt()

    monkeypatch.setattr(rl_train, "train", interrupted)
    code = cli.main(["train", "--method", "platoon-lanes", "--steps", "64", "--envs", "1", "--workers", "1",
                     "--out", str(tmp_path / "t"), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 130 and len(err) == 1 and "keeps its last checkpoint" in err[0]
