"""The ``grdf`` command: version, help of every option, one-line errors before any work."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import pytest

from grdf import __version__
from grdf.baselines.registry import method_names
from grdf.cli import build_parser, main
from grdf.cliargs import Formatter


def parsers(p: argparse.ArgumentParser, name: str = "grdf") -> list[tuple[str, argparse.ArgumentParser]]:
    """Every parser and sub-parser of the command, with its command line."""
    out = [(name, p)]
    for a in p._actions:
        if isinstance(a, argparse._SubParsersAction):
            for sub_name, sub in a.choices.items():
                out += parsers(sub, f"{name} {sub_name}")
    return out


def test_version(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"grdf {__version__}"


def test_python_dash_m_grdf_is_the_grdf_command() -> None:
    import subprocess
    import sys

    ok = subprocess.run([sys.executable, "-m", "grdf", "--version"], capture_output=True,
                        text=True, timeout=60)
    assert (ok.returncode, ok.stdout.strip()) == (0, f"grdf {__version__}")
    bad = subprocess.run([sys.executable, "-m", "grdf", "simulate", "--seed", "-1"],
                         capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize("name, parser", parsers(build_parser()), ids=lambda v: str(v)[:30])
def test_subcommands_and_positionals_show_no_default(name: str,
                                                     parser: argparse.ArgumentParser) -> None:
    # "(default: ...)" belongs to options; a subcommand's line is its summary only
    text = parser.format_help()
    for action in parser._actions:
        if not action.option_strings and action.help:
            assert f"{action.help} (default" not in text, (name, action.dest)
    assert "not set)" not in text.split("options:")[0], name


def test_every_option_says_what_it_does_its_default_and_unit() -> None:
    all_parsers = parsers(build_parser())
    assert {n for n, _ in all_parsers} >= {"grdf simulate", "grdf evaluate", "grdf reproduce",
                                           "grdf sweep", "grdf bench sim",
                                           "grdf bench planner", "grdf bench pdi"}
    for name, p in all_parsers:
        assert p.format_help()  # every help text formats (a bare % would raise)
        for a in p._actions:
            if not a.option_strings or isinstance(a, (argparse._HelpAction,
                                                      argparse._VersionAction)):
                continue
            text = Formatter(name)._get_help_string(a)
            assert a.help and "default" in text, (name, a.option_strings)
            if getattr(a.type, "__name__", "") in ("integer", "real", "seed"):
                assert a.help.startswith("["), (name, a.option_strings)  # [unit] first


def test_method_help_lists_the_names(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["evaluate", "--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    assert all(m in text for m in method_names())


def test_bench_sim_help_shows_its_own_options(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench", "sim", "--help"]) == 0
    out = capsys.readouterr().out
    assert all(o in out for o in ("--counts", "--batch", "--repeats", "--no-gym"))


@pytest.mark.parametrize("argv, words", [
    (["simulate", "--seed", "-1"], ["--seed", "[0, 2147483647]"]),
    (["evaluate", "--method", ""], ["--method", "one or more of"]),
    (["evaluate", "--method", ","], ["--method", "one or more of"]),
    (["evaluate", "--method", "keep-lane,"], ["--method", "empty name"]),
    (["evaluate", "--method", "keep-lane,keep-lane"], ["--method", "keep-lane repeated"]),
    (["evaluate", "--episodes", "1000000000000000"], ["--episodes", "[1, 10000]"]),
    (["evaluate", "--workers", "0"], ["--workers", "[1, 64]"]),
    (["evaluate", "--out", ""], ["--out", "not empty"]),
    (["evaluate", "--duration", "nan"], ["--duration", "finite", "(0, 3600]"]),
    (["simulate", "--duration", "-5"], ["--duration", "(0, 3600]"]),
    (["simulate", "--png", "x.txt"], ["--png", ".png"]),
    (["simulate", "--png", "noext"], ["--png", ".png"]),
    (["simulate", "--png-time", "nan"], ["--png-time", "finite"]),
    (["simulate", "--png-time", "inf"], ["--png-time", "finite"]),
    (["simulate", "--duration", "2", "--png", "a.png", "--png-time", "3"], ["--png-time", "[0, 2]"]),
    (["simulate", "--png-time", "3"], ["--png-time", "only together with --png"]),
    (["bench", "sim", "--steps", "0"], ["--steps", "[1, 100000]"]),
    (["bench", "sim", "--batch", "0"], ["--batch", "[1, 256]"]),
    (["bench", "sim", "--repeats", "0"], ["--repeats", "[1, 20]"]),
    (["bench", "sim", "--counts", "0"], ["--counts", "[1, 500]"]),
    (["bench", "sim", "--counts", "30", "30"], ["--counts", "30 repeated"]),
    (["bench", "planner", "--calls", "-1"], ["--calls", "[1, 1000000]"]),
    (["bench", "pdi", "--layouts", "0"], ["--layouts", "[1, 100000]"]),
    (["bench", "pdi", "--sizes", "0"], ["--sizes", "[1, 10]"]),
    (["bench", "pdi", "--reps", "0"], ["--reps", "[1, 1000]"]),
    (["bench", "pdi", "--others", "-1"], ["--others", "[0, 500]"]),
    (["bench", "nope"], ["NAME", "sim"]),
    ([], ["COMMAND"]),
])
def test_bad_input_one_line_naming_option_and_range(argv: list[str], words: list[str],
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    assert main(argv) == 2
    captured = capsys.readouterr()
    err = captured.err.strip().splitlines()
    assert len(err) == 1 and all(w in err[0] for w in words), err
    assert captured.out == ""  # refused before any work


def test_output_paths_checked_before_work(tmp_path: Path, capsys: pytest.CaptureFixture[str]
                                          ) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x")
    for argv in (["simulate", "--png", str(tmp_path)],  # a directory where a file is wanted
                 ["simulate", "--gif", str(blocker / "a.gif")],  # below a file
                 ["simulate", "--png", "/proc/grdf/a.png"],  # cannot be created
                 ["simulate", "--png", str(tmp_path / "a.png"), "--slices",
                  str(tmp_path / "a.png")],  # twice the same file
                 ["evaluate", "--out", str(blocker)],
                 ["evaluate", "--out", "/proc/grdf-run"]):
        assert main(argv) == 2, argv
        captured = capsys.readouterr()
        assert captured.out == "" and len(captured.err.strip().splitlines()) == 1, argv


def test_written_file_is_the_printed_one(tmp_path: Path, capsys: pytest.CaptureFixture[str]
                                         ) -> None:
    png = tmp_path / "new" / "a.PNG"
    assert main(["simulate", "--duration", "0.5", "--png", str(png)]) == 0
    assert f"written to {png}" in capsys.readouterr().out and png.stat().st_size > 1000


def test_bench_sim_without_highway_env_says_what_to_install(
        monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "highway_env" else real(name, *a))
    assert main(["bench", "sim", "--steps", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "highway-env" in err[0] and ".[dev]" in err[0]


def test_summary_json_is_strict_json_with_null(tmp_path: Path) -> None:
    assert main(["evaluate", "--scenario", "free", "--method", "keep-lane", "--episodes", "1",
                 "--duration", "0.5", "--workers", "1", "--out", str(tmp_path), "--quiet"]) == 0

    def refuse(name: str) -> float:
        raise AssertionError(f"{name} in summary.json")

    summary = json.loads((tmp_path / "summary.json").read_text(), parse_constant=refuse)
    ft = summary["keep-lane"]["formation_time"]
    assert ft["mean"] is None and ft["n"] == 0  # no split: undefined, null
    assert not math.isnan(summary["keep-lane"]["avg_speed"]["mean"])


def test_closed_output_pipe_is_a_quiet_exit_141(tmp_path: Path) -> None:
    """``grdf ... | head``: the reader goes away before the output is written; the shell's
    code for SIGPIPE and nothing on stderr (before: a BrokenPipeError traceback, exit 1)."""
    import subprocess
    import sys

    proc = subprocess.Popen([sys.executable, "-m", "grdf", "bench", "traffic", "--seeds", "1",
                             "--duration", "1", "--quiet"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, cwd=tmp_path)
    assert proc.stdout is not None and proc.stderr is not None
    proc.stdout.close()  # as head does once it has its lines
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=120) == 141
    assert err == ""


def test_a_system_error_mid_run_is_one_line_exit_1_and_keeps_what_was_saved(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture[str]) -> None:
    """A disk that fills up after the first episode: one line naming the error, exit 1;
    the episode written before it stays and a rerun resumes after it."""
    import errno

    import grdf.eval.runner as runner

    real, calls = runner.record_line, []

    def fill_up(rec: dict) -> str:
        calls.append(rec["seed"])
        if len(calls) > 1:
            raise OSError(errno.ENOSPC, "No space left on device", str(tmp_path))
        return real(rec)

    monkeypatch.setattr(runner, "record_line", fill_up)
    argv = ["evaluate", "--method", "keep-lane", "--episodes", "3", "--duration", "1",
            "--workers", "1", "--out", str(tmp_path), "--quiet"]
    assert main(argv) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "No space left on device" in err and "Traceback" not in err
    assert [json.loads(s)["seed"] for s in (tmp_path / "episodes.jsonl").read_text()
            .splitlines()] == [0]
    monkeypatch.setattr(runner, "record_line", real)
    assert main(argv) == 0
    assert len((tmp_path / "episodes.jsonl").read_text().splitlines()) == 3


def test_the_parser_is_built_without_the_heavy_libraries() -> None:
    """``grdf --help`` and a refused option answer without importing matplotlib, scipy.stats,
    scipy.optimize (the PDI's and the game's HiGHS programmes), the envs, the baselines or the
    execution layer (2.2 s before, 0.5 s after): each command imports what it runs when it
    runs."""
    import subprocess
    import sys

    heavy = ("matplotlib", "scipy.stats", "scipy.optimize", "scipy.sparse", "grdf.rl.reorg_env", "grdf.baselines.cooperative",
             "grdf.control.platoon", "torch", "stable_baselines3", "numba")
    code = ("import sys; from grdf.cli import build_parser; build_parser(); "
            f"print(' '.join(m for m in {heavy!r} if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == ""
